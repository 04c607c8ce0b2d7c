"""Stage ``benchmarks``: ``reports/benchmarks.md`` from measured numbers only.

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

import dataclasses
import os
import platform
import time
import warnings
from typing import Any

import numpy as np
import torch

from ddtp.cli import StageContext
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.experiments.dataset import TrajectorySet
from ddtp.geometry.store import load_contours
from ddtp.io import read_json, write_json, write_text
from ddtp.optim.stage1 import solve_stage1
from ddtp.optim.two_stage import stage1_problem
from ddtp.pipeline.drone_common import PLANNERS, metrics_name
from ddtp.pipeline.train import checkpoint_dir
from ddtp.plant import StageTwin
from ddtp.reports import markdown_table
from ddtp.sysid import LTIModel
from ddtp.timing import timing_file, timing_section
from ddtp.tracking import stage_run


def time_twin(cfg: Config, inputs: TrajectorySet) -> list[dict[str, Any]]:
    """Trajectory-seconds per wall-second for each batch size."""
    rate = cfg.plant.input_rate_hz
    pool = [t.r for t in inputs.select(source="random")]
    if not pool:
        raise DataError("benchmarks", "the input set has no random trajectories to time the twin on")
    twin = StageTwin(cfg.plant)
    rows = []
    for b in cfg.benchmarks.twin_batch_sizes:
        batch = [pool[k % len(pool)] for k in range(b)]
        n = sum(len(r) for r in batch) / b
        rng = np.random.default_rng(cfg.benchmarks.seed)
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            twin.run(batch, rng, batch_size=b)
        wall = time.perf_counter() - t0
        sim = b * n / rate
        rows.append(
            {
                "batch size": b,
                "trajectory-s simulated": sim,
                "wall s": wall,
                "trajectory-s per s": sim / wall,
                "µs per control step": wall / (n * twin.substeps) * 1e6,
            }
        )
    return rows


def time_stage1(cfg: Config, ctx: StageContext) -> list[dict[str, Any]]:
    """One stage-1 solve per N of ``benchmarks.stage1.points``."""
    b = cfg.benchmarks.stage1
    contours = load_contours(ctx.inp(cfg.paths.geometry))
    if b.shape not in contours:
        raise DataError(ctx.inp(cfg.paths.geometry), f"holds no contour named {b.shape!r} (benchmarks.stage1.shape)")
    lti = LTIModel.load(ctx.inp(cfg.paths.linear_model))
    oc = dataclasses.replace(cfg.optim, a_max_m_s2=b.a_max_m_s2)
    rows = []
    for n in b.points:
        t0 = time.perf_counter()
        res = solve_stage1(stage1_problem(contours[b.shape], lti, oc, cfg.plant, n_points=n))
        rows.append(
            {
                "N": n,
                "T s": res.duration_s,
                "IPOPT iterations": res.stats["iterations"],
                "IPOPT s": res.stats["solve_s"],
                "total s": time.perf_counter() - t0,
                "status": res.status,
            }
        )
    return rows


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    mdir = ctx.inp(cfg.paths.metrics_dir)
    exp = read_json(mdir / f"experiments_{cfg.experiments.set}.json")
    sysid = read_json(mdir / "sysid.json")
    name = checkpoint_dir(cfg).rsplit("/", 1)[-1]
    train = read_json(mdir / f"train_{name}.json")
    inputs = TrajectorySet.read(ctx.inp(cfg.paths.inputs_dir) / f"{cfg.experiments.set}.parquet")
    twin_rows = time_twin(cfg, inputs)
    machine = f"{platform.processor() or platform.machine()}, {os.cpu_count()} logical CPUs, torch {torch.__version__} ({torch.get_num_threads()} threads)"
    # both axes' networks have the same products: the roofline is the better of the two measurements (each
    # worker measured it while the other did whatever it did then; the two logical CPUs may share a core)
    roof = max(train[ax]["roofline_samples_per_s"] for ax in ("x", "y"))
    train_rows = [
        {
            "axis": ax,
            "device": train["device"],
            "windows per epoch": train[ax]["train_windows"],
            "epochs": train[ax]["epochs"],
            "samples per s": train[ax]["samples_per_s"],
            "roofline measured beside it": train[ax]["roofline_samples_per_s"],
            "% of the roofline (best of both)": 100.0 * train[ax]["samples_per_s"] / roof,
            "s per epoch": train[ax]["epoch_s"],
            "best validation σ [µm]": train[ax]["best_val_sigma_um"],
        }
        for ax in ("x", "y")
    ]
    stage1_rows = time_stage1(cfg, ctx)
    lines = [
        "# Benchmarks",
        "",
        f"Written by the `benchmarks` stage (`python stages/benchmarks.py`), profile `{cfg.profile_name}`, on {machine}.",
        "Every number below was measured by a run; the stage timings are those of the last `dvc repro`.",
        "",
        "## Stage twin",
        "",
        "Timed here: the random excitation inputs (reused cyclically for large batches), simulated at "
        f"{cfg.plant.control_rate_hz} Hz (the compiled loop of `ddtp.plant.twin`, its threads splitting the batch).",
        "",
        markdown_table(twin_rows, list(twin_rows[0].keys()), digits=2),
        f"In the `experiments` stage: {exp['trajectories']} trajectories, {exp['simulated_s']:.0f} trajectory-s in "
        f"{exp['wall_s']:.1f} s = **{exp['twin_speed_traj_s_per_s']:.0f} trajectory-s per s** (batch {exp['batch_size']}; this wall "
        "time includes numba compiling the loop on a fresh clone, the batches' unequal lengths and building the logs).",
        "",
        "## N4SID (sysid stage)",
        "",
        f"{sysid['training_points']} points (2 inputs, 2 outputs, order 4): **{sysid['n4sid_s']:.2f} s** "
        f"({sysid['points_per_s']:.0f} points per s), including the least-squares fit of B, D.",
        "",
        "## Stage 1 alone (2.8)",
        "",
        f"`{cfg.benchmarks.stage1.shape}` at a_max {cfg.benchmarks.stage1.a_max_m_s2:g} m/s², the sysid stage's linear "
        "model, one solve per N (CasADi graph and IPOPT/MUMPS; *total* includes building the problem).",
        "",
        markdown_table(stage1_rows, list(stage1_rows[0].keys()), digits=2),
        f"## ANN training ({name})",
        "",
        "Samples (windows) per second of the training loop, forward and backward, beside the roofline: the same "
        "matrix products timed alone on this CPU in the same process (`ddtp.model.train.matmul_roofline`), the better "
        "of the two axes' measurements taken as the roofline of both.",
        "",
        markdown_table(train_rows, list(train_rows[0].keys()), digits=2),
        *_optimisation_section(cfg, mdir),
        *_ilc_section(cfg, mdir),
        *_drone_section(cfg, mdir),
        *_timing_section(mdir),
    ]
    out = ctx.out(cfg.paths.reports_dir) / "benchmarks.md"
    write_text(out, "\n".join(lines) + "\n")
    metrics = {
        "twin": twin_rows,
        "twin_speed_experiments": exp["twin_speed_traj_s_per_s"],
        "n4sid_s": sysid["n4sid_s"],
        "train_samples_per_s": {ax: train[ax]["samples_per_s"] for ax in ("x", "y")},
        "train_epoch_s": {ax: train[ax]["epoch_s"] for ax in ("x", "y")},
        "train_roofline_pct": {ax: r["% of the roofline (best of both)"] for ax, r in zip(("x", "y"), train_rows)},
        "stage1": stage1_rows,
    }
    metrics_file = ctx.out(cfg.paths.metrics_dir) / "benchmarks.json"
    write_json(metrics_file, metrics)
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


def _optimisation_section(cfg: Config, mdir: Any) -> list[str]:
    """Stage-1 and stage-2 time per shape (the ch2_results runs at Table 2.2's a_max), and the
    side-by-side stage-2 benchmark against IPOPT (bench_stage2)."""
    from ddtp.names import a_max_tag as tag

    rows = []
    for a in cfg.optim.results.table_a_max:
        m = read_json(mdir / f"ch2_results_{tag(a)}.json")
        for shape, c in m["cases"].items():
            it = c.get("stage2_iterations", {})
            rows.append(
                {
                    "shape": shape,
                    "a_max": f"{a:g}",
                    "stage 1 points N": c["stage1_points"],
                    "stage 1 iterations": c["stage1_iterations"],
                    "stage 1 s": c["stage1_solve_s"],
                    "stage 2 samples M": c["samples"],
                    "stage 2 iterations x / y": f"{it.get('x')} / {it.get('y')}",
                    "stage 2 s": c.get("stage2_solve_s"),
                    "converged": "yes" if c["success"] else "no",
                }
            )
    b = read_json(mdir / f"{cfg.benchmarks.stage2.report}.json")
    tol = 100 * cfg.benchmarks.stage2.tolerance
    brows = [
        {
            "shape": r["shape"],
            "axis": r["axis"],
            "solver": r["solver"],
            "objective µm²": r["objective"],
            "gap to best %": r["gap_pct"],
            "status": r["status"],
            "wall s": r["wall_s"],
            f"time to within {tol:g} % of best, s": r["time_to_best_s"],
            "vs ours": r["time_vs_reference"],
        }
        for r in b["rows"]
    ]
    speed = (
        f"IPOPT needs at least {b['min_speedup']:.1f}x our time to come within {tol:g} % of the best objective"
        if b["min_speedup"] is not None
        else f"IPOPT never comes within {tol:g} % of the best objective"
    )
    return [
        "",
        "## Two-stage optimisation per shape (ch2_results)",
        "",
        f"Stage 1 (CasADi + IPOPT/MUMPS, linear model) and stage 2 (our Gauss-Newton SQP + OSQP, ANN "
        f"`{cfg.optim.results.ann}`, both axes; M includes the {cfg.optim.settle_s:g} s held tail's outputs in its cost) "
        "as timed inside the `ch2_results` stages.",
        "",
        markdown_table(rows, list(rows[0].keys()), digits=2) if rows else "(no shapes)",
        "## Stage 2 against IPOPT (bench_stage2)",
        "",
        f"{', '.join(cfg.benchmarks.stage2.shapes)} at a_max {cfg.benchmarks.stage2.a_max_m_s2:g}, IPOPT stopped after "
        f"{b['ipopt_max_cpu_s']:g} s of CPU per solve, every iterate scored by one function; ours ends within "
        f"{b['ours_worst_gap_pct']:.2f} % of the best objective; {speed} (details: `reports/{cfg.benchmarks.stage2.report}.md`; "
        "the long comparison, 10 min of CPU per IPOPT solve on three shapes: `reports/benchmarks_stage2_long.md`, `make bench-stage2`).",
        "",
        markdown_table(brows, list(brows[0].keys()), digits=2),
    ]


ILC_TIMED = ("sim_models", "sim_inits", "sim_stepsize", "twin_inits")  # the campaigns at N = 314


def _ilc_section(cfg: Config, mdir: Any) -> list[str]:
    """Time per OB-ILC iteration (Jacobian + QP, both axes) as measured inside the campaigns."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = {}
    meta: dict[str, Any] = {}
    for name in ILC_TIMED:
        path = mdir / f"ilc_{name}.json"
        if not path.is_file():
            continue
        m = read_json(path)
        meta[name] = m
        for r in m["runs"].values():
            if r["step_s_median"] is not None:
                groups.setdefault((name, r["gradient"]), []).append(r)
    rows = []
    for (name, grad), runs in groups.items():
        m = meta[name]
        step = [r["step_s_median"] * 1e3 for r in runs]
        trial = [(r["wall_s"] - r["step_s_median"] * (r["trials"] - 1)) / r["trials"] * 1e3 for r in runs]
        rows.append(
            {
                "campaign": name,
                "process": m["process"],
                "N": m["samples"],
                "gradient model": grad,
                "runs": len(runs),
                "Jacobian ms": float(np.median([r["jacobian_s_median"] * 1e3 for r in runs])),
                "QP ms": float(np.median([r["qp_s_median"] * 1e3 for r in runs])),
                "Jacobian + QP ms": float(np.median(step)),
                "slowest run ms": float(max(step)),
                "OSQP iterations": float(np.median([r["qp_iterations_median"] for r in runs])),
                "trial (process) ms": float(np.median(trial)),
            }
        )
    if not rows:
        return []
    return [
        "",
        "## OB-ILC iteration (ilc_campaign)",
        "",
        "As timed inside the `ilc_campaign` stages, per campaign and gradient model: the median over its runs of each "
        "run's median per iteration, and the slowest run's median. *Jacobian*: the gradient model's F (2N x 2N, both "
        "axes; LM is constant, built once); *QP*: (3.10) by OSQP (condensed, warm-started; "
        f"eps_abs {cfg.ilc.settings.osqp_eps_abs:g} µm, eps_rel {cfg.ilc.settings.osqp_eps_rel:g}). *trial*: the rest of the wall time per iteration, mostly the process "
        f"(NL2's forward pass, or the stage twin at {cfg.plant.control_rate_hz} Hz).",
        "",
        markdown_table(rows, list(rows[0].keys()), digits=1),
        "Target: Jacobian + QP under 100 ms for N = 314 on 2 cores. "
        + (
            (
                "Missed by: "
                + "; ".join(
                    f"{r['campaign']} {r['gradient model']} (median {r['Jacobian + QP ms']:.0f} ms, "
                    f"slowest run {r['slowest run ms']:.0f} ms)"
                    for r in rows
                    if max(r["Jacobian + QP ms"], r["slowest run ms"]) > 100
                )
                + "."
            )
            if any(max(r["Jacobian + QP ms"], r["slowest run ms"]) > 100 for r in rows)
            else "Met by every run."
        ),
    ]


def time_fusion(cfg: Config, chunk: int = 100_000, repeats: int = 3) -> dict[str, float]:
    """The height-grid update (4.15) alone: ``chunk`` random measurements over the default hall's grid."""
    from ddtp.drone.fusion import HeightGrid

    m = cfg.drone.map
    grid = HeightGrid.over(
        (0.0, 30.0, 0.0, 32.0),
        m.spacing_m,
        mu0_m=m.prior_mean_m,
        sigma0_m=m.prior_sigma_m,
        lengthscale_m=m.lengthscale_m,
        sigma_t=0.2,
        cutoff=m.cutoff,
    )
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(0, 30, chunk), rng.uniform(0, 32, chunk), rng.normal(0.3, 0.2, chunk)])
    var = rng.uniform(1e-4, 1e-3, chunk)
    best = np.inf
    pairs = 0
    for _ in range(repeats):
        t0 = time.perf_counter()
        pairs = grid.update(pts, var)
        best = min(best, time.perf_counter() - t0)
    return {
        "measurements": chunk,
        "grid_points": len(grid.mu),
        "pairs_per_measurement": pairs / chunk,
        "measurements_per_s": chunk / best,
        "s": best,
    }


def _drone_section(cfg: Config, mdir: Any) -> list[str]:
    """Fusion throughput (timed here and inside the flights) and the time of one whole flight."""
    fus = time_fusion(cfg)
    rows = []
    for scene, p in ((sc, p) for sc in cfg.drone.scenes for p in PLANNERS):
        path = mdir / metrics_name("drone_flight", scene, p)
        if not path.is_file():
            continue
        m = read_json(path)
        ps = m["per_seed"]
        med = {
            k: float(np.median([q["timings_s"].get(k, 0.0) for q in ps]))
            for k in ("wall", "plan", "fly", "scan", "fuse", "gp", "calibrated")
        }
        rows.append(
            {
                "scene": scene,
                "planner": p,
                "flights": len(ps),
                "steps": m["steps"],
                "flown s": float(np.median([q["flight_s"] for q in ps])),
                "LiDAR returns": float(np.median([q["samples"] for q in ps])),
                "whole flight s": med["wall"] - med["calibrated"],
                "plan s": med["plan"],
                "twin s": med["fly"],
                "ray cast s": med["scan"],
                "fusion s": med["fuse"],
                "GP + volume s": med["gp"],
                "calibrated estimate s": med["calibrated"],
                "fusion returns per s": m["fusion_measurements_per_s"],
            }
        )
    lines = [
        "",
        "## Chapter 4: fusion and flights (drone_flight)",
        "",
        f"Timed here: the height-grid update (4.15) of {fus['measurements']} random measurements at once over a "
        f"{fus['grid_points']}-point grid ({cfg.drone.map.spacing_m:g} m, cut-off {cfg.drone.map.cutoff:g} l, "
        f"{fus['pairs_per_measurement']:.0f} grid points per measurement): **{fus['measurements_per_s']:.0f} measurements per s** "
        f"(best of 3, {fus['s']:.2f} s).",
    ]
    if rows:
        lines += [
            "",
            "As timed inside the `drone_flight` stages (median over the seeds; two flights run at once, one per core): "
            "*whole flight*: plan, fly the twin at "
            f"{cfg.drone.flight.rate_hz:g} Hz, cast and fuse every LiDAR return, GP prediction and volume after every step "
            "(the thesis's loop); *calibrated estimate*: `ddtp.drone.volume`'s, once at the end, beside it.",
            "",
            markdown_table(rows, list(rows[0].keys()), digits=1),
        ]
    return lines


def _timing_section(mdir: Any) -> list[str]:
    """The whole DAG's stage times as ``make timing`` (and ``make timing-smoke``) last wrote them (they
    rewrite their section after the run; the files are not dependencies, so that timing the DAG does
    not rerun this stage)."""
    lines: list[str] = []
    for profile in ("default", "smoke"):
        path = mdir / timing_file(profile)
        if path.is_file():
            lines += ["", *timing_section(read_json(path))]
    return lines
