"""A warm interpreter that starts the project's commands as new processes, one fork each (the tests' fast path
for commands that are refused or finish in a moment; see :func:`run`).

Most of a refused command's time is its interpreter starting and importing numpy and the package (~0.3 s of
CPU of ~0.36 s): 500 hostile-input tests pay that 500 times. The server here is started once per test process,
imports those modules once and then forks per command. The child is a process of its own like any other: its
own working directory, environment, argv, standard streams (stdin /dev/null, stdout and stderr captured), its
exit code, its own signals and exit handlers; it runs the entry point exactly as ``python SCRIPT`` or ``python
-m MODULE`` would (:func:`runpy.run_path`, :func:`runpy._run_module_as_main`), with the start-up guard those
entry points put in place first (:func:`sumo_vring.core.interrupts.guard_start`). What differs: the modules
imported before the fork are not imported again (they only ever import, never run a command, so their state is
the fresh one), and sys.orig_argv names the server. A test that measures a start-up or sends a signal starts a
real interpreter (``tests/hostile/harness.py``: ``start``, ``startup_cpu``); ``SUMO_VRING_TEST_FORK=0`` runs
every command in a new interpreter instead.

Protocol (lines of JSON on the server's stdin/stdout): a request ``{"argv", "cwd", "env", "out", "err"}``; the
server answers ``{"pid": ...}`` once the child exists and ``{"returncode": ...}`` when it has ended (negative:
killed by that signal, as :mod:`subprocess` says).
"""

from __future__ import annotations

import json
import os
import select
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

#: the modules the commands import anyway (not their ``__main__`` modules, which the child runs): imported once
#: in the server, before any fork
WARM = ("numpy", "sumo_vring.core.interrupts", "sumo_vring.core.cli_common", "sumo_vring.cli",
        "sumo_vring.sweep.cli", "sumo_vring.analysis.laws", "sumo_vring.analysis.stability",
        "sumo_vring.study.cli", "sumo_vring.energy_study", "sumo_vring.compare", "sumo_vring.identify")


def enabled() -> bool:
    return os.environ.get("SUMO_VRING_TEST_FORK", "1") != "0"


# ---- the server side ----------------------------------------------------------------------------------------

def _child(req: dict) -> None:
    """In the forked child: become the command's process and run it; never returns."""
    code = 1
    try:
        for fd, path, mode in ((0, os.devnull, os.O_RDONLY), (1, req["out"], os.O_WRONLY),
                               (2, req["err"], os.O_WRONLY)):   # first: nothing may reach the server's pipe
            new = os.open(path, mode)
            os.dup2(new, fd)
            os.close(new)
        sys.stdin = open(0, closefd=False)   # the server's reader may hold read-ahead of its own pipe
        os.chdir(req["cwd"])
        os.environ.clear()
        os.environ.update(req["env"])
        argv = req["argv"]
        import runpy
        from sumo_vring.core import interrupts
        if argv[0] == "-m":
            module = argv[1]
            sys.argv = ["-m", *argv[2:]]
            sys.path[0] = os.getcwd()
            interrupts.guard_start(f"python -m {module}")
            sys.modules.pop(module, None)    # warm as a dependency of another command: run afresh as __main__
            runpy._run_module_as_main(module, alter_argv=True)
        else:
            script = os.path.abspath(argv[0])
            sys.argv = [argv[0], *argv[1:]]
            sys.path[0] = os.path.dirname(script)
            entry = _entry_point(script)
            if entry:
                interrupts.guard_start(entry)
            runpy.run_path(script, run_name="__main__")
        code = 0
    except SystemExit as exc:
        code = _exit_status(exc.code)
    except BaseException:                    # as the interpreter does: the traceback, exit 1
        sys.excepthook(*sys.exc_info())
        code = 1
    try:
        import threading
        threading._shutdown()                # non-daemon threads are joined, then the exit handlers run
        import atexit
        atexit._run_exitfuncs()
        sys.stdout.flush()
        sys.stderr.flush()
    except SystemExit as exc:
        code = _exit_status(exc.code)
    except BaseException:
        code = code or 1
    os._exit(code)


def _exit_status(value) -> int:
    if value is None:
        return 0
    if isinstance(value, int):
        return value & 0xFF
    print(value, file=sys.stderr)
    return 1


def _entry_point(script: str) -> str | None:
    """The ENTRY_POINT a script sets before importing sumo_vring.core.interrupts (run_scenario.py)."""
    for line in Path(script).read_text().splitlines():
        if line.startswith("ENTRY_POINT = "):
            return line.split("=", 1)[1].split("#", 1)[0].strip().strip("\"'")
    return None


def serve() -> None:
    import importlib
    for name in WARM:
        importlib.import_module(name)
    out = sys.stdout
    for line in sys.stdin:
        req = json.loads(line)
        out.flush()
        sys.stderr.flush()
        pid = os.fork()
        if pid == 0:
            _child(req)
        out.write(json.dumps({"pid": pid}) + "\n")
        out.flush()
        _, status = os.waitpid(pid, 0)
        out.write(json.dumps({"returncode": os.waitstatus_to_exitcode(status)}) + "\n")
        out.flush()


# ---- the test side ------------------------------------------------------------------------------------------

_server: subprocess.Popen | None = None


def _start() -> subprocess.Popen:
    global _server
    if _server is None or _server.poll() is not None:
        _server = subprocess.Popen([sys.executable, __file__], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                   text=True, cwd=Path(__file__).resolve().parents[1])
    return _server


def _reply(server: subprocess.Popen, timeout: float | None) -> dict:
    ready, _, _ = select.select([server.stdout], [], [], timeout)
    if not ready:
        raise TimeoutError
    line = server.stdout.readline()
    if not line:
        raise RuntimeError(f"the fork server ended (exit {server.wait()})")
    return json.loads(line)


def run(argv: list[str], *, cwd: Path, env: dict, timeout: float) -> subprocess.CompletedProcess:
    """``python *argv`` in ``cwd`` with environment ``env`` and stdin /dev/null, forked from the warm server:
    its exit code, stdout and stderr (text), as :func:`subprocess.run` with ``capture_output=True`` gives them.
    On ``timeout`` the command is killed and :class:`subprocess.TimeoutExpired` raised."""
    server = _start()
    with tempfile.TemporaryDirectory(prefix="forkserver-") as tmp:
        out, err = Path(tmp, "out"), Path(tmp, "err")
        out.touch()
        err.touch()
        req = {"argv": list(map(str, argv)), "cwd": str(cwd), "env": dict(env), "out": str(out), "err": str(err)}
        server.stdin.write(json.dumps(req) + "\n")
        server.stdin.flush()
        pid = _reply(server, None)["pid"]
        try:
            rc = _reply(server, timeout)["returncode"]
        except TimeoutError:
            os.kill(pid, signal.SIGKILL)
            _reply(server, None)
            raise subprocess.TimeoutExpired(argv, timeout) from None
        read = lambda p: p.read_bytes().decode("utf-8", "replace").replace("\r\n", "\n")  # noqa: E731
        return subprocess.CompletedProcess(argv, rc, read(out), read(err))


if __name__ == "__main__":
    serve()
