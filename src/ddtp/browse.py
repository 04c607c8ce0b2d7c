"""The pages people read, as a browser shows them: headless Chromium (Debian's ``chromium``) and a
local ``mlflow ui``, for the tests that check the results page and the MLflow UI, and for
``make screenshots`` (``scripts/screenshots.py``)."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from collections.abc import Callable, Iterator
from pathlib import Path


class Chromium:
    """Headless Chromium: a page's DOM once it has loaded, and its screenshot.

    ``wait_ms`` gives the page's scripts that much virtual time (a single-page app such as the
    MLflow UI fetches its data after the load event)."""

    def __init__(self, exe: str | None = None) -> None:
        found = exe or shutil.which("chromium") or shutil.which("chromium-browser")
        if found is None:
            raise FileNotFoundError("no chromium on PATH (Debian: apt install chromium)")
        self.exe = found

    # no network beyond loopback here: without these Chromium keeps trying Google's hosts (updates,
    # sync, QUIC probes) from every start; each run gets a fresh profile
    QUIET = (
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--disable-quic",
        "--disable-dev-shm-usage",
    )

    def _run(self, url: str, flags: list[str], wait_ms: int, timeout: float, done: Callable[[str], bool]) -> str:
        """Chromium's stdout once ``done(stdout)`` holds.  Headless Chromium hangs now and then with a
        virtual time budget, or after its work at exit (chromium/cypress reports; seen here about one
        run in ten with both cores busy): a run that has not ended after ``timeout`` s is killed, and
        its output kept when it is complete, else the run is tried again (3 tries)."""
        errors = []
        for _ in range(3):
            with tempfile.TemporaryDirectory(prefix="ddtp-chromium-") as profile:
                args = [self.exe, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", *self.QUIET]
                args += [f"--user-data-dir={profile}", *flags]
                if wait_ms:
                    args.append(f"--virtual-time-budget={wait_ms}")
                try:
                    res = subprocess.run([*args, url], capture_output=True, text=True, timeout=timeout)
                except subprocess.TimeoutExpired as exc:
                    out = exc.stdout.decode(errors="replace") if isinstance(exc.stdout, bytes) else exc.stdout or ""
                    if done(out):
                        return out
                    errors.append(f"no answer in {timeout:.0f} s")
                    continue
            if res.returncode == 0 and done(res.stdout):
                return res.stdout
            errors.append(f"exit {res.returncode}: {res.stderr[-500:]}")
        raise RuntimeError(f"chromium failed on {url}: {'; '.join(errors)}")

    def dom(
        self,
        url: str,
        wait_ms: int = 0,
        timeout: float = 60,
        until: Callable[[str], bool] | None = None,
        tries: int = 4,
    ) -> str:
        """The DOM, serialised.

        With ``until``, a page whose data has not arrived yet (``until(dom)`` false) is loaded again
        with twice the wait, up to ``tries`` loads, and the last DOM is returned whatever it holds: a
        single-page app on a loaded machine can take longer than its virtual-time budget to fetch its
        data (the MLflow UI's runs table was still empty after 5 s once in CI with both cores busy)."""
        for attempt in range(tries if until is not None else 1):
            dom = self._run(url, ["--dump-dom"], wait_ms * 2**attempt, timeout, lambda out: "</html>" in out)
            if until is None or until(dom):
                break
        return dom

    def screenshot(
        self, url: str, path: str | os.PathLike[str], size: tuple[int, int] = (1200, 1600), wait_ms: int = 0
    ) -> Path:
        """A PNG of the page's first ``size`` pixels."""
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        out.unlink(missing_ok=True)
        shot = [f"--window-size={size[0]},{size[1]}", f"--screenshot={out}"]
        self._run(url, shot, wait_ms, 60, lambda _: out.is_file() and out.read_bytes()[-12:-4] == b"\0\0\0\0IEND")
        return out


def mlflow_answers(base: str, timeout_s: float = 2.0) -> bool:
    """Whether an MLflow server (``mlflow ui`` or ``mlflow server``) at ``base`` answers its health check
    within ``timeout_s``."""
    try:
        return urllib.request.urlopen(f"{base}/health", timeout=timeout_s).status == 200
    except OSError:
        return False


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        return int(sock.getsockname()[1])


@contextlib.contextmanager
def mlflow_ui(backend_uri: str, cwd: str | os.PathLike[str], timeout_s: float = 90) -> Iterator[str]:
    """``mlflow ui`` on loopback against ``backend_uri``: yields its base URL once it answers
    (15-30 s), and stops it after."""
    port = free_port()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "mlflow",
            "ui",
            "--backend-store-uri",
            backend_uri,
            "--host",
            "127.0.0.1",
            "--port",
            str(port),
        ],
        cwd=cwd,
        env={**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true"},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + timeout_s
        while not mlflow_answers(base):
            if proc.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError(f"mlflow ui did not answer on {base} within {timeout_s:.0f} s")
            time.sleep(0.5)
        yield base
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, signal.SIGTERM)
        proc.wait(timeout=30)
