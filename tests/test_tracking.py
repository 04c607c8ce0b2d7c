"""ddtp.tracking: a stage's run recorded, spooled, and written to MLflow by the detached writer."""

from __future__ import annotations

import dataclasses
import time

from conftest import smoke_config
from ddtp.cli import StageContext
from ddtp.io import read_json
from ddtp.tracking import EXPERIMENT_KIND, SPOOL_DIR, flush, numeric_leaves, publish, stage_run


def _runs(root):
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{root / 'mlflow.db'}")
    exp = client.get_experiment_by_name("ddtp")
    return client, client.search_runs([exp.experiment_id]) if exp else []


def _log_a_stage(root, deferred: bool):
    cfg = smoke_config()
    cfg = dataclasses.replace(cfg, tracking=dataclasses.replace(cfg.tracking, deferred=deferred))
    started = time.time() - 2.0
    ctx = StageContext("demo", root, root, started_s=started)
    table = root / "table.md"
    table.write_text("| a |\n|---|\n| 1 |\n")
    with stage_run(cfg, ctx, {"campaign": "c1"}) as log:
        log.metrics({"loss": 2.0}, step=1)
        log.metrics({"loss": 1.0}, step=2)
        log.artifact(table, "tables")
        with log.child("point/a", {"c": 0.5}) as child:
            child.metrics({"rms_um": 9.0}, step=0)
    table.write_text("rewritten after the stage\n")  # the run keeps what was logged
    return started


def test_a_deferred_run_is_written_by_the_detached_writer(tmp_path):
    started = _log_a_stage(tmp_path, deferred=True)
    assert list((tmp_path / SPOOL_DIR).glob("*.json")) or _runs(tmp_path)[1]  # spooled (or already written)
    for _ in range(60):  # the detached writer, or this flush, writes it
        flush(tmp_path)
        client, runs = _runs(tmp_path)
        if len(runs) == 2:
            break
        time.sleep(1.0)
    assert not list((tmp_path / SPOOL_DIR).glob("*.json"))
    (parent,) = [r for r in runs if r.info.run_name == "demo"]
    (child,) = [r for r in runs if r.info.run_name == "point/a"]
    assert child.data.tags["mlflow.parentRunId"] == parent.info.run_id
    assert parent.data.tags["stage"] == "demo" and parent.data.tags["campaign"] == "c1"
    assert parent.data.params["profile_name"] == "smoke" and child.data.params["c"] == "0.5"
    assert [m.value for m in client.get_metric_history(parent.info.run_id, "loss")] == [2.0, 1.0]
    assert abs(parent.info.start_time / 1000 - started) < 0.01  # the run spans the stage's work
    assert parent.info.end_time >= parent.info.start_time + 2000 and parent.info.status == "FINISHED"
    art = client.download_artifacts(parent.info.run_id, "tables/table.md", str(tmp_path / "dl"))
    assert open(art).read().startswith("| a |")


def test_an_immediate_run_is_written_before_the_block_ends(tmp_path):
    _log_a_stage(tmp_path, deferred=False)
    client, runs = _runs(tmp_path)
    assert sorted(r.info.run_name for r in runs) == ["demo", "point/a"]
    # a model-training experiment, so that the MLflow UI opens it on its runs table
    assert client.get_experiment_by_name("ddtp").tags[EXPERIMENT_KIND[0]] == "custom_model_development"


def test_an_experiment_made_before_the_kind_tag_gets_it(tmp_path):
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}")
    client.create_experiment("ddtp", artifact_location=(tmp_path / "mlartifacts").as_uri())
    assert EXPERIMENT_KIND[0] not in client.get_experiment_by_name("ddtp").tags
    _log_a_stage(tmp_path, deferred=False)
    assert client.get_experiment_by_name("ddtp").tags[EXPERIMENT_KIND[0]] == EXPERIMENT_KIND[1]


def test_each_chapter_has_its_experiment():
    from ddtp.tracking import experiment_for

    cfg = smoke_config()
    assert experiment_for(cfg, "sysid") == "ddtp-chapter-2" and experiment_for(cfg, "ilc_campaign") == "ddtp-chapter-3"
    assert experiment_for(cfg, "drone_flight") == "ddtp-chapter-4" and experiment_for(cfg, "report") == "ddtp"


def test_a_stage_in_two_experiments_is_refused():
    import pytest

    from ddtp.errors import ConfigError

    with pytest.raises(ConfigError, match="tracking.experiments.ddtp-chapter-3.*'sysid'"):
        smoke_config("tracking.experiments.ddtp-chapter-3=[sysid,ilc_models]")


def test_a_stages_data_inputs_are_its_dvc_deps(tmp_path):
    import hashlib
    import subprocess
    import sys

    import pandas as pd

    from ddtp.tracking import dvc_inputs

    dvc = [sys.executable, "-m", "dvc"]
    subprocess.run(["git", "init", "-q"], cwd=tmp_path, check=True)
    subprocess.run([*dvc, "init", "-q"], cwd=tmp_path, check=True)
    (tmp_path / "src").mkdir()
    (tmp_path / "src/code.py").write_text("print(1)\n")
    (tmp_path / "params.yaml").write_text("n: 1\n")
    pd.DataFrame({"t": [0.0, 0.1, 0.2], "x": [1.0, 2.0, 3.0]}).to_parquet(tmp_path / "logs.parquet")
    (tmp_path / "dvc.yaml").write_text(
        "stages:\n  fit:\n    cmd: python src/code.py\n    deps: [src/code.py, logs.parquet]\n"
        "    params: [n]\n    outs: [out.txt]\n"
    )
    (ds,) = dvc_inputs(tmp_path, "fit")  # neither the code nor the params
    assert ds.dataset.name == "logs.parquet" and ds.tags[0].value == "input"
    assert ds.dataset.digest == hashlib.md5((tmp_path / "logs.parquet").read_bytes()).hexdigest()  # as dvc.lock
    assert '"num_rows": 3' in ds.dataset.profile and '"name": "x"' in ds.dataset.schema
    assert dvc_inputs(tmp_path, "no_such_stage") == []  # the run is written without its datasets


def test_numeric_leaves_are_the_flat_numbers_of_a_metrics_dict():
    got = numeric_leaves({"x": {"sigma_um": 2.5, "epochs": 3, "curve": [1.0, 2.0], "holds": True}, "name": "a"})
    assert got == {"x_sigma_um": 2.5, "x_epochs": 3.0}


def test_publish_writes_the_metrics_file_and_logs_the_run(tmp_path):
    cfg = smoke_config()
    cfg = dataclasses.replace(cfg, tracking=dataclasses.replace(cfg.tracking, deferred=False))
    ctx = StageContext("demo", tmp_path, tmp_path)
    fig = tmp_path / "fig.png"
    fig.write_bytes(b"png")
    path = publish(cfg, ctx, {"a": {"b": 1.5}, "flag": False}, name="demo_x", artifacts={"figures": fig})
    assert path == tmp_path / cfg.paths.metrics_dir / "demo_x.json"
    assert read_json(path) == {"a": {"b": 1.5}, "flag": False}
    client, (run,) = _runs(tmp_path)
    assert run.data.metrics == {"a_b": 1.5}
    assert sorted(a.path for a in client.list_artifacts(run.info.run_id)) == ["demo_x.json", "figures"]
    publish(cfg, ctx, {"a": 1.0}, logged={"only": 7.0})  # the stage's name, and only what it is told to log
    assert read_json(tmp_path / cfg.paths.metrics_dir / "demo.json") == {"a": 1.0}
    runs = _runs(tmp_path)[1]
    assert sorted(r.data.metrics.get("only", 0.0) for r in runs) == [0.0, 7.0]
