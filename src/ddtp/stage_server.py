"""Stage commands forked from a warm interpreter instead of started cold.

Every stage of the DAG is a Python script that imports torch, MLflow, CasADi, pandas and Hydra
before it does anything and tears them down at exit: 4.2-5.3 s of CPU per stage on this 2-core
machine (45 stages: about 40 % of the smoke DAG's CPU time), 0.05 s in a warm child.  A :class:`StageServer` is one interpreter that has imported them once (``python -m
ddtp.stage_server``, the thread variables of :data:`ddtp.parallel.THREAD_VARIABLES` set before,
as a cold start would read them); for each command ``python <script.py> [args]`` it forks a child
that does what ``python`` does with it:

- a process group of its own (``start_new_session``), the given cores, folder and environment;
- stdout and stderr to one file (or stderr to a second one, ``"err"``), stdin from ``/dev/null``;
- ``sys.argv = [script, *args]``, the script's folder first on ``sys.path``, the script run as
  ``__main__``; its exit code is the interpreter's (0, ``sys.exit``'s, 1 after a traceback), and
  it ends as an interpreter ends (non-daemon threads joined, atexit handlers, streams flushed) but
  for the teardown of the preloaded modules, which a forked child need not do (``os._exit``, as in
  :mod:`multiprocessing`'s forked children): a file a script leaves open is flushed only if it
  is closed by then, as after any ``os._exit``.

The server answers on its stdout, one JSON object per line: ``{"id", "pid"}`` once a child runs and
``{"id", "rc", "cpu_s"}`` when it has ended (``cpu_s``: user + system seconds of the child and of
the processes it waited for, as :func:`os.wait4` reports).  :func:`ddtp.repro.dvc_runner` sends it
the stage commands that have this form; anything else runs under the shell as before.
"""

from __future__ import annotations

import atexit
import json
import os
import runpy
import shlex
import sys
import threading
import traceback
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import IO, Any, NoReturn

# what every stage imports; loaded once by the server (ddtp.cli pulls in Hydra and the config schema), then
# what most stages import beside it: the figures (matplotlib, Agg), the GP kernels (sklearn), SciPy's
# solvers and OSQP (0.3-1.5 s a stage after the first group, measured here; 0.01-0.06 s with these loaded)
PRELOAD = (
    *("numpy", "pandas", "scipy.linalg", "torch", "mlflow", "casadi", "hydra", "omegaconf", "ddtp.cli"),
    *("ddtp.plotting.chapter2", "ddtp.plotting.chapter3", "ddtp.plotting.chapter4"),
    *("sklearn.gaussian_process.kernels", "scipy.stats", "scipy.interpolate", "scipy.optimize", "scipy.spatial"),
    "osqp",
)


def python_script(cmd: str, cwd: Path) -> list[str] | None:
    """``[script, *args]`` if the shell command ``cmd``, run in ``cwd``, is ``python <script.py> [args]``
    and the shell would only split it into words and remove quotes; else None.  A word such as
    ``train.datasets=[gen1,gen2]`` is a pattern to the shell, left as it is when it names no file
    (the shell's rule), so it counts as plain unless it matches one."""
    import glob

    if any(ch in cmd for ch in "|&;<>()$`\\{}~\n#"):
        return None
    try:
        words = shlex.split(cmd)
    except ValueError:
        return None
    if len(words) < 2 or words[0] not in ("python", "python3") or not words[1].endswith(".py"):
        return None
    if any(glob.has_magic(w) and glob.glob(w, root_dir=cwd) for w in words):
        return None
    return words[1:]


def _child(req: Mapping[str, Any]) -> None:
    """In the forked child: become ``python <script> [args]`` (module docstring). Never returns to the
    server's loop: it ends with SystemExit, or an exception the interpreter reports, as python would;
    a child that cannot set itself up (its folder or its log files) ends with 127 at once."""
    try:
        os.setsid()
        if req.get("cpus") and hasattr(os, "sched_setaffinity"):
            os.sched_setaffinity(0, set(req["cpus"]))
        os.chdir(req["cwd"])
        os.environ.update(req.get("env") or {})
        out = os.open(req["out"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        err = os.open(req["err"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644) if req.get("err") else out
        null = os.open(os.devnull, os.O_RDONLY)
        os.dup2(null, 0)
        os.dup2(out, 1)
        os.dup2(err, 2)
        for fd in {out, err, null}:
            os.close(fd)
    except BaseException:  # noqa: BLE001 - never back into the server's loop
        os._exit(127)
    sys.stdin = open(0, encoding="utf-8", closefd=False)  # noqa: SIM115
    sys.stdout = open(1, "w", buffering=1, encoding="utf-8", errors="backslashreplace", closefd=False)  # noqa: SIM115
    sys.stderr = open(2, "w", buffering=1, encoding="utf-8", errors="backslashreplace", closefd=False)  # noqa: SIM115
    script, *args = req["argv"]
    sys.argv = [script, *args]
    sys.path[0] = str(Path(script).resolve().parent)
    try:
        runpy.run_path(script, run_name="__main__")
        code = 0
    except SystemExit as exc:  # as the interpreter maps it: None 0, an int itself, anything else printed, 1
        code = _exit_code(exc.code)
    except BaseException:  # noqa: BLE001 - reported as python reports an uncaught exception
        traceback.print_exc()
        code = 1
    exit_without_teardown(code)


def exit_without_teardown(code: int) -> NoReturn:
    """End the process as the interpreter's exit does up to its teardown: non-daemon threads joined,
    atexit handlers (weakref finalizers among them), the standard streams flushed, then ``os._exit``.
    The teardown of the loaded modules (torch, MLflow, CasADi: 0.7-1.6 s of CPU here, measured on a
    script that only imports them) is skipped, as multiprocessing's forked children skip it; C's stdio
    buffers are flushed too (what IPOPT or CasADi printed), but a buffered Python file still open is
    not.  A stage's child of the server ends so, and a stage started cold too
    (:func:`ddtp.cli.stage_main`)."""
    import ctypes

    threading._shutdown()  # type: ignore[attr-defined]
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):
        pass
    os._exit(code)


def _exit_code(code: object) -> int:
    if code is None:
        return 0
    if isinstance(code, int):
        return code & 0xFF
    print(code, file=sys.stderr)
    return 1


def serve(stdin: IO[str], stdout: IO[str]) -> None:
    """The server's loop: a request per line of ``stdin`` (``{"id", "argv", "cwd", "env", "cpus",
    "out"}``, optionally ``"err"``), answers on ``stdout``; returns when ``stdin`` closes and every
    child has ended."""
    for name in PRELOAD:
        __import__(name)
    state = threading.Lock()
    write = threading.Lock()
    running: dict[int, int] = {}  # pid -> request id
    alive = threading.Semaphore(0)  # one release per child started; the reaper waits on it
    done = threading.Event()

    def say(msg: Mapping[str, Any]) -> None:
        with write:
            stdout.write(json.dumps(msg) + "\n")
            stdout.flush()

    def reap() -> None:
        while True:
            alive.acquire()
            if done.is_set() and not running:
                return
            pid, status, usage = os.wait4(-1, 0)
            with state:  # the fork and its entry happen under this lock: the entry is there
                rid = running.pop(pid, None)
            if rid is not None:
                say({"id": rid, "rc": os.waitstatus_to_exitcode(status), "cpu_s": usage.ru_utime + usage.ru_stime})

    reaper = threading.Thread(target=reap, daemon=True)
    reaper.start()
    for line in stdin:
        if not line.strip():
            continue
        req = json.loads(line)
        with state:
            pid = os.fork()
            if pid == 0:
                _child(req)
            running[pid] = req["id"]
        alive.release()
        say({"id": req["id"], "pid": pid})
    done.set()
    alive.release()  # wake the reaper; it returns once the last child has been reaped
    reaper.join()


class StageServer:
    """One warm server (module docstring) with ``threads`` in the thread variables, started on first
    use; :meth:`run` is safe to call from several threads at once (one child each).  ``env``: variables
    set in the server's environment beside this process's (``PYTHONPATH`` to preload another copy's
    library), a value of None removing one."""

    def __init__(self, threads: int, scratch: Path, env: Mapping[str, str | None] | None = None) -> None:
        import subprocess

        from ddtp.parallel import THREAD_VARIABLES

        env = {**os.environ, **(env or {}), **{v: str(threads) for v in THREAD_VARIABLES}}
        env = {k: v for k, v in env.items() if v is not None}
        self.scratch = scratch
        scratch.mkdir(parents=True, exist_ok=True)
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "ddtp.stage_server"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            env=env,
            text=True,
            start_new_session=True,
        )
        self._lock = threading.Lock()
        self._next = 0
        self._waiting: dict[int, tuple[threading.Event, threading.Event, dict[str, Any]]] = {}
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            msg = json.loads(line)
            with self._lock:
                started, ended, box = self._waiting[msg["id"]]
            box.update(msg)
            (ended if "rc" in msg else started).set()
        with self._lock:  # the server has gone: nobody waits for ever
            for started, ended, box in self._waiting.values():
                box.setdefault("rc", None)
                started.set()
                ended.set()

    def run(
        self,
        argv: Sequence[str],
        cpus: Sequence[int],
        cwd: Path,
        env: Mapping[str, str],
        on_start: Callable[[int], None] | None = None,
        on_end: Callable[[int], None] | None = None,
        stderr: Path | None = None,
    ) -> tuple[int, str, float] | None:
        """``argv`` (``[script, *args]``) run as ``python`` would in a child of the server: (exit code,
        output, CPU s), or None if the server could not start it.  ``on_start(pid)`` and
        ``on_end(pid)`` are called around the child (the caller's list of running process groups).
        With ``stderr``, the child's stderr goes to that file (the caller reads it) and the output is
        its stdout alone."""
        if self.proc.poll() is not None or self.proc.stdin is None:
            return None
        started, ended, box = threading.Event(), threading.Event(), {}
        with self._lock:
            rid = self._next
            self._next += 1
            self._waiting[rid] = (started, ended, box)
        out = self.scratch / f"stage-{rid}.log"
        req = {"id": rid, "argv": list(argv), "cwd": str(cwd), "env": dict(env), "cpus": list(cpus), "out": str(out)}
        if stderr is not None:
            req["err"] = str(stderr)
        try:
            with self._lock:
                self.proc.stdin.write(json.dumps(req) + "\n")
                self.proc.stdin.flush()
        except OSError:
            return None
        started.wait()
        pid = box.get("pid")
        if pid is None:
            return None
        if on_start is not None:
            on_start(pid)
        try:
            ended.wait()
        finally:
            if on_end is not None:
                on_end(pid)
        with self._lock:
            self._waiting.pop(rid, None)
        output = out.read_text(errors="replace") if out.exists() else ""
        out.unlink(missing_ok=True)
        if box["rc"] is None:
            return -9, output + "\nddtp.stage_server: the server ended before the stage did\n", 0.0
        return int(box["rc"]), output, float(box["cpu_s"])

    def close(self) -> None:
        if self.proc.stdin is not None and not self.proc.stdin.closed:
            try:
                self.proc.stdin.close()
            except OSError:
                pass
        try:
            self.proc.wait(timeout=10)
        except Exception:  # noqa: BLE001 - a child still running: the server stays until it ends
            pass


if __name__ == "__main__":
    serve(sys.stdin, sys.stdout)
