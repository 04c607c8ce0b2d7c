"""The measurements of ``reports/benchmarks.md`` and its tables' rows.

Timed here (each function times one thing and returns what it measured beside the sizes it was given):

- :func:`time_twin`: the stage twin's speed, trajectory-seconds simulated per wall-second, per batch size;
- :func:`time_stage1`: one stage-1 solve (2.8) per number of points N;
- :func:`time_fusion`: the height-grid update (4.15) alone.

Tabulated from the metrics the other stages wrote (their own timings): ANN training beside its matmul
roofline (:func:`training_rows`), the two-stage optimisation per shape (:func:`optimisation_rows`),
stage 2 against IPOPT (:func:`stage2_rows`), the OB-ILC iteration (:func:`ilc_rows`,
:func:`ilc_misses`) and the drone's flights (:func:`flight_rows`), all read by :func:`tabulated`.  The
whole DAG's stage times are :mod:`ddtp.timing`'s.
"""

from __future__ import annotations

import dataclasses
import os
import platform
import time
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ddtp.config.schema import OptimConfig, PlantConfig
from ddtp.errors import ArgumentError
from ddtp.geometry.contour import Contour
from ddtp.io import read_json
from ddtp.names import AXES
from ddtp.optim.stage1 import solve_stage1
from ddtp.optim.two_stage import stage1_problem
from ddtp.plant import StageTwin
from ddtp.sysid import LTIModel
from ddtp.timing import timing_sections

if TYPE_CHECKING:  # the drone's modules load only when the fusion is timed
    from ddtp.drone.fusion import MapSettings

Row = dict[str, Any]
ILC_TIMED = ("sim_models", "sim_inits", "sim_stepsize", "twin_inits")  # the campaigns at N = 314
ILC_TARGET_MS = 100.0  # Jacobian + QP per OB-ILC iteration, N = 314 on 2 cores
FLIGHT_TIMINGS = ("wall", "plan", "fly", "scan", "fuse", "gp", "calibrated")  # drone_flight's timings_s keys
FUSION_AREA_M = (0.0, 30.0, 0.0, 32.0)  # the default hall's grid: x_min, x_max, y_min, y_max


def machine() -> str:
    """This machine in one line: processor, logical CPUs, torch and its thread count."""
    import torch

    return (
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} logical CPUs, torch {torch.__version__} "
        f"({torch.get_num_threads()} threads)"
    )


def time_twin(
    plant: PlantConfig, pool: Sequence[NDArray[np.float64]], batch_sizes: Sequence[int], seed: int
) -> list[Row]:
    """Trajectory-seconds simulated per wall-second of the stage twin, one row per batch size.

    Parameters
    ----------
    plant
        The twin's settings (its input and control rates among them).
    pool
        Input trajectories r, each (n_k, 2) in metres at ``plant.input_rate_hz``, reused cyclically
        to fill a batch larger than the pool.
    batch_sizes
        The batch sizes b timed, one run each of b trajectories in one call.
    seed
        Seed of the twin's noise, the same for every batch.
    """
    if not pool:
        raise ArgumentError("pool", "holds no input trajectory to time the twin on")
    rate = plant.input_rate_hz
    twin = StageTwin(plant)
    rows = []
    for b in batch_sizes:
        batch = [pool[k % len(pool)] for k in range(b)]
        n = sum(len(r) for r in batch) / b
        rng = np.random.default_rng(seed)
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


def time_stage1(
    contour: Contour, lti: LTIModel, optim: OptimConfig, plant: PlantConfig, a_max_m_s2: float, points: Sequence[int]
) -> list[Row]:
    """One stage-1 solve (2.8) of ``contour`` at ``a_max_m_s2`` per N of ``points``: the time law's
    duration T, IPOPT's iterations and time, and the total wall time (building the problem included)."""
    oc = dataclasses.replace(optim, a_max_m_s2=a_max_m_s2)
    rows = []
    for n in points:
        t0 = time.perf_counter()
        res = solve_stage1(stage1_problem(contour, lti, oc, plant, n_points=n))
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


def time_fusion(grid_map: MapSettings, chunk: int = 100_000, repeats: int = 3) -> dict[str, float]:
    """The height-grid update (4.15) alone: ``chunk`` random measurements (seeded) at once over the
    default hall's grid at the map's spacing, the best of ``repeats`` runs."""
    from ddtp.drone.fusion import HeightGrid

    m = grid_map
    grid = HeightGrid.over(
        FUSION_AREA_M,
        m.spacing_m,
        mu0_m=m.prior_mean_m,
        sigma0_m=m.prior_sigma_m,
        lengthscale_m=m.lengthscale_m,
        sigma_t=0.2,
        cutoff=m.cutoff,
    )
    x0, x1, y0, y1 = FUSION_AREA_M
    rng = np.random.default_rng(0)
    pts = np.column_stack([rng.uniform(x0, x1, chunk), rng.uniform(y0, y1, chunk), rng.normal(0.3, 0.2, chunk)])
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


def training_rows(train: Mapping[str, Any]) -> list[Row]:
    """ANN training per axis (a ``train_<name>.json``) beside the matmul roofline.  Both axes' networks
    have the same products: the roofline is the better of the two measurements (each worker measured
    it while the other did whatever it did then; the two logical CPUs may share a core)."""
    roof = max(train[ax]["roofline_samples_per_s"] for ax in AXES)
    return [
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
        for ax in AXES
    ]


def optimisation_rows(results: Mapping[float, Mapping[str, Any]]) -> list[Row]:
    """Stage-1 and stage-2 time per shape: ``results`` maps each a_max to its ``ch2_results`` metrics."""
    rows = []
    for a, m in results.items():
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
    return rows


def stage2_rows(bench: Mapping[str, Any], tolerance_pct: float) -> list[Row]:
    """The stage-2 benchmark's rows (``bench_stage2``'s metrics), ``tolerance_pct`` naming its
    time-to-best column."""
    return [
        {
            "shape": r["shape"],
            "axis": r["axis"],
            "solver": r["solver"],
            "objective µm²": r["objective"],
            "gap to best %": r["gap_pct"],
            "status": r["status"],
            "wall s": r["wall_s"],
            f"time to within {tolerance_pct:g} % of best, s": r["time_to_best_s"],
            "vs ours": r["time_vs_reference"],
        }
        for r in bench["rows"]
    ]


def ilc_rows(campaigns: Mapping[str, Mapping[str, Any]]) -> list[Row]:
    """Time per OB-ILC iteration per campaign and gradient model (``campaigns``: name -> its
    ``ilc_<name>.json``): the median over the runs of each run's median (Jacobian, QP, both) and the
    slowest run's median; *trial* is the rest of the wall time per iteration.  Runs without a timed
    step are left out; a group with none has no row."""
    groups: dict[tuple[str, str], list[Mapping[str, Any]]] = {}
    for name, m in campaigns.items():
        for r in m["runs"].values():
            if r["step_s_median"] is not None:
                groups.setdefault((name, r["gradient"]), []).append(r)
    rows = []
    for (name, grad), runs in groups.items():
        m = campaigns[name]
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
    return rows


def ilc_misses(rows: Sequence[Row], target_ms: float = ILC_TARGET_MS) -> list[Row]:
    """The rows of :func:`ilc_rows` whose median or slowest run takes longer than ``target_ms``."""
    return [r for r in rows if max(r["Jacobian + QP ms"], r["slowest run ms"]) > target_ms]


def flight_rows(flights: Mapping[tuple[str, str], Mapping[str, Any]]) -> list[Row]:
    """One whole flight's time, split, per scene and planner (``flights``: (scene, planner) -> its
    ``drone_flight`` metrics): medians over the seeds; *whole flight* leaves the calibrated estimate out."""
    rows = []
    for (scene, planner), m in flights.items():
        ps = m["per_seed"]
        med = {k: float(np.median([q["timings_s"].get(k, 0.0) for q in ps])) for k in FLIGHT_TIMINGS}
        rows.append(
            {
                "scene": scene,
                "planner": planner,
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
    return rows


def tabulated(
    metrics_dir: str | Path,
    table_a_max: Sequence[float],
    stage2_report: str,
    tolerance: float,
    scenes: Sequence[str],
) -> dict[str, Any]:
    """The report's parts tabulated from what the other stages wrote in ``metrics_dir``: the
    optimisation per shape at each a_max of ``table_a_max`` (``ch2_results``), the stage-2 benchmark
    (``<stage2_report>.json``, with its time-to-best column named by ``tolerance``, relative), the
    OB-ILC iteration of the :data:`ILC_TIMED` campaigns, the flights of ``scenes`` with each planner,
    and the whole DAG's timing sections; a campaign, flight or timing file not written is left out."""
    from ddtp.drone.store import PLANNERS, metrics_name
    from ddtp.optim.scores import load_metrics

    mdir = Path(metrics_dir)
    results = load_metrics(mdir, table_a_max)
    stage2 = read_json(mdir / f"{stage2_report}.json")
    campaigns = {n: read_json(mdir / f"ilc_{n}.json") for n in ILC_TIMED if (mdir / f"ilc_{n}.json").is_file()}
    ilc = ilc_rows(campaigns)
    flights = {
        (scene, p): read_json(mdir / metrics_name("drone_flight", scene, p))
        for scene in scenes
        for p in PLANNERS
        if (mdir / metrics_name("drone_flight", scene, p)).is_file()
    }
    return {
        "optimisation_rows": optimisation_rows(results),
        "stage2": stage2,
        "tolerance_pct": 100 * tolerance,
        "stage2_rows": stage2_rows(stage2, 100 * tolerance),
        "ilc_rows": ilc,
        "ilc_misses": ilc_misses(ilc),
        "ilc_target_ms": ILC_TARGET_MS,
        "flight_rows": flight_rows(flights),
        "timing_sections": timing_sections(mdir),
    }


def summary(
    twin: Sequence[Row],
    stage1: Sequence[Row],
    experiments: Mapping[str, Any],
    sysid: Mapping[str, Any],
    train: Mapping[str, Any],
) -> dict[str, Any]:
    """The stage's metrics: the twin's and stage 1's rows timed here, the twin's speed as the
    ``experiments`` stage measured it, the N4SID fit time (s, ``sysid``) and per axis the training's
    samples per second, epoch time (s) and share of the roofline (percent, :func:`training_rows`)."""
    return {
        "twin": list(twin),
        "twin_speed_experiments": experiments["twin_speed_traj_s_per_s"],
        "n4sid_s": sysid["n4sid_s"],
        "train_samples_per_s": {ax: train[ax]["samples_per_s"] for ax in AXES},
        "train_epoch_s": {ax: train[ax]["epoch_s"] for ax in AXES},
        "train_roofline_pct": {r["axis"]: r["% of the roofline (best of both)"] for r in training_rows(train)},
        "stage1": list(stage1),
    }


def run_metrics(metrics: Mapping[str, Any]) -> dict[str, float]:
    """What the stage's run logs of :func:`summary`: the twin's speed per batch size
    (``twin_traj_s_per_s_batch<b>``), ``n4sid_s`` and ``train_samples_per_s_x``."""
    out = {f"twin_traj_s_per_s_batch{r['batch size']}": r["trajectory-s per s"] for r in metrics["twin"]}
    return {**out, "n4sid_s": metrics["n4sid_s"], "train_samples_per_s_x": metrics["train_samples_per_s"]["x"]}
