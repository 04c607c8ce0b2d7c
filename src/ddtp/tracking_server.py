"""A team's MLflow tracking server: ``mlflow server`` with PostgreSQL as its backend store and a
folder as its artifact root, all under one folder (``.mlflow-server/`` at the project root,
gitignored)::

    python -m ddtp.tracking_server start            # or: make server
    export MLFLOW_TRACKING_URI=http://127.0.0.1:5001 # every stage, sweep and `dvc repro` logs there
    python -m ddtp.tracking_server stop

Why a server: the default SQLite file serves the jobs of one machine (they take turns on it under
:mod:`ddtp.tracking`'s file lock), not jobs on several machines (a SLURM or Ray sweep), and not a
team browsing one set of runs.  PostgreSQL takes concurrent writers; the artifacts go through the
server (``--artifacts-destination``: clients need no access to the folder, only to the server).

What runs, and where:

- PostgreSQL (Debian's ``postgresql``; ``initdb``/``pg_ctl`` found on ``PATH`` or under
  ``/usr/lib/postgresql/<version>/bin``), its cluster in ``<folder>/postgres/data``, listening on
  127.0.0.1 only (its one client is ``mlflow server`` on the same machine), password
  authentication (scram-sha-256) with a password generated at the first start and kept in
  ``<folder>/postgres/password`` (mode 600).  PostgreSQL refuses to run as root: started by root,
  it runs as the ``postgres`` user, who must be able to reach the folder.
- ``mlflow server`` on ``host:port`` (127.0.0.1 by default; ``--host 0.0.0.0`` serves the team's
  network), its log in ``<folder>/mlflow.log``, its pid in ``<folder>/mlflow.pid``.

The cluster, the database and the artifacts persist across stop/start.  :class:`TrackingServer`
is also a context manager (the tests start one on free ports)."""

from __future__ import annotations

import argparse
import contextlib
import glob
import os
import pwd
import secrets
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

from ddtp.browse import mlflow_answers
from ddtp.errors import ConfigError

PG_USER = "mlflow"  # the database role that owns the store
PG_SYSTEM_USER = "postgres"  # the account PostgreSQL runs as when this is started by root


@dataclass(frozen=True)
class ServerSettings:
    """Where the server keeps its state and where it answers (the command line's options)."""

    folder: Path = Path(".mlflow-server")
    host: str = "127.0.0.1"  # mlflow server's address (0.0.0.0: every interface)
    port: int = 5001  # mlflow server (5000 is `make ui`'s)
    pg_port: int = 5433  # PostgreSQL, on 127.0.0.1 only (5432 is a system cluster's)
    database: str = "mlflow"
    workers: int = 2  # mlflow server's worker processes
    start_timeout_s: float = 120.0


def postgres_bin(name: str) -> str:
    """A PostgreSQL server program (``initdb``, ``pg_ctl``): on ``PATH``, else the newest of
    ``/usr/lib/postgresql/*/bin`` (Debian keeps them off ``PATH``)."""
    found = shutil.which(name)
    if found:
        return found
    versions = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"), key=lambda p: int(Path(p).parts[4]))
    if not versions:
        raise FileNotFoundError(
            f"no PostgreSQL {name} on PATH or in /usr/lib/postgresql (Debian: apt install postgresql)"
        )
    return versions[-1]


class TrackingServer:
    """PostgreSQL + ``mlflow server`` under ``settings.folder`` (see the module's docstring)."""

    def __init__(self, settings: ServerSettings = ServerSettings()) -> None:
        self.settings = replace(settings, folder=Path(settings.folder).resolve())
        self.pg_root = self.settings.folder / "postgres"
        self.pg_data = self.pg_root / "data"
        self._as_root = os.geteuid() == 0

    # ------------------------------------------------------------------ addresses ----
    @property
    def uri(self) -> str:
        """The tracking URI clients set (``MLFLOW_TRACKING_URI``)."""
        host = "127.0.0.1" if self.settings.host in ("0.0.0.0", "::") else self.settings.host
        return f"http://{host}:{self.settings.port}"

    @property
    def backend_uri(self) -> str:
        """The PostgreSQL store, as ``mlflow server --backend-store-uri`` takes it."""
        s = self.settings
        return f"postgresql+psycopg://{PG_USER}:{self._password()}@127.0.0.1:{s.pg_port}/{s.database}"

    def _password(self) -> str:
        return (self.pg_root / "password").read_text().strip()

    # ------------------------------------------------------------------ PostgreSQL ----
    def _pg(self, *args: str) -> subprocess.CompletedProcess[str]:
        cmd = [*args]
        if self._as_root:  # PostgreSQL refuses root
            cmd = ["runuser", "-u", PG_SYSTEM_USER, "--", *cmd]
        return subprocess.run(cmd, capture_output=True, text=True)

    def _init_cluster(self) -> None:
        if (self.pg_data / "PG_VERSION").is_file():
            return
        self.pg_root.mkdir(parents=True, exist_ok=True)
        pw = self.pg_root / "password"
        pw.write_text(secrets.token_hex(16) + "\n")
        pw.chmod(0o600)
        if self._as_root:
            user = pwd.getpwnam(PG_SYSTEM_USER)
            os.chown(self.pg_root, user.pw_uid, user.pw_gid)
            os.chown(pw, user.pw_uid, user.pw_gid)
            if self._pg("test", "-w", str(self.pg_root)).returncode != 0:
                raise ConfigError(
                    f"{self.settings.folder}: the {PG_SYSTEM_USER} user cannot reach it (PostgreSQL runs as "
                    f"{PG_SYSTEM_USER} when started by root); choose a folder whose parents it can enter"
                )
        res = self._pg(
            postgres_bin("initdb"),
            "-D",
            str(self.pg_data),
            "-U",
            PG_USER,
            f"--pwfile={pw}",
            "--auth=scram-sha-256",
            "--encoding=UTF8",
            "--no-instructions",
        )
        if res.returncode != 0:
            raise RuntimeError(f"initdb failed: {res.stderr.strip()[-2000:]}")

    def _pg_running(self) -> bool:
        return self._pg(postgres_bin("pg_ctl"), "status", "-D", str(self.pg_data)).returncode == 0

    def _start_postgres(self) -> None:
        if self._pg_running():
            return
        opts = f"-p {self.settings.pg_port} -c listen_addresses=127.0.0.1 -c unix_socket_directories=''"
        res = self._pg(
            postgres_bin("pg_ctl"),
            "start",
            "-D",
            str(self.pg_data),
            "-l",
            str(self.pg_root / "server.log"),
            "-w",
            "-t",
            str(int(self.settings.start_timeout_s)),
            "-o",
            opts,
        )
        if res.returncode != 0:
            log = self.pg_root / "server.log"
            tail = log.read_text()[-2000:] if log.is_file() else res.stderr
            raise RuntimeError(f"PostgreSQL did not start on 127.0.0.1:{self.settings.pg_port}: {tail.strip()}")

    def _create_database(self) -> None:
        import psycopg

        s = self.settings
        with psycopg.connect(
            host="127.0.0.1",
            port=s.pg_port,
            user=PG_USER,
            password=self._password(),
            dbname="postgres",
            autocommit=True,
        ) as con:
            if con.execute("SELECT 1 FROM pg_database WHERE datname = %s", (s.database,)).fetchone() is None:
                con.execute(f'CREATE DATABASE "{s.database}"')

    # ------------------------------------------------------------------ mlflow server ----
    @property
    def _pid_file(self) -> Path:
        return self.settings.folder / "mlflow.pid"

    def _mlflow_pid(self) -> int | None:
        try:
            pid = int(self._pid_file.read_text())
            os.kill(pid, 0)
            return pid
        except (OSError, ValueError):
            return None

    def _healthy(self) -> bool:
        return mlflow_answers(self.uri)

    def _start_mlflow(self) -> None:
        if self._mlflow_pid() is not None:
            return
        s = self.settings
        artifacts = s.folder / "artifacts"
        artifacts.mkdir(parents=True, exist_ok=True)
        log = open(s.folder / "mlflow.log", "a")
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "mlflow",
                "server",
                "--backend-store-uri",
                self.backend_uri,
                "--artifacts-destination",
                str(artifacts),
                "--host",
                s.host,
                "--port",
                str(s.port),
                "--workers",
                str(s.workers),
            ],
            stdin=subprocess.DEVNULL,
            stdout=log,
            stderr=log,
            start_new_session=True,
            env={**os.environ, "MLFLOW_DISABLE_TELEMETRY": "true"},
        )
        self._pid_file.write_text(str(proc.pid))
        deadline = time.monotonic() + s.start_timeout_s
        while not self._healthy():
            if proc.poll() is not None or time.monotonic() > deadline:
                self._stop_mlflow()
                tail = (s.folder / "mlflow.log").read_text()[-2000:]
                raise RuntimeError(
                    f"mlflow server did not answer on {self.uri} within {s.start_timeout_s:.0f} s: {tail}"
                )
            time.sleep(0.5)

    def _stop_mlflow(self) -> None:
        pid = self._mlflow_pid()
        if pid is not None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(pid, signal.SIGTERM)
            deadline = time.monotonic() + 30
            while self._mlflow_pid() is not None and time.monotonic() < deadline:
                with contextlib.suppress(ChildProcessError):
                    os.waitpid(pid, os.WNOHANG)
                time.sleep(0.2)
        self._pid_file.unlink(missing_ok=True)

    # ------------------------------------------------------------------ the whole ----
    def start(self) -> str:
        """Start PostgreSQL (creating its cluster and database the first time) and ``mlflow server``;
        returns the tracking URI once the server answers.  Starting a running server does nothing."""
        self.settings.folder.mkdir(parents=True, exist_ok=True)
        self._init_cluster()
        self._start_postgres()
        try:
            self._create_database()
            self._start_mlflow()
        except BaseException:
            self.stop()  # nothing left running
            raise
        return self.uri

    def stop(self) -> None:
        """Stop ``mlflow server``, then PostgreSQL (fast shutdown: open sessions are rolled back)."""
        self._stop_mlflow()
        if self.pg_data.is_dir() and self._pg_running():
            res = self._pg(postgres_bin("pg_ctl"), "stop", "-D", str(self.pg_data), "-m", "fast", "-w")
            if res.returncode != 0:
                raise RuntimeError(f"PostgreSQL did not stop: {res.stderr.strip()}")

    def running(self) -> bool:
        """Whether both processes are up and the server answers; on two busy cores a worker may take more
        than the start loop's 2 s to answer, so the status check waits up to 15 s."""
        return self._mlflow_pid() is not None and mlflow_answers(self.uri, timeout_s=15.0) and self._pg_running()

    def __enter__(self) -> TrackingServer:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()


def main(argv: list[str] | None = None) -> int:
    d = ServerSettings()
    ap = argparse.ArgumentParser(prog="python -m ddtp.tracking_server", description=__doc__.split("\n\n")[0])
    ap.add_argument("action", choices=["start", "stop", "status"])
    ap.add_argument("--folder", type=Path, default=d.folder, help=f"state folder (default {d.folder})")
    ap.add_argument("--host", default=d.host, help=f"mlflow server's address (default {d.host})")
    ap.add_argument("--port", type=int, default=d.port, help=f"mlflow server's port (default {d.port})")
    ap.add_argument(
        "--pg-port", type=int, default=d.pg_port, help=f"PostgreSQL's port on 127.0.0.1 (default {d.pg_port})"
    )
    ap.add_argument("--workers", type=int, default=d.workers, help=f"mlflow server workers (default {d.workers})")
    args = ap.parse_args(argv)
    server = TrackingServer(
        ServerSettings(folder=args.folder, host=args.host, port=args.port, pg_port=args.pg_port, workers=args.workers)
    )
    try:
        if args.action == "start":
            print(f"tracking server up: export MLFLOW_TRACKING_URI={server.start()}")
        elif args.action == "stop":
            server.stop()
            print("tracking server stopped")
        else:
            up = server.running()
            print(f"tracking server {'up at ' + server.uri if up else 'not running'}")
            return 0 if up else 1
    except (ConfigError, FileNotFoundError, RuntimeError) as exc:
        print(f"tracking server: {exc}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
