"""Stage ``benchmarks``: ``reports/benchmarks.md`` from measured numbers only (:mod:`ddtp.benchmarks`).

Timed here: the stage twin's speed over batch sizes (on random excitation), stage 1 (2.8) alone at
several N (on the sysid stage's model) and the height-grid fusion.  From the other stages' metrics: the
twin's speed in ``experiments``, the N4SID fit, ANN training beside its matmul roofline, the
optimisation, ILC and drone timings, and the whole DAG as ``make timing`` last measured it
(:func:`ddtp.benchmarks.tabulated`).  Writes it and ``<metrics_dir>/benchmarks.json``.
"""

from __future__ import annotations

from typing import Any

from ddtp import benchmarks as bench
from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.experiments.dataset import TrajectorySet
from ddtp.geometry.store import load_contours
from ddtp.io import read_json, write_text
from ddtp.names import checkpoint_name
from ddtp.reports import render
from ddtp.sysid import LTIModel
from ddtp.tracking import publish


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    mdir = ctx.inp(cfg.paths.metrics_dir)
    exp = read_json(mdir / f"experiments_{cfg.experiments.set}.json")
    sysid = read_json(mdir / "sysid.json")
    name = checkpoint_name(cfg.model.name, cfg.train.generation)
    train = read_json(mdir / f"train_{name}.json")
    inputs = TrajectorySet.read(ctx.inp(cfg.paths.inputs_dir) / f"{cfg.experiments.set}.parquet")
    pool = [t.r for t in inputs.select(source="random")]
    if not pool:
        raise DataError("benchmarks", "the input set has no random trajectories to time the twin on")
    twin_rows = bench.time_twin(cfg.plant, pool, cfg.benchmarks.twin_batch_sizes, cfg.benchmarks.seed)
    b1, b2 = cfg.benchmarks.stage1, cfg.benchmarks.stage2
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    if b1.shape not in contours:
        raise DataError(ctx.inp(cfg.paths.geometry), f"holds no contour named {b1.shape!r} (benchmarks.stage1.shape)")
    lti = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    stage1_rows = bench.time_stage1(contours[b1.shape], lti, cfg.optim, cfg.plant, b1.a_max_m_s2, b1.points)
    text = render(
        "benchmarks.md.j2",
        profile=cfg.profile_name,
        machine=bench.machine(),
        plant=cfg.plant,
        optim=cfg.optim,
        ilc=cfg.ilc.settings,
        drone=cfg.drone,
        b=cfg.benchmarks,
        exp=exp,
        sysid=sysid,
        ann_name=name,
        twin_rows=twin_rows,
        stage1_rows=stage1_rows,
        train_rows=bench.training_rows(train),
        fusion=bench.time_fusion(cfg.drone.map),
        **bench.tabulated(mdir, cfg.optim.results.table_a_max, b2.report, b2.tolerance, cfg.drone.scenes),
    )
    out = ctx.out(cfg.paths.reports_dir) / "benchmarks.md"
    write_text(out, text)
    metrics = bench.summary(twin_rows, stage1_rows, exp, sysid, train)
    publish(cfg, ctx, metrics, artifacts={None: out}, logged=bench.run_metrics(metrics))
    print(f"benchmarks: {len(twin_rows)} twin batch sizes, {len(stage1_rows)} stage-1 solves timed -> {out}")
    return metrics
