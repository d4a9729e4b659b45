"""One BLAS thread in an entry point's process (``run_scenario.py``, ``python -m sumo_vring.<module>``), set
before numpy is first imported; a plain ``import sumo_vring`` (a library user's process) is left alone.

numpy's OpenBLAS starts a thread per core at numpy's import, and the threads spin a while waiting for work:
``python -c "import numpy"`` costs 0.24 s of CPU with them and 0.14 s with one thread (the same wall time on an
idle machine). Every process pays that again (a study's workers and the figure worker, which then spin
against each other on a small machine). The commands' matrices are small (characteristic and generator
matrices of a few hundred rows at most), where a second BLAS thread gains nothing, and their parallel work is
in worker processes. A value the user set is kept.
"""

from __future__ import annotations

import os

#: the thread-count variables of OpenBLAS (OpenMP builds read OMP_NUM_THREADS) and MKL
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def one_blas_thread() -> None:
    """Each variable of :data:`BLAS_THREAD_VARIABLES` the environment does not set: 1 (inherited by every
    process started afterwards)."""
    for var in BLAS_THREAD_VARIABLES:
        os.environ.setdefault(var, "1")
