"""Stage ``benchmarks``: ``reports/benchmarks.md`` from measured numbers only (:mod:`ddtp.benchmarks`).

- the stage twin's speed (trajectory-seconds simulated per wall-second) over batch sizes,
  timed here on random excitation inputs, and as measured by the ``experiments`` stage;
- the N4SID fit time (``sysid`` stage);
- stage 1 (2.8) alone at several N, timed here on the sysid stage's linear model;
- ANN training throughput (windows per second) beside the matmul roofline measured with it, and
  epoch time (``train`` stage);
- the optimisation, ILC and drone timings the other stages measured, and the whole DAG stage by
  stage as ``make timing`` last measured it (``reports/metrics/pipeline_timing.json``).

Rerun with ``python stages/benchmarks.py`` (or ``dvc repro benchmarks``).
"""

from __future__ import annotations

from typing import Any

from ddtp import benchmarks as bench
from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.drone.store import PLANNERS, metrics_name
from ddtp.errors import DataError
from ddtp.experiments.dataset import TrajectorySet
from ddtp.geometry.store import load_contours
from ddtp.io import read_json, write_json, write_text
from ddtp.names import a_max_tag
from ddtp.pipeline.train import checkpoint_dir
from ddtp.reports import render
from ddtp.sysid import LTIModel
from ddtp.timing import timing_file, timing_section
from ddtp.tracking import stage_run

ILC_TIMED = ("sim_models", "sim_inits", "sim_stepsize", "twin_inits")  # the campaigns at N = 314
PROFILES_TIMED = ("default", "smoke")  # the `make timing` (and `make timing-smoke`) sections, when written


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    mdir = ctx.inp(cfg.paths.metrics_dir)
    exp = read_json(mdir / f"experiments_{cfg.experiments.set}.json")
    sysid = read_json(mdir / "sysid.json")
    name = checkpoint_dir(cfg).rsplit("/", 1)[-1]
    train = read_json(mdir / f"train_{name}.json")
    inputs = TrajectorySet.read(ctx.inp(cfg.paths.inputs_dir) / f"{cfg.experiments.set}.parquet")
    pool = [t.r for t in inputs.select(source="random")]
    if not pool:
        raise DataError("benchmarks", "the input set has no random trajectories to time the twin on")
    twin_rows = bench.time_twin(cfg.plant, pool, cfg.benchmarks.twin_batch_sizes, cfg.benchmarks.seed)
    b1 = cfg.benchmarks.stage1
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    if b1.shape not in contours:
        raise DataError(ctx.inp(cfg.paths.geometry), f"holds no contour named {b1.shape!r} (benchmarks.stage1.shape)")
    lti = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    stage1_rows = bench.time_stage1(contours[b1.shape], lti, cfg.optim, cfg.plant, b1.a_max_m_s2, b1.points)
    train_rows = bench.training_rows(train)
    results = {a: read_json(mdir / f"ch2_results_{a_max_tag(a)}.json") for a in cfg.optim.results.table_a_max}
    stage2 = read_json(mdir / f"{cfg.benchmarks.stage2.report}.json")
    tolerance_pct = 100 * cfg.benchmarks.stage2.tolerance
    campaigns = {n: read_json(mdir / f"ilc_{n}.json") for n in ILC_TIMED if (mdir / f"ilc_{n}.json").is_file()}
    ilc_rows = bench.ilc_rows(campaigns)
    flights = {
        (scene, p): read_json(mdir / metrics_name("drone_flight", scene, p))
        for scene in cfg.drone.scenes
        for p in PLANNERS
        if (mdir / metrics_name("drone_flight", scene, p)).is_file()
    }
    timing = [read_json(mdir / timing_file(p)) for p in PROFILES_TIMED if (mdir / timing_file(p)).is_file()]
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
        train_rows=train_rows,
        optimisation_rows=bench.optimisation_rows(results),
        stage2=stage2,
        tolerance_pct=tolerance_pct,
        stage2_rows=bench.stage2_rows(stage2, tolerance_pct),
        ilc_rows=ilc_rows,
        ilc_misses=bench.ilc_misses(ilc_rows),
        ilc_target_ms=bench.ILC_TARGET_MS,
        fusion=bench.time_fusion(cfg.drone.map),
        flight_rows=bench.flight_rows(flights),
        timing_sections=["\n".join(timing_section(t)) for t in timing],
    )
    out = ctx.out(cfg.paths.reports_dir) / "benchmarks.md"
    write_text(out, text)
    metrics = {
        "twin": twin_rows,
        "twin_speed_experiments": exp["twin_speed_traj_s_per_s"],
        "n4sid_s": sysid["n4sid_s"],
        "train_samples_per_s": {ax: train[ax]["samples_per_s"] for ax in bench.AXES},
        "train_epoch_s": {ax: train[ax]["epoch_s"] for ax in bench.AXES},
        "train_roofline_pct": {r["axis"]: r["% of the roofline (best of both)"] for r in train_rows},
        "stage1": stage1_rows,
    }
    write_json(ctx.out(cfg.paths.metrics_dir) / "benchmarks.json", metrics)
    with stage_run(cfg, ctx) as log:
        log.metrics({f"twin_traj_s_per_s_batch{r['batch size']}": r["trajectory-s per s"] for r in twin_rows})
        log.metrics({"n4sid_s": sysid["n4sid_s"], "train_samples_per_s_x": train["x"]["samples_per_s"]})
        log.artifact(out)
    best = max(twin_rows, key=lambda r: r["trajectory-s per s"])
    print(
        f"benchmarks: twin {best['trajectory-s per s']:.0f} trajectory-s per s (batch {best['batch size']}), "
        f"n4sid {sysid['n4sid_s']:.2f} s, training {train['x']['samples_per_s']:.0f} samples/s -> {out.relative_to(ctx.out_root)}"
    )
    return metrics
