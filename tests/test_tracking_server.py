"""The team's tracking server (``ddtp.tracking_server``): PostgreSQL + ``mlflow server`` on loopback,
a sweep of two parallel jobs logging to it, and every run found there (and in PostgreSQL itself)."""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from conftest import copy_checkout
from ddtp.browse import free_port
from ddtp.tracking_server import ServerSettings, TrackingServer, postgres_bin


@pytest.fixture()
def server_folder():
    """A folder PostgreSQL can reach: started by root it runs as ``postgres``, who cannot enter
    pytest's own tmp folders (mode 700)."""
    try:
        postgres_bin("initdb")
        postgres_bin("pg_ctl")
    except FileNotFoundError as exc:
        pytest.skip(str(exc))
    path = Path(tempfile.mkdtemp(prefix="ddtp-server-", dir="/tmp"))
    path.chmod(0o755)
    yield path / "server"
    subprocess.run(["rm", "-rf", str(path)], check=False)


def run_sweep(root: Path, uri: str, seeds: list[int]) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "MLFLOW_TRACKING_URI": uri, "PYTHONPATH": str(root / "src")}
    cmd = [sys.executable, "stages/geometry.py", "-m", "profile=smoke", "hydra/launcher=cores"]
    cmd += ["hydra.launcher.n_jobs=2", f"geometry.training.seed={','.join(map(str, seeds))}", "workers=1"]
    res = subprocess.run(cmd, cwd=root, env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    return res


def test_a_two_job_sweep_logs_every_run_to_the_postgresql_server(server_folder, tmp_path):
    from mlflow.tracking import MlflowClient

    root = copy_checkout(tmp_path / "project")
    settings = ServerSettings(folder=server_folder, port=free_port(), pg_port=free_port())
    server = TrackingServer(settings)
    with server:
        assert server.running()
        run_sweep(root, server.uri, [11, 12])
        client = MlflowClient(tracking_uri=server.uri)
        exp = client.get_experiment_by_name("ddtp-chapter-2")
        assert exp.tags["mlflow.experimentKind"] == "custom_model_development"
        runs = client.search_runs([exp.experiment_id], "tags.stage = 'geometry'")
        (parent,) = [r for r in runs if r.info.run_name == "geometry-sweep"]
        jobs = [r for r in runs if r.data.tags.get("mlflow.parentRunId") == parent.info.run_id]
        assert sorted(r.data.params["geometry.training.seed"] for r in jobs) == ["11", "12"]
        assert all(r.info.status == "FINISHED" for r in jobs)
        for job in jobs:  # the artifacts went through the server into its artifact root
            assert "geometry.json" in [a.path for a in client.list_artifacts(job.info.run_id)]
            assert list((server_folder / "artifacts").glob(f"*/{job.info.run_id}/artifacts/geometry.json"))

        import psycopg

        with psycopg.connect(server.backend_uri.replace("postgresql+psycopg", "postgresql")) as con:
            ids = {row[0] for row in con.execute("SELECT run_uuid FROM runs").fetchall()}
        assert {parent.info.run_id, *(r.info.run_id for r in jobs)} <= ids  # the store is PostgreSQL

    assert not server.running()
    with TrackingServer(settings) as again:  # the runs outlive a restart
        client = MlflowClient(tracking_uri=again.uri)
        exp = client.get_experiment_by_name("ddtp-chapter-2")
        assert len(client.search_runs([exp.experiment_id], "tags.stage = 'geometry'")) == 3
