"""The DVC DAG on the smoke profile, in a temporary copy of the project.

`dvc repro` runs every stage; a second `dvc repro` runs none; a changed conf value reruns only the
stages that read it and shows in `dvc params diff`; a stage is a Hydra app that sweeps with `-m`
and logs MLflow child runs; a missing input stops a stage before it writes anything.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT

pytestmark = pytest.mark.slow

STAGES = {"geometry", "excitation", "experiments", "twin_calibration", "sysid", "train_gen1", "model_accuracy", "benchmarks",
          "bench_stage2", "retrain_inputs@gen2", "retrain_inputs@gen3", "experiments_opt@gen2", "experiments_opt@gen3",
          "train_opt@gen2", "train_opt@gen3", "ch2_results@1", "ch2_results@3", "table_2_2", "ch2_figures", "ch2_tradeoff",
          "horizon_study", "train_nl1"}


def sh(args, cwd, check=True, timeout=900):
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env.update(GIT_AUTHOR_NAME="t", GIT_AUTHOR_EMAIL="t@t", GIT_COMMITTER_NAME="t", GIT_COMMITTER_EMAIL="t@t")
    env.pop("MLFLOW_TRACKING_URI", None)
    res = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    if check and res.returncode != 0:
        raise AssertionError(f"{args} failed ({res.returncode}):\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}")
    return res


def ran(output: str) -> set[str]:
    return set(re.findall(r"Running stage '([^']+)'", output))


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    dst = tmp_path_factory.mktemp("project")
    files = subprocess.run(["git", "ls-files", "--cached", "--others", "--exclude-standard"], cwd=ROOT,
                           capture_output=True, text=True, check=True).stdout.split()
    generated = ("data/processed/", "data/raw/experiments/", "models/", "multirun/", "mlflow.db", "mlartifacts/")
    for rel in files:
        src = ROOT / rel
        if src.is_file() and not rel.startswith(generated):
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / rel)
    (dst / "params.yaml").write_text("profile: smoke\n")
    # the a_max sweep of Fig. 2.11 fans ch2_results out in dvc.yaml (from conf/optim/default.yaml, not
    # the profile): in CI it is Table 2.2's two points, which also exercises the sweep's fan-out
    optim = dst / "conf/optim/default.yaml"
    text = optim.read_text()
    assert "  a_max: [0.1, 0.3, 1, 2, 3, 10]" in text
    optim.write_text(text.replace("  a_max: [0.1, 0.3, 1, 2, 3, 10]", "  a_max: [1, 3]"))
    (dst / "dvc.lock").unlink(missing_ok=True)  # the committed lock is the default profile's: start from nothing
    sh(["git", "init", "-q"], dst)
    sh(["git", "add", "-A"], dst)
    sh(["git", "commit", "-qm", "copy"], dst)
    first = sh([sys.executable, "-m", "dvc", "repro"], dst)
    return dst, first.stdout


def test_repro_runs_every_stage_and_writes_the_reports(project):
    root, out = project
    assert ran(out) == STAGES
    table = (root / "reports/tables/table_2_1.md").read_text()
    rows = [ln for ln in table.splitlines() if ln.startswith("| linear") or ln.startswith("| nonlinear")]
    assert len(rows) == 4
    for ln in rows:  # measured train and validation sigma present, positive
        cells = [c.strip() for c in ln.strip("|").split("|")]
        assert float(cells[3]) > 0 and float(cells[5]) > 0
    bench = (root / "reports/benchmarks.md").read_text()
    assert "trajectory-s per s" in bench and "samples per s" in bench
    for f in ("models/ann/nl2_gen1/x.pt", "models/ann/nl2_gen1/y.pt", "models/linear/lti.json",
              "data/raw/experiments/gen1.parquet", "reports/figures/fig_2_5_training_data_gen1.png",
              "models/ann/nl2_gen3/x.pt", "data/raw/experiments/gen3.parquet", "reports/figures/fig_2_8_letter_r.png",
              "reports/figures/fig_2_10_letter_r.png", "reports/figures/fig_2_6_ann_sigma.png"):
        assert (root / f).is_file(), f


def test_retraining_cycle_and_table_2_2(project):
    root, _ = project
    for k in (2, 3):  # generation k continues from k-1 and reports k-1's sigma on the inputs k-1 optimised
        m = json.loads((root / f"reports/metrics/train_nl2_gen{k}.json").read_text())
        assert m["newest_set"] == f"gen{k}"
        assert 0 < m["x"]["sigma_start_model_on_newest_um"] < 1e4 and m["x"]["epochs"] == 1  # smoke continue_epochs
        inputs = json.loads((root / f"reports/metrics/retrain_inputs_gen{k}.json").read_text())
        assert inputs["model"].endswith(f"nl2_gen{k - 1}") and inputs["trajectories"] == 2  # optimised + stage 1
    table = (root / "reports/tables/table_2_2.md").read_text()
    rows = [ln for ln in table.splitlines() if ln.startswith("| letter_r")]
    assert len(rows) == 4  # a_max 1 and 3, in the table and in the detail table
    res = json.loads((root / "reports/metrics/ch2_results_a_max_1.json").read_text())
    case = res["cases"]["letter_r"]
    assert case["twin_um"]["optimised"]["L2_um"] < case["twin_um"]["baseline"]["L2_um"]
    assert res["model"].endswith("nl2_gen3")
    trade = (root / "reports/tables/ch2_tradeoff.md").read_text()
    assert "## letters" in trade and "Accuracy gain at equal time" in trade
    hs = json.loads((root / "reports/metrics/horizon_study.json").read_text())
    rows = hs["groups"]["letters"]
    assert rows[-1]["H"] == 128 and rows[-1]["T_rel"] == 1.0 and len(rows) == 5
    assert (root / "models/ann/nl1_gen3/x.pt").is_file()


def test_every_stage_logged_an_mlflow_run(project):
    root, _ = project
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{root / 'mlflow.db'}")
    exp = client.get_experiment_by_name("ddtp")
    assert exp.artifact_location.startswith((root / "mlartifacts").as_uri())
    runs = client.search_runs([exp.experiment_id])
    stages = {r.data.tags["stage"] for r in runs}
    assert stages == {"geometry", "excitation", "experiments", "twin_calibration", "sysid", "train", "model_accuracy", "benchmarks",
                      "bench_stage2", "retrain_inputs", "ch2_results", "table_2_2", "ch2_figures", "ch2_tradeoff", "horizon_study"}
    for r in runs:  # every run carries the config, its metrics and at least one artifact
        assert r.data.params["profile_name"] == "smoke" and r.data.metrics, r.data.tags["stage"]
        assert client.list_artifacts(r.info.run_id), r.data.tags["stage"]
    train = next(r for r in runs if r.data.tags["stage"] == "train" and r.data.params["model.name"] == "nl2"
                 and r.data.params["train.generation"] == "1")
    nl1 = next(r for r in runs if r.data.tags["stage"] == "train" and r.data.params["model.name"] == "nl1")
    assert nl1.data.params["model.history"] == "80"
    assert train.data.tags["git_commit"] and train.data.params["model.history"] == "200"
    assert "x_best_val_sigma_um" in train.data.metrics
    assert len(client.get_metric_history(train.info.run_id, "x_val_sigma_um")) == 2  # smoke: 2 epochs


def test_second_repro_does_nothing(project):
    root, _ = project
    res = sh([sys.executable, "-m", "dvc", "repro"], root)
    assert ran(res.stdout) == set()


def test_changed_value_reruns_only_its_readers(project):
    root, _ = project
    f = root / "conf/sysid/n4sid.yaml"
    f.write_text(f.read_text().replace("block_rows: 20", "block_rows: 16"))
    diff = json.loads(sh([sys.executable, "-m", "dvc", "params", "diff", "--json"], root).stdout)
    change = diff["conf/sysid/n4sid.yaml"]["block_rows"]
    assert (change["old"], change["new"]) == (20, 16)
    res = sh([sys.executable, "-m", "dvc", "repro"], root)
    assert "sysid" in ran(res.stdout)
    # everything that reads the linear model, and what depends on those
    assert ran(res.stdout) <= {"sysid", "model_accuracy", "benchmarks", "bench_stage2", "retrain_inputs@gen2", "retrain_inputs@gen3",
                               "experiments_opt@gen2", "experiments_opt@gen3", "train_opt@gen2", "train_opt@gen3",
                               "ch2_results@1", "ch2_results@3", "table_2_2", "ch2_figures", "ch2_tradeoff", "horizon_study",
                               "train_nl1"}

    f = root / "conf/plant/stage_twin.yaml"
    f.write_text(f.read_text().replace("slow_factor: 8.0", "slow_factor: 7.0"))
    res = sh([sys.executable, "-m", "dvc", "repro"], root)
    assert ran(res.stdout) == {"twin_calibration"}


def test_missing_model_stops_before_writing(project):
    root, _ = project
    table = root / "reports/tables/table_2_1.md"
    before = table.stat().st_mtime_ns
    res = sh([sys.executable, "stages/model_accuracy.py", "paths.ann_dir=models/none"], root, check=False)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "models/none/nl2_gen1/x.pt" in lines[0] and "missing" in lines[0]
    assert table.stat().st_mtime_ns == before


def test_nan_in_a_log_stops_sysid_before_writing(project):
    import pandas as pd

    root, _ = project
    frame = pd.read_parquet(root / "data/raw/experiments/gen1.parquet")
    frame.loc[123, "gamma_x_m"] = float("nan")
    frame.to_parquet(root / "data/raw/experiments/broken.parquet")
    model = root / "models/linear/lti.json"
    before = model.stat().st_mtime_ns
    res = sh([sys.executable, "stages/sysid.py", "sysid.dataset=broken"], root, check=False)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "broken.parquet" in lines[0] and "gamma_x_m" in lines[0]
    assert model.stat().st_mtime_ns == before


def test_refused_input_stops_experiments_before_writing(project):
    import pandas as pd

    root, _ = project
    frame = pd.read_parquet(root / "data/processed/inputs/gen1.parquet")
    frame = frame[frame["traj_id"] < 3].copy()
    frame.loc[frame["traj_id"] == 1, "r_x_m"] += 0.5  # pushes trajectory 1 out of the workspace
    frame.to_parquet(root / "data/processed/inputs/outside.parquet")
    res = sh([sys.executable, "stages/experiments.py", "experiments.set=outside"], root, check=False)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "outside.parquet" in lines[0] and "workspace" in lines[0]
    assert not (root / "data/raw/experiments/outside.parquet").exists()


def test_stage_sweeps_with_hydra_multirun(project):
    root, _ = project
    sh([sys.executable, "stages/sysid.py", "-m", "sysid.block_rows=10,12"], root)
    models = sorted(root.glob("multirun/*/*/*/models/linear/lti.json"))
    assert len(models) == 2
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{root / 'mlflow.db'}")
    exp = client.get_experiment_by_name("ddtp")
    runs = client.search_runs([exp.experiment_id], "tags.stage = 'sysid'")
    parents = [r for r in runs if r.info.run_name == "sysid-sweep"]
    assert len(parents) == 1
    children = [r for r in runs if r.data.tags.get("mlflow.parentRunId") == parents[0].info.run_id]
    assert sorted(r.data.params["sysid.block_rows"] for r in children) == ["10", "12"]
