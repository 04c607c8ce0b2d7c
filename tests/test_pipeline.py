"""The DVC DAG on the smoke profile, in a temporary copy of the project.

`python -m ddtp.repro` (what `make repro` runs: `dvc repro` with independent stages side by side)
runs every stage; a plain `dvc repro` after it runs none (the same `dvc.lock`); a changed conf value
reruns only the stages that read it and shows in `dvc params diff`; a stage is a Hydra app that sweeps with `-m`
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
from typing import Any

import numpy as np
import pytest

from conftest import WarmPython, copy_checkout

pytestmark = pytest.mark.slow

STAGES = {
    "geometry",
    "excitation",
    "experiments@gen1",
    "twin_calibration",
    "sysid",
    "train_gen1",
    "model_accuracy",
    "benchmarks",
    "bench_stage2",
    "retrain_inputs@gen2",
    "retrain_inputs@gen3",
    "experiments@gen2",
    "experiments@gen3",
    "train_opt@gen2",
    "train_opt@gen3",
    "ch2_results@1",
    "ch2_results@3",
    "ch2_report",
    "horizon_study",
    "ablation",
    "train_nl1",
    "ilc_models",
    "ilc_inits",
    "ilc_campaign@sim_models",
    "ilc_campaign@sim_inits",
    "ilc_campaign@sim_stepsize",
    "ilc_campaign@twin_inits",
    "ilc_campaign@twin_models",
    "ilc_figures",
    "drone_terrain@dem",
    "drone_terrain@sand",
    "drone_localisation@dem",
    "drone_localisation@sand",
    *(f"drone_flight@{s}-{p}" for s in ("dem", "sand") for p in ("square_wave", "greedy", "receding_horizon")),
    "drone_report",
    "drone_calibration",
    "register_models",
    "report",
}


def sh(args, cwd, check=True, timeout=900):
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env.update(GIT_AUTHOR_NAME="t", GIT_AUTHOR_EMAIL="t@t", GIT_COMMITTER_NAME="t", GIT_COMMITTER_EMAIL="t@t")
    env.pop("MLFLOW_TRACKING_URI", None)
    if (Path(cwd) / "src" / "ddtp").is_dir():  # the copy's own library, not the checkout's editable install
        env["PYTHONPATH"] = os.pathsep.join([str(Path(cwd) / "src"), *filter(None, [env.get("PYTHONPATH")])])
    res = subprocess.run(args, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    if check and res.returncode != 0:
        raise AssertionError(f"{args} failed ({res.returncode}):\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}")
    return res


def one_line_error(res) -> str:
    """A refused input: exit code 2 and one line on stderr, which is returned."""
    assert res.returncode == 2, res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    return lines[0]


def ran(output: str) -> set[str]:
    return set(re.findall(r"Running stage '([^']+)'", output))


def set_param(path: Path, key: str, value) -> None:
    """Set one value in a YAML params file, comments kept: what ``dvc exp run -S <path>:<key>=<value>`` does
    (DVC's own ``modify_yaml``)."""
    from dvc.utils.serialize import modify_yaml

    with modify_yaml(path) as data:
        *parents, last = key.split(".")
        for k in parents:
            data = data[k]
        assert last in data, key
        data[last] = value


def smoke_project(dst: Path) -> Path:
    """A copy of the checkout on the smoke profile, committed, with no results."""
    copy_checkout(dst)
    set_param(dst / "params.yaml", "profile", "smoke")
    # the a_max sweep of Fig. 2.11 fans ch2_results out in dvc.yaml (from conf/optim/default.yaml, not
    # the profile): in CI it is Table 2.2's two points, which also exercises the sweep's fan-out
    set_param(dst / "conf/optim/default.yaml", "tradeoff.a_max", [1, 3])
    (dst / "dvc.lock").unlink(missing_ok=True)  # the committed lock is the default profile's: start from nothing
    sh(["git", "init", "-q"], dst)
    sh(["git", "add", "-A"], dst)
    sh(["git", "commit", "-qm", "copy"], dst)
    return dst


_RERUN: dict[str, Any] = {}  # the second smoke DAG from clean (test_the_dag_twice_from_clean_...)


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    dst = smoke_project(tmp_path_factory.mktemp("project"))
    again = smoke_project(tmp_path_factory.mktemp("project_again"))
    # smoke timings are read by nobody: the timed stages may run beside others too
    first = sh([sys.executable, "-m", "ddtp.repro", "--all-parallel"], dst)
    from ddtp.tracking import flush

    flush(dst)  # the stages' runs, spooled for the detached writer: all in MLflow from here on
    first_metrics = tmp_path_factory.mktemp("first_metrics")  # as the first run left them (tests rerun stages)
    shutil.copytree(dst / "reports/metrics", first_metrics, dirs_exist_ok=True)
    # the same DAG again from clean, with plain `dvc repro` (one stage at a time), while this module's
    # other tests run on the first copy; the last test compares the two runs' metrics
    env = {**os.environ, "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    env["PYTHONPATH"] = str(again / "src")
    env.pop("MLFLOW_TRACKING_URI", None)
    log = open(again / "repro.log", "w")
    proc = subprocess.Popen(["dvc", "repro"], cwd=again, env=env, stdout=log, stderr=subprocess.STDOUT)
    _RERUN.update(root=again, proc=proc, log=again / "repro.log", first=first_metrics)
    yield dst, first.stdout
    if proc.poll() is None:  # the comparison was not selected
        proc.kill()
        proc.wait()


@pytest.fixture(scope="module")
def stage_python(project, tmp_path_factory):
    """The copy's stages forked from a warm interpreter of its own library (conftest.WarmPython), as
    ``make repro`` runs them: for the refusals below, each a second or two instead of four cold."""
    root, _ = project
    path = os.pathsep.join([str(root / "src"), *filter(None, [os.environ.get("PYTHONPATH")])])  # as sh() sets it
    warm = WarmPython(tmp_path_factory.mktemp("stage_python"), {"PYTHONPATH": path, "MLFLOW_TRACKING_URI": None})
    yield warm
    warm.close()


def test_repro_runs_every_stage_and_writes_the_reports(project):
    root, out = project
    assert ran(out) == STAGES
    table = (root / "reports/tables/table_2_1.md").read_text()
    rows = [ln for ln in table.splitlines() if ln.startswith(("| linear |", "| nonlinear |"))]
    assert len(rows) == 4
    for ln in rows:  # measured train and validation sigma present, positive
        cells = [c.strip() for c in ln.strip("|").split("|")]
        assert float(cells[3]) > 0 and float(cells[5]) > 0
    bench = (root / "reports/benchmarks.md").read_text()
    assert "trajectory-s per s" in bench and "samples per s" in bench
    for f in (
        "models/ann/nl2_gen1/x.pt",
        "models/ann/nl2_gen1/y.pt",
        "models/linear/lti.json",
        "data/raw/experiments/gen1.parquet",
        "reports/figures/fig_2_5_training_data_gen1.png",
        "models/ann/nl2_gen3/x.pt",
        "data/raw/experiments/gen3.parquet",
        "reports/figures/fig_2_8_letter_r.png",
        "reports/figures/fig_2_10a_letter_r.png",
        "reports/figures/fig_2_6_ann_sigma.png",
    ):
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
    ab = (root / "reports/tables/ablation.md").read_text()  # ours and every variant, each with its verdict line
    variants = (
        "smoothness_weight_1",
        "no_input_smoothness",
        "tolerance_as_constraint",
        "no_held_tail",
        "constant_speed_start",
    )
    assert (
        all(f"| {v} | 3.000 |" in ab and f"- `{v}`: " in ab and "stage 1 converged" in ab for v in variants)
        and "| ours | 3.000 | 1/1 | 1.000 |" in ab
    )
    hs = json.loads((root / "reports/metrics/horizon_study.json").read_text())
    rows = hs["groups"]["letters"]
    assert rows[-1]["H"] == 128 and rows[-1]["T_rel"] == 1.0 and len(rows) == 5
    assert (root / "models/ann/nl1_gen3/x.pt").is_file()


def test_figures_redraw_from_what_the_stages_wrote(project, tmp_path):
    """Figs 2.11 and 2.12 are ddtp.plotting functions of the stages' JSON: redrawn without recomputing,
    they come out as the stages drew them."""
    import matplotlib.image

    from ddtp.plotting.chapter2 import fig_horizon, fig_tradeoff

    root, _ = project
    trade = json.loads((root / "reports/metrics/ch2_tradeoff.json").read_text())
    fig_tradeoff(trade["points"], trade["baseline_curves"], tmp_path / "fig_2_11.png")
    hs = json.loads((root / "reports/metrics/horizon_study.json").read_text())
    fig_horizon(hs["groups"], hs["n_points"], hs["tolerance_m"], hs["a_max_m_s2"], tmp_path / "fig_2_12.png")
    for new, old in (("fig_2_11.png", "fig_2_11_tradeoff.png"), ("fig_2_12.png", "fig_2_12_horizon.png")):
        a = matplotlib.image.imread(tmp_path / new)
        b = matplotlib.image.imread(root / "reports/figures" / old)
        assert a.shape == b.shape and abs(float(a.mean()) - float(b.mean())) < 1e-3, new


def test_chapter_3_reports(project):
    root, _ = project
    t31 = (root / "reports/tables/table_3_1.md").read_text()
    rows = {ln.split("|")[1].strip(): ln for ln in t31.splitlines() if ln.startswith(("| LM", "| NL1", "| NL2"))}
    assert sorted(rows) == ["LM", "NL1", "NL2"]
    assert all(float(ln.split("|")[4]) > 0 for ln in rows.values())  # measured sigma
    m = json.loads((root / "reports/metrics/ilc_figures.json").read_text())
    assert len(m["rows"]) == 16 and len(m["figures"]) == 9
    assert all(r["seeds"] == 2 for r in m["rows"])  # the smoke profile's 2 seeds
    # seed s is one noise stream for every run of a campaign: the same start measures the same rms on it
    # under every gradient model, and another on the other seed; the table's values are the seeds' means
    sim = json.loads((root / "reports/metrics/ilc_sim_models.json").read_text())["runs"]
    first = {(label, p["seed"]): p["rms_um"][0] for label, r in sim.items() for p in r["per_seed"]}
    assert first[("lm/constant_speed/c0.5", 0)] == first[("nl1/constant_speed/c0.5", 0)]
    assert first[("lm/constant_speed/c0.5", 0)] != first[("lm/constant_speed/c0.5", 1)]
    lm_run = sim["lm/constant_speed/c0.5"]
    assert lm_run["rms_after_um"] == pytest.approx(np.mean([p["rms_um"][-1] for p in lm_run["per_seed"]]))
    # the thesis's two findings, tested where both sides ran: LM vs NL1 in sim_models (one start),
    # sim_inits (two) and twin_models (one); the step-size range after the last iteration (smoke: 2, below 10)
    lm = m["findings"]["lm_beats_nl1"]
    assert [(c["campaign"], c["init"]) for c in lm["comparisons"]] == [
        ("sim_models", "constant_speed"),
        ("sim_inits", "stage1"),
        ("sim_inits", "stage2_nl1"),
        ("twin_models", "constant_speed"),
    ]
    assert all(c["seeds"] == 2 and c["iterations"] == 2 for c in lm["comparisons"])
    (group,) = m["findings"]["best_c_in_range"]["groups"]  # LM from the stage-1 start, c in {0.2, 0.5}
    assert (group["gradient"], group["init"], list(group["counts"])) == ("LM", "stage1", ["2"])
    assert group["counts"]["2"]["inside_c"] == 0.5 and group["counts"]["2"]["outside_c"] == 0.2
    table = (root / "reports/tables/ilc_campaigns.md").read_text()
    assert "**LM beats NL1** (the thesis" in table and f"**{lm['verdict']}** here" in table
    assert "**c in 0.3–0.6 is best**" in table
    twin = [r for r in m["rows"] if r["campaign"] == "twin_inits" and r["init"] == "non-optimised"][0]
    assert twin["rms_after_um"] < twin["rms_before_um"] / 2  # two SQP steps on the twin from the constant-speed start
    for f in m["figures"]:
        assert (root / "reports/figures" / f).is_file(), f
    assert "## OB-ILC iteration" in (root / "reports/benchmarks.md").read_text()


def test_every_stage_logged_an_mlflow_run(project):
    root, _ = project
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{root / 'mlflow.db'}")
    # one experiment per chapter (conf/tracking), each a model-training one, and the default for the rest
    exps = {e.name: e for e in client.search_experiments() if e.name != "Default"}  # MLflow's own, left empty
    assert set(exps) == {"ddtp", "ddtp-chapter-2", "ddtp-chapter-3", "ddtp-chapter-4"}
    assert not client.search_runs([client.get_experiment_by_name("Default").experiment_id])
    for e in exps.values():
        assert e.artifact_location.startswith((root / "mlartifacts").as_uri())
        assert e.tags["mlflow.experimentKind"] == "custom_model_development"
    runs = client.search_runs([e.experiment_id for e in exps.values()], max_results=5000)
    where = {r.data.tags["stage"]: r.info.experiment_id for r in runs}
    assert where["sysid"] == where["ablation"] == exps["ddtp-chapter-2"].experiment_id
    assert where["ilc_campaign"] == exps["ddtp-chapter-3"].experiment_id
    assert (
        where["drone_report"] == exps["ddtp-chapter-4"].experiment_id and where["report"] == exps["ddtp"].experiment_id
    )
    stages = {r.data.tags["stage"] for r in runs}
    assert stages == {
        "geometry",
        "excitation",
        "experiments",
        "twin_calibration",
        "sysid",
        "train",
        "model_accuracy",
        "benchmarks",
        "bench_stage2",
        "retrain_inputs",
        "ch2_results",
        "ch2_report",
        "horizon_study",
        "ablation",
        "ilc_models",
        "ilc_inits",
        "ilc_campaign",
        "ilc_figures",
        "drone_terrain",
        "drone_localisation",
        "drone_flight",
        "drone_report",
        "drone_calibration",
        "register_models",
        "report",
    }
    points = [r for r in runs if "campaign_point" in r.data.tags]
    runs = [r for r in runs if "campaign_point" not in r.data.tags]
    for r in runs:  # every stage run carries the config, its metrics and at least one artifact
        assert r.data.params["profile_name"] == "smoke" and r.data.metrics, r.data.tags["stage"]
        assert client.list_artifacts(r.info.run_id), r.data.tags["stage"]
    train = next(
        r
        for r in runs
        if r.data.tags["stage"] == "train"
        and r.data.params["model.name"] == "nl2"
        and r.data.params["train.generation"] == "1"
    )
    nl1 = next(r for r in runs if r.data.tags["stage"] == "train" and r.data.params["model.name"] == "nl1")
    assert nl1.data.params["model.history"] == "80"
    assert train.data.tags["git_commit"] and train.data.params["model.history"] == "200"
    assert "x_best_val_sigma_um" in train.data.metrics
    assert len(client.get_metric_history(train.info.run_id, "x_val_sigma_um")) == 2  # smoke: 2 epochs
    # every ILC run is a child of its campaign's stage run, with the rms per iteration as a history
    camp = {r.info.run_id: r for r in runs if r.data.tags["stage"] == "ilc_campaign"}
    ilc_points = [p for p in points if p.data.tags["stage"] == "ilc_campaign"]
    assert len(camp) == 5 and len(ilc_points) == (3 + 4 + 2 + 4 + 3) * 2  # runs x the smoke profile's 2 seeds
    for p in ilc_points:
        assert p.data.tags["mlflow.parentRunId"] in camp
        assert len(client.get_metric_history(p.info.run_id, "rms_um")) == 3  # smoke: 2 iterations, 3 trials
    # every flight is a child of its planner's stage run, with the volume after every step as a history
    flights = {r.info.run_id: r for r in runs if r.data.tags["stage"] == "drone_flight"}
    drone_points = [p for p in points if p.data.tags["stage"] == "drone_flight"]
    model_points = [p for p in points if p.data.tags["stage"] == "register_models"]
    assert (
        len(flights) == 2 * 3 and len(drone_points) == 2 * 3 * 2 and len(model_points) == 4
    )  # scenes x planners x seeds
    assert len(points) == len(ilc_points) + len(drone_points) + len(model_points)
    for p in drone_points:
        assert p.data.tags["mlflow.parentRunId"] in flights
        assert len(client.get_metric_history(p.info.run_id, "volume_m3")) == 7  # smoke: the prior and 6 steps


def test_mlflow_holds_every_table_cell_the_inputs_and_the_models(project, monkeypatch):
    import mlflow.pytorch
    import numpy as np
    import torch
    import yaml
    from mlflow.tracking import MlflowClient

    root, _ = project
    uri = f"sqlite:///{root / 'mlflow.db'}"
    client = MlflowClient(tracking_uri=uri)
    runs = client.search_runs([e.experiment_id for e in client.search_experiments()], max_results=5000)
    by_stage = {}
    for r in runs:
        if "campaign_point" not in r.data.tags:
            by_stage.setdefault(r.data.tags["stage"], []).append(r)
    # every cell of the thesis's tables is a metric of the run that made it
    rows = json.loads((root / "reports/metrics/table_2_2.json").read_text())["rows"]
    (t22,) = by_stage["ch2_report"]
    for row in rows:
        key = f"table_2_2/{row['shape']}/a_max_{row['a_max']}/L2_pct"
        assert t22.data.metrics[key] == pytest.approx(row["L2 %"]), key
    (t21,) = by_stage["model_accuracy"]
    acc = json.loads((root / "reports/metrics/model_accuracy.json").read_text())
    assert t21.data.metrics["table_2_1/nonlinear/y/val_sigma"] == pytest.approx(
        acc["nonlinear"]["validation"]["sigma_um"][1]
    )
    (t31,) = by_stage["ilc_models"]
    assert {k for k in t31.data.metrics if k.startswith("table_3_1/") and k.endswith("/sigma_um")} == {
        "table_3_1/LM/sigma_um",
        "table_3_1/NL1/sigma_um",
        "table_3_1/NL2/sigma_um",
    }
    (vol,) = by_stage["drone_report"]
    assert {
        "volume/dem/greedy/thesis/rel_error_pct",
        "volume/dem/greedy/calibrated/error_over_sigma",
        "volume/dem/square_wave/thesis/thesis_rel_error_pct",
        "volume/sand/greedy/calibrated/error_over_sigma",
        "volume_flights/dem/greedy/cal_pose_sigma_m3",
        "volume_flights/sand/square_wave/survey_rms_cm",
    } <= set(vol.data.metrics)
    # a stage's data inputs are MLflow datasets with DVC's digest (as in dvc.lock)
    lock = yaml.safe_load((root / "dvc.lock").read_text())["stages"]
    digest = {d["path"]: d["md5"] for d in lock["sysid"]["deps"] if "md5" in d}
    (sysid,) = by_stage["sysid"]
    inputs = {d.dataset.name: d.dataset for d in client.get_run(sysid.info.run_id).inputs.dataset_inputs}
    assert "data/raw/experiments/gen1.parquet" in inputs and not any(n.startswith("src/") for n in inputs)
    ds = inputs["data/raw/experiments/gen1.parquet"]
    assert ds.digest == digest["data/raw/experiments/gen1.parquet"] and "num_rows" in ds.profile
    # the networks: registered, one version per generation, loadable with the PyTorch flavour
    versions = {v.tags["generation"]: v for v in client.search_model_versions("name='nl2'")}
    assert sorted(versions) == ["1", "2", "3"] and len(client.search_model_versions("name='nl1'")) == 1
    assert str(client.get_model_version_by_alias("nl2", "gen3").version) == str(versions["3"].version)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", uri)
    model = mlflow.pytorch.load_model("models:/nl2@gen3")
    from ddtp.model.ann import load_pair

    x, y = load_pair(root / "models/ann/nl2_gen3")
    r = np.stack([0.05 + 0.01 * np.sin(np.linspace(0, 6, 300)), 0.05 + 0.01 * np.cos(np.linspace(0, 6, 300))], axis=1)
    np.testing.assert_allclose(model(torch.as_tensor(r)).numpy()[:, 1], y.predict(r[:, 1])[0])
    (reg,) = by_stage["register_models"]
    assert set(reg.data.metrics) >= {"linear_pole_0_hz", "linear_pole_0_damping"}


def test_the_mlflow_ui_shows_the_runs_and_their_metrics(project, chromium, tmp_path):
    """`mlflow ui` on loopback against the smoke runs, read by headless Chromium as a person would."""
    from mlflow.tracking import MlflowClient

    from ddtp.browse import mlflow_ui

    root, _ = project
    with mlflow_ui(f"sqlite:///{root / 'mlflow.db'}", root) as base:
        client = MlflowClient(tracking_uri=f"sqlite:///{root / 'mlflow.db'}")
        exp = client.get_experiment_by_name("ddtp-chapter-2")
        # the runs table (a model-training experiment; the link the README gives)
        url = f"{base}/#/experiments/{exp.experiment_id}?workflowType=machine_learning"
        names = ("sysid", "ch2_report", "model_accuracy")
        dom = chromium.dom(url, wait_ms=5000, until=lambda d: all(f">{n}<" in d for n in names))
        for name in names:
            assert f">{name}<" in dom, name
        chromium.screenshot(url, tmp_path / "mlflow_runs.png", size=(1400, 1000), wait_ms=5000)
        # a run's page: its metrics, names and values
        (run,) = client.search_runs([exp.experiment_id], "tags.stage = 'ch2_report'")
        key = "table_2_2/letter_r/a_max_1/L2_pct"
        dom = chromium.dom(
            f"{base}/#/experiments/{exp.experiment_id}/runs/{run.info.run_id}", wait_ms=5000, until=lambda d: key in d
        )
        assert key in dom and repr(run.data.metrics[key]) in dom
        print(f"screenshot: {tmp_path / 'mlflow_runs.png'}")


def test_a_fresh_clone_pulls_the_outputs_and_optimises_a_part(project, tmp_path):
    """`dvc push` to a remote, then a fresh clone: `dvc pull`, nothing left to run, a part optimised."""
    root, _ = project
    remote = tmp_path / "remote"
    sh([sys.executable, "-m", "dvc", "remote", "add", "-f", "-d", "ci", str(remote)], root)
    sh([sys.executable, "-m", "dvc", "push", "-q"], root)
    assert any(remote.rglob("*")), "nothing pushed"
    sh(["git", "add", "-A"], root)
    sh(["git", "commit", "-qm", "outputs of the smoke DAG"], root)
    clone = tmp_path / "clone"
    sh(["git", "clone", "-q", str(root), str(clone)], tmp_path)
    assert not (clone / "models/ann/nl2_gen3").exists()
    sh([sys.executable, "-m", "dvc", "pull", "-q"], clone)
    status = sh([sys.executable, "-m", "dvc", "status", "--json"], clone)
    assert json.loads(status.stdout) == {}, status.stdout  # the pulled outputs are the lock's
    part = tmp_path / "part.csv"
    part.write_text("# closed: true\nx_mm,y_mm\n0,0\n6,0\n6,4\n3,6\n0,4\n")
    res = sh(
        [
            sys.executable,
            "stages/optimise_contour.py",
            "profile=smoke",
            f"contour.path={part}",
            "tracking.enabled=false",
        ],
        clone,
    )
    summary = json.loads((clone / "outputs/user/part/summary.json").read_text())
    assert (clone / "outputs/user/part/reference.csv").is_file() and summary, res.stdout


def test_second_repro_does_nothing(project):
    root, _ = project
    res = sh([sys.executable, "-m", "dvc", "repro"], root)
    assert ran(res.stdout) == set()


def test_changed_value_reruns_only_its_readers(project):
    root, _ = project
    set_param(root / "conf/ilc/default.yaml", "processes.nl2.disturbance_um", 1.0)
    diff = json.loads(sh([sys.executable, "-m", "dvc", "params", "diff", "--json"], root).stdout)
    change = diff["conf/ilc/default.yaml"]["processes.nl2.disturbance_um"]
    assert (change["old"], change["new"]) == (2.0, 1.0)
    res = sh([sys.executable, "-m", "ddtp.repro", "--all-parallel"], root)
    # the simulated campaigns read it; the figures and the benchmarks read what they wrote
    assert ran(res.stdout) == {
        "ilc_campaign@sim_models",
        "ilc_campaign@sim_inits",
        "ilc_campaign@sim_stepsize",
        "ilc_figures",
        "benchmarks",
        "report",  # it reads every table, figure and metrics file
    }

    set_param(root / "conf/plant/stage_twin.yaml", "calibration.coupling_max_um", 2.0)
    res = sh([sys.executable, "-m", "dvc", "repro"], root)
    assert ran(res.stdout) == {"twin_calibration", "report"}


def test_missing_model_stops_before_writing(project, stage_python):
    root, _ = project
    table = root / "reports/tables/table_2_1.md"
    before = table.stat().st_mtime_ns
    res = stage_python.run(["stages/model_accuracy.py", "paths.ann_dir=models/none"], root)
    line = one_line_error(res)
    assert "models/none/nl2_gen1/x.pt" in line and "missing" in line
    assert table.stat().st_mtime_ns == before


def test_nan_in_a_log_stops_sysid_before_writing(project, stage_python):
    import pandas as pd

    root, _ = project
    frame = pd.read_parquet(root / "data/raw/experiments/gen1.parquet")
    frame.loc[123, "gamma_x_m"] = float("nan")
    frame.to_parquet(root / "data/raw/experiments/broken.parquet")
    model = root / "models/linear/lti.json"
    before = model.stat().st_mtime_ns
    res = stage_python.run(["stages/sysid.py", "sysid.dataset=broken"], root)
    line = one_line_error(res)
    assert "broken.parquet" in line and "gamma_x_m" in line
    assert model.stat().st_mtime_ns == before


def test_refused_input_stops_experiments_before_writing(project, stage_python):
    import pandas as pd

    root, _ = project
    frame = pd.read_parquet(root / "data/processed/inputs/gen1.parquet")
    frame = frame[frame["traj_id"] < 3].copy()
    frame.loc[frame["traj_id"] == 1, "r_x_m"] += 0.5  # pushes trajectory 1 out of the workspace
    frame.to_parquet(root / "data/processed/inputs/outside.parquet")
    res = stage_python.run(["stages/experiments.py", "experiments.set=outside"], root)
    line = one_line_error(res)
    assert "outside.parquet" in line and "workspace" in line
    assert not (root / "data/raw/experiments/outside.parquet").exists()


def test_the_results_page(project, chromium):
    root, _ = project
    page = (root / "reports/index.md").read_text()
    verdicts = json.loads((root / "reports/index.json").read_text())
    assert verdicts["claims"] == len(verdicts["verdicts"]) > 10 and 0 <= verdicts["reproduced"] <= verdicts["claims"]
    assert f"{verdicts['reproduced']} of {verdicts['claims']} claims stand" in page and "Profile `smoke`" in page
    for table in ("Table 2.1", "Table 2.2", "Table 3.1"):  # beside the thesis, with the difference
        assert f"### {table}: ours, the thesis's, and the difference" in page
    figures = sorted(p.name for p in (root / "reports/figures").glob("*.png"))
    for name in figures:  # every figure, once
        assert page.count(f"figures/{name})") == 1, name
    assert "**Fig. 2.8** (thesis): Letter “r” of the ETH Zürich Logo." in page
    # the HTML renders whole in headless Chromium: every figure embedded and decoded
    html = root / "reports/index.html"
    dom = chromium.dom(html.as_uri())
    assert f'data-images-ok="{len(figures)}"' in dom and f'data-images="{len(figures)}"' in dom
    assert not re.search(r'(src|href)="https?://', html.read_text())  # nothing fetched


def test_chapter_4_reports(project):
    import numpy as np

    root, _ = project
    table = (root / "reports/tables/volume.md").read_text()
    cells = [[c.strip() for c in ln.strip().strip("|").split("|")] for ln in table.splitlines()]
    rows = {(c[0], c[1], c[2]): c for c in cells if len(c) > 3 and c[2] in ("thesis", "calibrated")}
    planners = ["greedy", "receding horizon", "square wave"]
    scenes = ("dem", "sand")
    assert sorted(rows) == sorted((s, p, e) for s in scenes for p in planners for e in ("thesis", "calibrated"))
    th = "thesis"
    # the thesis's values beside ours: its simulation beside the first scene's, none beside the warehouse's
    assert rows[("dem", "greedy", th)][6] == "2.53" and rows[("dem", "square wave", th)][8] == "2.42"
    assert rows[("dem", "receding horizon", th)][6] == "–" and rows[("dem", "greedy", "calibrated")][6] == "–"
    assert rows[("sand", "greedy", th)][6] == "–"
    for scene in scenes:
        terrain = json.loads((root / f"reports/metrics/drone_terrain_{scene}.json").read_text())
        assert terrain["scene"] == scene and terrain["survey_points"] > 1000
        for name in ("square_wave", "greedy", "receding_horizon"):
            m = json.loads((root / f"reports/metrics/drone_flight_{scene}_{name}.json").read_text())
            assert len(m["per_seed"]) == 2 and m["steps"] == 6 and m["scene"] == scene
            assert m["true_volume_m3"] == pytest.approx(terrain["volume_m3"])
            assert all(p["samples"] > 10_000 and p["volume_m3"] > 0 and p["cal_volume_m3"] > 0 for p in m["per_seed"])
            v = m["true_volume_m3"]
            inside = [abs(p["volume_m3"] - v) <= 2 * p["sigma_v_m3"] for p in m["per_seed"]]
            inside_cal = [abs(p["cal_volume_m3"] - v) <= 2 * p["cal_sigma_v_m3"] for p in m["per_seed"]]
            assert m["coverage_2sigma"] == pytest.approx(np.mean(inside)) and m["fusion_measurements_per_s"] > 0
            assert m["cal_coverage_2sigma"] == pytest.approx(np.mean(inside_cal))
            planner = name.replace("_", " ")
            assert rows[(scene, planner, th)][10] == f"{sum(inside)}/2"
            assert rows[(scene, planner, "calibrated")][10] == f"{sum(inside_cal)}/2"
    # the two scenes are different piles: the sand's volume is not the DEM's
    vols = [json.loads((root / f"reports/metrics/drone_terrain_{s}.json").read_text())["volume_m3"] for s in scenes]
    assert abs(vols[0] - vols[1]) > 10.0
    # sigma^V over random halls: one flight per hall and planner, the table's counts from them
    cal = json.loads((root / "reports/metrics/drone_calibration.json").read_text())
    assert cal["halls"] == 2 and len(cal["flights"]) == 2 * 3
    assert len({f["true_volume_m3"] for f in cal["flights"]}) == 2  # two different halls, flown by each planner
    ctable = (root / "reports/tables/volume_calibration.md").read_text()
    for f_planner in ("square_wave", "greedy", "receding_horizon"):
        fs = [f for f in cal["flights"] if f["planner"] == f_planner]
        inside = sum(abs(f["cal_volume_m3"] - f["true_volume_m3"]) <= 2 * f["cal_sigma_v_m3"] for f in fs)
        row = next(
            r for r in cal["rows"] if r["planner"] == f_planner.replace("_", " ") and r["estimator"] == "calibrated"
        )
        assert row["coverage_2sigma"] == f"{inside}/2" and f"| {row['planner']} | calibrated | 2 |" in ctable
    assert "Calibrated as asked" in ctable
    for f in (
        "fig_4_1_scene",
        "fig_4_2_camera_view",
        "fig_4_4_slopes_dem",
        "fig_4_4_slopes_sand",
        "fig_4_5_truth_qpos",
        "fig_4_6_maps_square_wave",
        "fig_4_7_maps_greedy",
        "fig_4_8_volume",
        "fig_4_9_maps_sand_square_wave",
        "fig_4_10_maps_sand_greedy",
        "fig_4_11_survey_sand",
        "fig_4_12_survey_heights_sand",
        "fig_volume_calibration",
    ):
        assert (root / f"reports/figures/{f}.png").stat().st_size > 10_000, f
    assert "measurements per s" in (root / "reports/benchmarks.md").read_text()


@pytest.mark.parametrize(
    "override, key",
    [
        ("drone.start_xy=[14.0,30.0]", "drone.start_xy"),  # inside the no-fly rectangle
        ("drone.features.wall_x_m=-5.0", "drone.features"),  # features behind the camera: no feasible start
    ],
)
def test_drone_localisation_refuses_before_writing(project, stage_python, override, key):
    root, _ = project
    out = root / "data/processed/drone/dem/free_space.npz"
    before = out.stat().st_mtime_ns
    res = stage_python.run(["stages/drone_localisation.py", override], root)
    line = one_line_error(res)
    assert key in line
    assert out.stat().st_mtime_ns == before


@pytest.mark.parametrize(
    "planner, override, expect",
    [
        ("greedy", "drone.budget.steps=0", ("drone.budget.steps", "at least one step")),
        # the pattern through the crane bay: the library names its argument `rect`, the stage the key
        (
            "square_wave",
            "drone.planners.square_wave.rect=[2.0,27.0,2.0,31.0]",
            ("drone.planners.square_wave.rect", "leaves C_free"),
        ),
    ],
)
def test_drone_flight_refuses_a_bad_plan_before_writing(project, stage_python, planner, override, expect):
    root, _ = project
    out = root / f"data/processed/drone/dem/flight_{planner}.npz"
    before = out.stat().st_mtime_ns
    res = stage_python.run(["stages/drone_flight.py", f"drone.planner={planner}", override], root)
    line = one_line_error(res)
    assert all(e in line for e in expect), line
    assert out.stat().st_mtime_ns == before


def test_drone_terrain_refuses_a_nan_heightmap(project, stage_python):
    import numpy as np

    root, _ = project
    h = np.ones((20, 30))
    h[4, 7] = np.nan
    np.save(root / "data/raw/pile_nan.npy", h)
    out = root / "data/processed/drone/dem/terrain.npz"
    before = out.stat().st_mtime_ns
    res = stage_python.run(
        [
            "stages/drone_terrain.py",
            "drone.terrain.source=file",
            "drone.terrain.file=data/raw/pile_nan.npy",
        ],
        root,
    )
    line = one_line_error(res)
    assert "pile_nan.npy" in line and "row 4, column 7" in line
    assert out.stat().st_mtime_ns == before
    # a heightmap far smaller than the hall (2 x 3 cells, 0.1 x 0.15 m under a 30 m flight box) is refused
    np.save(root / "data/raw/pile_tiny.npy", np.ones((3, 2)))
    cmd = [
        "stages/drone_terrain.py",
        "drone.terrain.source=file",
        "drone.terrain.file=data/raw/pile_tiny.npy",
    ]
    line = one_line_error(stage_python.run([*cmd, "drone.terrain.file_spacing_m=0.05"], root))
    assert "drone.localisation.box" in line and "leaves the terrain's domain" in line
    assert out.stat().st_mtime_ns == before


def test_stage_sweeps_with_hydra_multirun(project):
    root, _ = project
    sh([sys.executable, "stages/sysid.py", "-m", "sysid.block_rows=10,12"], root)
    models = sorted(root.glob("multirun/*/*/*/models/linear/lti.json"))
    assert len(models) == 2
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{root / 'mlflow.db'}")
    exp = client.get_experiment_by_name("ddtp-chapter-2")  # sysid is Chapter 2's
    runs = client.search_runs([exp.experiment_id], "tags.stage = 'sysid'")
    parents = [r for r in runs if r.info.run_name == "sysid-sweep"]
    assert len(parents) == 1
    children = [r for r in runs if r.data.tags.get("mlflow.parentRunId") == parents[0].info.run_id]
    assert sorted(r.data.params["sysid.block_rows"] for r in children) == ["10", "12"]


@pytest.mark.parametrize("launcher, rows", [("cores", [11, 13, 15]), ("local_jobs", [9, 17])])
def test_a_sweep_on_a_parallel_launcher_loses_no_run(project, launcher, rows):
    """conf/hydra/launcher: joblib on the cores (2 jobs at once) and submitit's local processes (all at
    once), both writing to the SQLite file: every job's run is there, under the sweep's parent."""
    root, _ = project
    extra = ["hydra.launcher.n_jobs=2"] if launcher == "cores" else []
    values = ",".join(map(str, rows))
    cmd = ["stages/sysid.py", "-m", f"hydra/launcher={launcher}", *extra, f"sysid.block_rows={values}", "workers=1"]
    sh([sys.executable, *cmd], root)
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{root / 'mlflow.db'}")
    exp = client.get_experiment_by_name("ddtp-chapter-2")
    runs = client.search_runs([exp.experiment_id], "tags.stage = 'sysid'")
    mine = [r for r in runs if r.data.params.get("sysid.block_rows") in {str(v) for v in rows}]
    assert sorted(int(r.data.params["sysid.block_rows"]) for r in mine) == rows
    (parent,) = {r.data.tags["mlflow.parentRunId"] for r in mine}
    assert client.get_run(parent).info.run_name == "sysid-sweep"
    assert all(r.info.status == "FINISHED" for r in mine)


def test_ilc_step_size_sweeps_with_hydra_multirun(project):
    root, _ = project
    sh(
        [
            sys.executable,
            "stages/ilc_campaign.py",
            "-m",
            "ilc.campaign=sim_models",
            "ilc.campaigns.sim_models.gradients=[lm]",
            "ilc.settings.c=0.2,0.9",
        ],
        root,
    )
    assert len(sorted(root.glob("multirun/*/*/*/data/processed/ilc/sim_models.npz"))) == 2
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{root / 'mlflow.db'}")
    exp = client.get_experiment_by_name("ddtp-chapter-3")
    runs = client.search_runs([exp.experiment_id], "tags.stage = 'ilc_campaign'")
    parent = [r for r in runs if r.info.run_name == "ilc_campaign-sweep"]
    assert len(parent) == 1
    jobs = [r for r in runs if r.data.tags.get("mlflow.parentRunId") == parent[0].info.run_id]
    assert sorted(r.data.params["ilc.settings.c"] for r in jobs) == ["0.2", "0.9"]
    for job in jobs:  # each job's one ILC run once per seed (the smoke profile's 2), with its convergence curve
        points = [r for r in runs if r.data.tags.get("mlflow.parentRunId") == job.info.run_id]
        assert sorted(p.data.params["seed"] for p in points) == ["0", "1"]
        for point in points:
            assert point.data.params["c"] == job.data.params["ilc.settings.c"]
            hist = client.get_metric_history(point.info.run_id, "rms_um")
            assert [m.step for m in hist] == [0, 1, 2] and hist[-1].value < hist[0].value


def test_the_dag_twice_from_clean_gives_the_same_metrics(project):
    """Reliability: the smoke DAG run twice from clean (``ddtp.repro`` with stages side by side, then a
    plain ``dvc repro`` one stage at a time) gives every value of ``reports/metrics/*.json`` bit for bit,
    the measurements of speed excepted (``ddtp.determinism.TIMING_FILES`` / ``TIMING_KEY``)."""
    from ddtp.determinism import compared_values, differences

    proc = _RERUN["proc"]
    assert proc.wait(timeout=1800) == 0, _RERUN["log"].read_text()[-3000:]
    compared = compared_values(_RERUN["root"])
    assert len(compared) > 1000  # every stage's metrics, not a few files
    assert {f for f, _ in compared} >= {
        "model_accuracy.json",
        "table_2_2.json",
        "ilc_sim_models.json",
        "drone_report.json",
    }
    diff = differences(_RERUN["first"], _RERUN["root"])
    assert not diff, "\n".join(diff[:40])
