"""The compiled loops built ahead of time: :func:`sumo_vring.engines.kernel._run` (the step loop) and the CSV
writer's two passes of :mod:`sumo_vring.io.csvtext`, as one C extension module (numba's ``pycc``), so that a
run uses them without importing numba or loading numba's cache (~0.5 s of every process that runs a compiled
loop otherwise).

    python -m sumo_vring.kernel_build    # build it (``dev.sh`` does, whenever a source changed)

The module is named after its sources and the processor it is built for, ``_kernel_aot_<first 12 hex digits
of the SHA-1 of kernel.py and csvtext.py, in that order>_<8 hex digits of the processor's model and feature
flags>`` (:func:`cpu_tag`), and sits beside kernel.py: a source edited since the build finds no module of its
name and runs numba's loops (JIT, their on-disk cache), as does a machine where the build failed (no C
compiler), an interpreter of another version (the extension's file name carries it) or another processor.
The module is machine code of the same LLVM compilation as the JIT's: for this processor (its vector
instructions: the batch loop runs over the runs in vector registers), numpy's error model (a division by zero
gives inf or NaN, as in numpy, and costs no test), no fused multiply-add, no fast-math, so its numbers and
bytes are the JIT's and the numpy paths', bit for bit (``tests/test_kernel_aot.py`` builds one and checks).

Its argument types are fixed (:data:`SIGNATURES`): the types the callers pass (every array C-ordered and
writable). ``SUMO_VRING_KERNEL=jit`` ignores a built module (numba's loops), ``SUMO_VRING_KERNEL=numpy``
switches every compiled loop off.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import importlib.util
import os
import platform
from pathlib import Path
from typing import Any, Callable

HERE = Path(__file__).resolve().parent
#: the sources compiled into the module, in the order of its name's hash
SOURCES = (HERE / "kernel.py", HERE.parent / "io" / "csvtext.py")
PREFIX = "_kernel_aot_"


def _array(dtype: str, ndim: int) -> str:
    return f"{dtype}[{', '.join([':'] * (ndim - 1) + ['::1'])}]"


#: kernel._run's arguments, in order (see its docstring; f8 float64, i8 int64, b1 bool, u1 uint8; [..., ::1]
#: C order)
RUN = "void(" + ", ".join([
    "i8", "i8", "i8", "f8",                                             # k0 k1 K dt
    *[_array("f8", 2)] * 3,                                             # s v w
    _array("f8", 2), _array("i8", 1), "b1", _array("i8", 1),          # lead_a lead_col has_lead leader
    *[_array("f8", 2)] * 4,                                             # wrap length a_min a_max
    _array("i8", 1), _array("f8", 1), "i8", _array("f8", 1), _array("f8", 1), _array("b1", 2),   # d f size a_r c_r real
    _array("i8", 1), _array("b1", 1), _array("b1", 1), _array("i8", 1),  # p_kind p_quad p_refc p_ahead1
    *[_array("f8", 2)] * 6,                                             # alpha beta h_st h_go v_max v_ref
    _array("i8", 3), _array("f8", 3), _array("i8", 1), "b1",            # src gain nterm record
    _array("f8", 4), *[_array("f8", 2)] * 2, *[_array("i8", 1)] * 2, _array("f8", 2),  # out min_v min_h status last h_end
    _array("f8", 3), *[_array("f8", 2)] * 5,                            # buf h u a s1 v1
    *[_array("b1", 1)] * 3,                                             # alive hit finite
]) + ")"
#: every export: name -> (source module, function, signature); csvtext's two passes (see its _compile)
SIGNATURES = {
    "run": ("sumo_vring.engines.kernel", "_run", RUN),
    "slow_all": ("sumo_vring.io.csvtext", "_slow_all_py", f"void({_array('f8', 2)}, {_array('b1', 2)})"),
    "rows": ("sumo_vring.io.csvtext", "_rows_py",
             f"i8({_array('f8', 2)}, {_array('i8', 1)}, {_array('i8', 2)}, {_array('u1', 1)}, {_array('i8', 1)}, "
             f"{_array('i8', 2)}, {_array('u1', 1)})"),
}


#: the lines of /proc/cpuinfo that say which instructions the processor runs (x86 and Arm)
CPU_FIELDS = ("vendor_id", "model name", "flags", "CPU implementer", "CPU architecture", "CPU part", "Features")


@functools.lru_cache(maxsize=None)
def cpu_tag() -> str:
    """8 hex digits naming this processor's instruction set: the SHA-1 of its model and feature flags (the first
    processor's :data:`CPU_FIELDS` in /proc/cpuinfo; elsewhere the platform's machine and processor names). The
    module is machine code for the processor it was built on, so one found on another is not taken."""
    try:
        first = Path("/proc/cpuinfo").read_text(errors="replace").split("\n\n", 1)[0]
    except OSError:
        first = ""
    lines = [ln.strip() for ln in first.splitlines() if ln.partition(":")[0].strip() in CPU_FIELDS]
    ident = "\n".join(lines) or f"{platform.machine()} {platform.processor()}"
    return hashlib.sha1(ident.encode()).hexdigest()[:8]


@functools.lru_cache(maxsize=None)
def module_name(sources: tuple[Path, ...] = SOURCES) -> str:
    """The module name of a build of ``sources`` as they are now, for this processor."""
    digest = hashlib.sha1()
    for path in sources:
        digest.update(path.read_bytes())
    return f"{PREFIX}{digest.hexdigest()[:12]}_{cpu_tag()}"


@functools.lru_cache(maxsize=None)
def present() -> bool:
    """Whether a module built from the current sources is importable (no import: a file look-up, once per
    process)."""
    return importlib.util.find_spec(f"{__package__}.{module_name()}") is not None


def ready() -> bool:
    """Whether the callers should take the built module: it is there and SUMO_VRING_KERNEL says neither
    ``jit`` nor ``numpy``."""
    return os.environ.get("SUMO_VRING_KERNEL", "") not in ("jit", "numpy") and present()


def load(name: str) -> Callable[..., Any] | None:
    """The built function ``name`` (a key of :data:`SIGNATURES`), or None when there is no build of the
    current sources (or it cannot be imported: built elsewhere, damaged)."""
    if not present():
        return None
    try:
        return getattr(importlib.import_module(f"{__package__}.{module_name()}"), name)
    except (ImportError, AttributeError):
        return None
