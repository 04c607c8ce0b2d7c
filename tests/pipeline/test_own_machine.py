"""Your own machine, end to end: a twin of other parameters plays the stranger's stage, and it is
reached only through the exported CSV and the logs it writes back.  The chain (experiments from the
machine's log, n4sid, training, a part optimised, ILC) runs with the twin switched off."""

from __future__ import annotations

import json
import warnings

import numpy as np
import pandas as pd
import pytest

from conftest import ROOT, smoke_config
from ddtp.cli import StageContext
from ddtp.experiments.dataset import Trajectory, TrajectorySet
from ddtp.geometry.contour import deviation_norms
from ddtp.geometry.references import constant_speed
from ddtp.geometry.shapes import circle
from ddtp.geometry.user_contour import load_part
from ddtp.ilc import ILCSettings, LiftedLinearGradient, init
from ddtp.machine import export_inputs, log_frame, read_logs
from ddtp.model.ann import load_pair
from ddtp.optim.two_stage import hold, workspace_of
from ddtp.pipeline import excitation, experiments, geometry, optimise_contour, sysid, train
from ddtp.pipeline import export_inputs as export_inputs_stage
from ddtp.plant import StageTwin
from ddtp.plant.limits import InputGuard
from ddtp.sysid import LTIModel

# the stranger's stage: a stiffer, lighter X, a softer, heavier Y, more friction (not conf/plant's twin)
STRANGER = (
    "plant.x.mass_kg=1.6",
    "plant.x.nominal_mass_kg=1.6",
    "plant.x.bandwidth_hz=14.0",
    "plant.x.coulomb_n=2.5",
    "plant.y.mass_kg=10.0",
    "plant.y.nominal_mass_kg=10.0",
    "plant.y.bandwidth_hz=4.5",
    "plant.y.viscous_n_s_m=15.0",
)


TWIN_RUN = StageTwin.run  # the twin, for the stranger's machine only: the chain finds StageTwin.run refusing


def refuse(*args, **kwargs):
    raise AssertionError("the chain ran the stage twin")


class StrangersMachine:
    """Plays a CSV of inputs (read with pandas, as a controller's script would) and writes its log
    as a CSV in millimetres with its own clock; a twin of other parameters inside."""

    def __init__(self):
        self.twin = StageTwin(smoke_config(*STRANGER).plant)
        self.rng = np.random.default_rng(7)
        self.rate = 400.0

    def play(self, inputs_csv, log_csv):
        table = pd.read_csv(inputs_csv)
        ids = sorted(table.traj_id.unique())
        rs = [table[table.traj_id == k][["r_x_m", "r_y_m"]].to_numpy() for k in ids]
        with warnings.catch_warnings():  # its inputs above the recommended limits: expected here
            warnings.simplefilter("ignore", UserWarning)
            gammas = TWIN_RUN(self.twin, rs, self.rng)
        log = log_frame(rs, gammas, self.rate, "mm")
        log["t_s"] += 100.0
        log.to_csv(log_csv, index=False)
        return rs, gammas


@pytest.fixture(scope="module")
def chain(tmp_path_factory):
    """The chain on the stranger's logs, the twin refusing: gen1 exported, played, imported; n4sid; training."""
    root = tmp_path_factory.mktemp("own_machine")
    cfg = smoke_config(
        "tracking.enabled=false",
        "experiments.source=machine",
        "train.epochs=2",
        "train.max_windows=8000",
        "train.eval_windows=4000",
    )
    ctx = StageContext("x", root, root)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(StageTwin, "run", refuse)
        geometry.run(cfg, StageContext("geometry", ROOT, root))  # reads the airfoil file of the repository
        excitation.run(cfg, ctx)
        summary = export_inputs_stage.run(cfg, ctx)
        machine = StrangersMachine()
        (root / cfg.paths.machine_dir).mkdir(parents=True)
        rs, gammas = machine.play(root / cfg.paths.exports_dir / "gen1.csv", root / cfg.paths.machine_dir / "gen1.csv")
        metrics = experiments.run(cfg, ctx)
        sysid.run(cfg, ctx)
        train.run(cfg, ctx)
    return root, cfg, machine, summary, metrics, rs, gammas


def held_out_move():
    """A circle of 4 mm, from rest to rest in 1 s, at the workspace centre (in no training set)."""
    shape = circle(0.004)
    t = np.arange(400) / 400.0
    return shape.point_at(shape.length * (t - np.sin(2 * np.pi * t) / (2 * np.pi))) + [0.15, 0.12]


def test_the_chain_learns_the_strangers_machine_from_its_logs_only(chain):
    root, cfg, machine, summary, metrics, rs, gammas = chain
    side = json.loads((root / cfg.paths.exports_dir / "gen1.json").read_text())
    assert summary["trajectories"] == side["trajectories"] == len(rs)
    logs = TrajectorySet.read(root / cfg.paths.logs_dir / "gen1.parquet", require_outputs=True)
    assert metrics["trajectories"] == len(logs) == len(rs)
    for t, g in zip(logs, gammas):  # the machine's log, from mm, is what the models learn from
        np.testing.assert_allclose(t.gamma, g, rtol=0, atol=1e-12)
    assert {t.meta["split"] for t in logs} == {"train", "validation"}
    assert (root / cfg.paths.ann_dir / "nl2_gen1" / "x.pt").is_file()
    # the models are the stranger's, not conf/plant's twin's: one held-out move on both machines.  The
    # ANN (the high-fidelity model) predicts the stranger far better; the linear model (D = 0, the
    # thesis's low-fidelity one: its misfit dominates on both machines) still predicts it better
    lti = LTIModel.load(root / cfg.paths.linear_model)
    x, y = load_pair(root / cfg.paths.ann_dir / "nl2_gen1")
    r = held_out_move()
    stranger = TWIN_RUN(machine.twin, [r], np.random.default_rng(1))[0]
    ours = TWIN_RUN(StageTwin(cfg.plant), [r], np.random.default_rng(1))[0]
    predicted = {
        "linear": lti.predict(r, 1 / 400.0),
        "ann": np.column_stack([x.predict(r[:, 0])[0], y.predict(r[:, 1])[0]]),
    }
    err = {k: [np.sqrt(np.mean((p - g) ** 2)) * 1e6 for g in (stranger, ours)] for k, p in predicted.items()}
    assert err["ann"][0] < 0.4 * err["ann"][1], err
    assert err["linear"][0] < err["linear"][1], err


def test_a_part_and_ilc_on_the_strangers_machine(chain, tmp_path, monkeypatch):
    root, cfg, machine, *_ = chain
    monkeypatch.setattr(StageTwin, "run", refuse)
    part = tmp_path / "bracket.csv"
    th = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    rad = 3.0 * (1 + 0.2 * np.cos(3 * th))
    part.write_text(
        "x_mm,y_mm\n" + "\n".join(f"{a:.5f},{b:.5f}" for a, b in zip(rad * np.cos(th), rad * np.sin(th))) + "\n"
    )
    out = {}
    for ann in (None, root / cfg.paths.ann_dir / "nl2_gen1"):
        pcfg = smoke_config(
            "tracking.enabled=false",
            f"contour.path={part}",
            f"contour.linear_model={root / cfg.paths.linear_model}",
            f"contour.ann={ann}" if ann else "contour.ann=null",
            "contour.run_on_twin=false",
            f"contour.output_dir={tmp_path / str(bool(ann))}",
            "optim.a_max_m_s2=1.0",
        )
        res = optimise_contour.run(pcfg, StageContext("optimise_contour", ROOT, tmp_path))
        ref = pd.read_csv(tmp_path / str(bool(ann)) / "bracket" / "reference.csv", comment="#")
        out[bool(ann)] = (res, ref[["r_x_m", "r_y_m"]].to_numpy())
    contour = load_part(part, workspace_of(pcfg.plant), margin_m=pcfg.contour.margin_m)  # as the stage places it
    guard = InputGuard(cfg.plant.workspace, cfg.plant.limits)
    res, u = out[True]
    assert out[False][0]["duration_s"] == res["duration_s"]  # stage 2 keeps stage 1's T
    base = hold(constant_speed(contour, res["duration_s"], 400.0), int(round(res["settle_s"] * 400)))
    names = ("stage 1", "two-stage", "constant speed")
    sets = TrajectorySet([Trajectory(r, {"shape": n}) for r, n in zip((out[False][1], u, base), names)])
    export_inputs(sets, tmp_path / "part.csv", guard, 400.0)
    machine.play(tmp_path / "part.csv", tmp_path / "part_log.csv")
    l2 = {
        n: deviation_norms(contour, t.gamma).as_um()["L2_um"]
        for n, t in zip(names, read_logs(tmp_path / "part_log.csv", 400.0, inputs=sets))
    }
    # Sec. 2.5 on the stranger's stage: stage 1 (its linear model) fixes T and beats the constant-speed
    # input of that T, and stage 2 (its ANN) brings the accuracy (measured: 348, 50 and 479 um)
    assert l2["stage 1"] < l2["constant speed"], l2
    assert l2["two-stage"] < min(l2["stage 1"], l2["constant speed"]) / 3, l2

    # OB-ILC (Algorithm 1) on the stranger's stage with its identified LM, each trial through the files
    lti = LTIModel.load(root / cfg.paths.linear_model)
    w = cfg.plant.workspace
    settings = ILCSettings(rate_hz=400.0, workspace_m=(w.x_min_m, w.x_max_m, w.y_min_m, w.y_max_m), max_iterations=3)
    ilc = init(base, LiftedLinearGradient(lti, 400.0), settings)
    k = 0
    while not ilc.done:
        export_inputs(TrajectorySet([Trajectory(ilc.input, {"shape": "ilc"})]), tmp_path / f"ilc{k}.csv", guard, 400.0)
        machine.play(tmp_path / f"ilc{k}.csv", tmp_path / f"ilc{k}_log.csv")
        ilc.step(read_logs(tmp_path / f"ilc{k}_log.csv", 400.0).trajectories[0].gamma)
        k += 1
    rms = [r.rms_um for r in ilc.history]
    assert k == 3 and rms[-1] < rms[0] / 5, rms  # measured: 759, 84, 60 um
