"""The compiled loop built ahead of time: :func:`sumo_vring.engines.kernel._run` as a C extension module (numba's
``pycc``), so that a run uses it without importing numba or loading numba's cache (~0.5 s of every process
that runs the compiled loop otherwise).

    python -m sumo_vring.engines.kernel_aot      # build it (``dev.sh`` does, whenever kernel.py changed)

The module is named after the kernel's source, ``_kernel_aot_<first 12 hex digits of the SHA-1 of kernel.py>``,
and sits beside kernel.py: a kernel edited since the build finds no module of its name and runs the numba
loop (JIT, its on-disk cache), as does a machine where the build failed (no C compiler) or an interpreter of
another version (the extension's file name carries it). The module is machine code of the same LLVM
compilation as the JIT's, for a generic x86-64 processor (no fused multiply-add, no fast-math), so its numbers
are the JIT's and the numpy loop's, bit for bit (``tests/test_kernel_aot.py`` builds one and checks).

Its argument types are fixed: :data:`SIGNATURE`, the types :class:`sumo_vring.engines.kernel.Loop` passes
(every array C-ordered and writable). ``SUMO_VRING_KERNEL=jit`` ignores a built module (the JIT loop),
``SUMO_VRING_KERNEL=numpy`` switches every compiled loop off.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.util
import sys
from pathlib import Path
from typing import Any, Callable

HERE = Path(__file__).resolve().parent
KERNEL_SOURCE = HERE / "kernel.py"
PREFIX = "_kernel_aot_"


def _array(dtype: str, ndim: int) -> str:
    return f"{dtype}[{', '.join([':'] * (ndim - 1) + ['::1'])}]"


#: kernel._run's arguments, in order (see its docstring; f8 float64, i8 int64, b1 bool; [..., ::1] C order)
SIGNATURE = "void(" + ", ".join([
    "i8", "i8", "i8", "f8",                                             # k0 k1 K dt
    *[_array("f8", 2)] * 3,                                             # s v w
    _array("f8", 2), "b1", _array("i8", 1), *[_array("f8", 2)] * 4,    # lead_a has_lead leader wrap length a_min a_max
    _array("i8", 1), _array("f8", 1), "i8", _array("f8", 1), _array("f8", 1), _array("b1", 2),   # d f size a_r c_r real
    _array("i8", 1), _array("b1", 1), _array("b1", 1), _array("i8", 1),  # p_kind p_quad p_refc p_ahead1
    *[_array("f8", 2)] * 6,                                             # alpha beta h_st h_go v_max v_ref
    _array("i8", 3), _array("f8", 3), _array("i8", 1), "b1",            # src gain nterm record
    _array("f8", 4), *[_array("f8", 2)] * 2, *[_array("i8", 1)] * 2, _array("f8", 2),  # out min_v min_h status last h_end
    _array("f8", 3), *[_array("f8", 2)] * 5,                            # bufs h_o u_o a_o s1_o v1_o
]) + ")"


def module_name(source: Path = KERNEL_SOURCE) -> str:
    """The module name of a build of ``source`` (kernel.py as it is now)."""
    return PREFIX + hashlib.sha1(source.read_bytes()).hexdigest()[:12]


def present() -> bool:
    """Whether a module built from the current kernel.py is importable (no import: a file look-up)."""
    return importlib.util.find_spec(f"{__package__}.{module_name()}") is not None


def load() -> Callable[..., Any] | None:
    """The built loop (``run``, kernel._run's arguments), or None when there is none for this kernel.py."""
    if not present():
        return None
    try:
        return importlib.import_module(f"{__package__}.{module_name()}").run
    except ImportError:   # built for another machine or a damaged file: the JIT loop instead
        return None


def build(folder: Path = HERE) -> Path:
    """Compile kernel._run into ``folder`` (numba's pycc and a C compiler), remove the builds of older kernel
    sources there, and return the module's file."""
    import warnings

    import numba
    from sumo_vring.engines import kernel
    with warnings.catch_warnings():   # pycc is "pending deprecation" since numba 0.57, still shipped
        warnings.simplefilter("ignore")
        from numba.pycc import CC

    inline = numba.njit(inline="always", error_model="numpy")   # as kernel.compiled() inlines them
    kernel._w, kernel._policy, kernel._fmax0 = inline(kernel._w_py), inline(kernel._policy_py), \
        inline(kernel._fmax0_py)
    name = module_name()
    cc = CC(name)
    cc.output_dir = str(folder)
    cc.verbose = False
    cc.export("run", SIGNATURE)(kernel._run)
    cc.compile()
    built = next(folder.glob(f"{name}.*"))
    for old in folder.glob(f"{PREFIX}*"):
        if not old.name.startswith(name + "."):
            old.unlink()
    return built


def main(argv: list[str]) -> int:
    if argv not in ([], ["--if-missing"]):
        print(f"usage: python -m {__package__}.kernel_aot [--if-missing]", file=sys.stderr)
        return 2
    if argv and present():
        return 0
    try:
        path = build()
    except Exception as exc:   # no numba, no C compiler: the runs use the JIT (or the numpy) loop
        print(f"kernel_aot: not built ({type(exc).__name__}: {str(exc).splitlines()[0][:200] if str(exc) else ''}); "
              f"the compiled loop loads numba at run time instead", file=sys.stderr)
        return 1
    print(f"kernel_aot: built {path.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
