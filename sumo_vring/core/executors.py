"""Where the runs of a sweep, an energy study or a study are computed: in this process
(:class:`InlineExecutor`), a local process pool (:func:`worker_init`, :func:`stop_pool`, :func:`completed`)
or a dask.distributed scheduler (:func:`scheduler_executor`); ``--workers`` checks and the progress bar.
One SUMO per worker process, as libsumo allows one instance per process."""

from __future__ import annotations

import contextlib
import os
import signal
import sys
from concurrent.futures import Executor, Future, ProcessPoolExecutor, as_completed
from typing import Iterator, Sequence

from sumo_vring.core.cli_common import pending_signals, signals_deferred
from sumo_vring.core.errors import SweepError


#: how long ``--scheduler`` may take to connect [s]
SCHEDULER_TIMEOUT = 5.0
#: how long an interrupted pool's workers get to end on SIGTERM before they are killed [s]
STOP_GRACE = 2.0
#: local worker processes allowed per core (``--workers``)
WORKERS_PER_CORE = 4


class InlineExecutor(Executor):
    """Runs every task at submit time in this process (serial sweeps, debugging, tests)."""

    def submit(self, fn, /, *args, **kwargs) -> Future:
        fut: Future = Future()
        try:
            fut.set_result(fn(*args, **kwargs))
        except BaseException as exc:  # noqa: BLE001 - handed to the caller through the future
            fut.set_exception(exc)
        return fut


def worker_init() -> None:
    """Pool workers leave Ctrl-C to the main process (which stops them) and die quietly on SIGTERM.

    A worker is forked inside :func:`signals_deferred`: a SIGTERM it got before this ran is acted on now."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if signal.SIGTERM in pending_signals:
        os.kill(os.getpid(), signal.SIGTERM)
    pending_signals.clear()


def stop_pool(pool: ProcessPoolExecutor) -> None:
    """Interrupted: drop the queued tasks and end the running ones now instead of waiting for them.

    The futures are not cancelled from here: Python 3.11's pool manager thread would then mark them
    broken after they were cancelled and print an InvalidStateError traceback.

    A worker can outlive SIGTERM (seen once, in an interruption that came while the pool was forking: a
    worker blocked on the task queue's lock that a terminated one held, and the manager thread spinning
    while it waited for it, so the command never ended): a worker still alive after :data:`STOP_GRACE`
    seconds is killed (SIGKILL)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())   # shutdown() forgets them
    manager = getattr(pool, "_executor_manager_thread", None)
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.terminate()
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.join(STOP_GRACE)
            if proc.is_alive():
                proc.kill()
    if manager is not None:          # it winds the pool up; left running, it races the exit handlers
        manager.join(timeout=30)


def completed(executor: Executor, tasks: Sequence, futures: list[Future], submit) -> Iterator[Future]:
    """The futures of ``tasks`` as they complete (appended to ``futures`` as they are submitted).

    An :class:`InlineExecutor` computes at submit time, so each of its results is handed back before the
    next task starts (and so written, and kept if interrupted). A process pool forks its workers while the
    tasks are submitted: no interruption meanwhile (:func:`signals_deferred`)."""
    if isinstance(executor, InlineExecutor):
        for task in tasks:
            futures.append(submit(task))
            yield futures[-1]
        return
    with signals_deferred() if isinstance(executor, ProcessPoolExecutor) else contextlib.nullcontext():
        futures.extend(submit(task) for task in tasks)
    yield from as_completed(futures)


class NoBar:
    """The bar where none shows (tqdm is then not imported)."""

    def __enter__(self) -> NoBar:
        return self

    def __exit__(self, *exc) -> None:
        pass

    def update(self, n: int = 1) -> None:
        pass


def progress_bar(progress: bool | None, **kw):
    """A tqdm bar on stderr; ``progress`` True: always, None: only when stderr is a terminal, False: never."""
    if not progress and not (progress is None and sys.stderr.isatty()):
        return NoBar()
    from tqdm import tqdm
    return tqdm(file=sys.stderr, disable=None if progress is None else not progress, dynamic_ncols=True, **kw)


def check_workers(flag: str, value: int | None, *, local: bool = True) -> None:
    """``--workers`` / ``--chunk-size``: >= 1; local worker processes at most WORKERS_PER_CORE per core."""
    if value is None:
        return
    if value < 1:
        raise SweepError(f"{flag} {value}: must be >= 1")
    if local and flag == "--workers":
        cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
        if value > WORKERS_PER_CORE * cores:
            raise SweepError(f"{flag} {value}: at most {WORKERS_PER_CORE} local processes per core "
                             f"({WORKERS_PER_CORE * cores} on this machine's {cores} cores)")


def dask_client(address: str, *, timeout: float = SCHEDULER_TIMEOUT):
    """A dask.distributed Client of the scheduler at ``address`` (SweepError, one line, if it cannot be
    reached within ``timeout`` seconds)."""
    try:
        from dask.distributed import Client
    except ImportError:
        raise SweepError("--scheduler: needs dask.distributed (pip install 'sumo-vring[dask]')") from None
    import logging
    quiet = [logging.getLogger(name) for name in ("distributed", "distributed.client", "distributed.comm.core")]
    levels = [log.level for log in quiet]
    for log in quiet:
        log.setLevel(logging.CRITICAL)
    try:
        return Client(address, timeout=timeout)
    except Exception as exc:  # noqa: BLE001 - OSError (timeout), ValueError (address), AssertionError (port)
        why = " ".join(str(exc).split()) or type(exc).__name__
        raise SweepError(f"--scheduler {address!r}: cannot connect within {timeout:g} s: {why}") from None
    finally:
        for log, level in zip(quiet, levels):
            log.setLevel(level)


def dask_executor(address: str) -> Executor:
    """A concurrent.futures executor on the dask.distributed scheduler at ``address``."""
    return dask_client(address).get_executor()


@contextlib.contextmanager
def scheduler_executor(address: str | None):
    """The dask executor of ``--scheduler`` (None: yield None, the local pool), closed on leaving."""
    if address is None:
        yield None
        return
    client = dask_client(address)
    try:
        yield client.get_executor()
    finally:
        with contextlib.suppress(Exception):
            client.close(timeout=SCHEDULER_TIMEOUT)
