"""Build the compiled loops ahead of time (:mod:`sumo_vring.engines.kernel_aot` says what and why).

    python -m sumo_vring.kernel_build [--if-missing]

Writes ``_kernel_aot_<hash>_<processor>`` beside kernel.py (numba's pycc and the machine's C compiler, ~20 s)
and removes the builds of older sources (those of these sources for other processors stay); exit 1, with one
line, where it cannot (no numba, no C compiler): runs then load numba's loops instead.
"""

from __future__ import annotations

import importlib
import sys
from pathlib import Path

from sumo_vring.engines import kernel_aot
from sumo_vring.engines.kernel_aot import HERE, PREFIX, SIGNATURES


def build(folder: Path = HERE) -> Path:
    """Compile the exports of :data:`~sumo_vring.engines.kernel_aot.SIGNATURES` into ``folder`` (numba's pycc and
    a C compiler), remove the builds of older sources there, and return the module's file."""
    import warnings

    import numba
    from sumo_vring.engines import kernel
    from sumo_vring.io import csvtext
    with warnings.catch_warnings():   # pycc is "pending deprecation" since numba 0.57, still shipped
        warnings.simplefilter("ignore")
        from numba.pycc import CC
        from numba.pycc import compiler as pycc_compiler

    class NumpyErrors(pycc_compiler.Flags):
        """pycc's compilation flags with the JIT's ``error_model="numpy"`` (pycc has no option for it; its
        default, Python's, tests every division for zero, which keeps the loops from being vectorised)."""

        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.error_model = "numpy"

    inline = numba.njit(inline="always", error_model="numpy")   # the helpers inlined, as the JIT does
    helpers = {kernel: kernel.INLINED, csvtext: csvtext.INLINED}
    saved = {(m, h): getattr(m, h) for m, names in helpers.items() for h in names}
    pycc_flags = pycc_compiler.Flags
    try:
        pycc_compiler.Flags = NumpyErrors
        for m, names in helpers.items():
            for h in names:
                setattr(m, h, inline(getattr(m, h + "_py")))
        name = kernel_aot.module_name()
        cc = CC(name)
        cc.output_dir = str(folder)
        cc.verbose = False
        cc.target_cpu = "host"   # this processor's instructions: the module's name says which (kernel_aot.cpu_tag)
        for export, (module, function, signature) in SIGNATURES.items():
            cc.export(export, signature)(getattr(importlib.import_module(module), function))
        cc.compile()
    finally:   # this process's modules as they were (their Python helpers, or the JIT's), and pycc's flags
        pycc_compiler.Flags = pycc_flags
        for (m, h), f in saved.items():
            setattr(m, h, f)
    built = next(folder.glob(f"{name}.*"))
    sources = name[: -len(kernel_aot.cpu_tag())]   # PREFIX, the sources' hash, "_": builds for other processors
    for old in folder.glob(f"{PREFIX}*"):            # of these sources stay (a folder shared between machines)
        if not old.name.startswith(sources):
            old.unlink()
    return built


def main(argv: list[str]) -> int:
    if argv not in ([], ["--if-missing"]):
        print("usage: python -m sumo_vring.kernel_build [--if-missing]", file=sys.stderr)
        return 2
    if argv and kernel_aot.present():
        return 0
    try:
        path = build()
    except Exception as exc:   # no numba, no C compiler: the runs use numba's loops (or the numpy ones)
        print(f"kernel_build: not built ({type(exc).__name__}: {str(exc).splitlines()[0][:200] if str(exc) else ''}); "
              f"the compiled loops load numba at run time instead", file=sys.stderr)
        return 1
    print(f"kernel_build: built {path.name}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
