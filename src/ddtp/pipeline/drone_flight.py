"""Stage ``drone_flight``: the volume-estimation flights of Sec. 4.6 with one planner
(``drone.planner``: ``square_wave``, ``greedy`` (4.16) or ``receding_horizon``), once per seed.

Every planner flies the same budget: ``drone.budget.steps`` steps of length R = (square wave's
length) / steps from ``drone.start_xy``, at the altitude and yaw of ``drone.localisation``.  A seed
draws the vision, IMU and LiDAR noise.  Each flight's returns give two estimates: the thesis's
(4.13)-(4.15) and the calibrated one of :mod:`ddtp.drone.volume`.  Each flight is an MLflow child run
with the volume estimate and its sigma logged per step.  Writes ``<drone_dir>/<scene>/flight_<planner>.npz``
(per seed: waypoints, path, volume and sigma per step; the first seed's GP maps at the snapshot steps) and
``<metrics_dir>/drone_flight_<scene>_<planner>.json``.
"""

from __future__ import annotations

import json
import time
from typing import Any

import numpy as np

from ddtp.cli import StageContext, config_keys
from ddtp.config.schema import Config, DroneConfig
from ddtp.drone.flight import FlightTwin, segment_duration
from ddtp.drone.gp import SparseGP
from ddtp.drone.mission import MissionResult, check_against_truth, fly, score, summarise
from ddtp.drone.planning import FreeSpace, Greedy, RecedingHorizon, ScanPredictor, SquareWave
from ddtp.drone.terrain import Terrain
from ddtp.errors import ConfigError
from ddtp.io import write_json, write_npz
from ddtp.parallel import call, process_map
from ddtp.pipeline.drone_common import (
    FREE_FILE,
    TERRAIN_FILE,
    flight_file,
    free_from,
    load_npz,
    metrics_name,
    scene_dir,
    terrain_from,
)
from ddtp.tracking import stage_run

CHILD_METRICS = ("rel_error_pct", "sigma_over_mu_pct", "cal_rel_error_pct", "cal_sigma_over_mu_pct")


def square_wave(dc: DroneConfig) -> SquareWave:
    sw = dc.planners.square_wave
    if len(sw.rect) != 4:
        raise ConfigError("drone.planners.square_wave.rect", f"needs [x0, x1, y0, y1], got {list(sw.rect)}")
    return SquareWave(tuple(sw.rect), sw.legs, dc.budget.steps, start=tuple(dc.start_xy))  # type: ignore[arg-type]


def make_planner(dc: DroneConfig, name: str, grid: Any, free: FreeSpace, sigma_t: float) -> Any:
    p = "drone.planners"
    with config_keys(
        rect=f"{p}.square_wave.rect",
        legs=f"{p}.square_wave.legs",
        steps="drone.budget.steps",
        free="drone.localisation.altitude_m",
        horizon=f"{p}.receding_horizon.horizon",
        beam=f"{p}.receding_horizon.beam",
    ):
        return _planner(dc, name, grid, free, sigma_t)


def _planner(dc: DroneConfig, name: str, grid: Any, free: FreeSpace, sigma_t: float) -> Any:
    sw = square_wave(dc)
    if name == "square_wave":
        sw.check(free)
        return sw
    seg = segment_duration(sw.step_m, dc.flight.v_max_m_s, dc.flight.a_max_m_s2)
    pc = dc.planners.predictor
    pred = ScanPredictor(
        grid, dc.lidar, free, dc.map.prior_mean_m, sigma_t, seg, positions=pc.positions, beams=pc.beams
    )
    if name == "greedy":
        return Greedy(pred, sw.step_m, dc.planners.greedy.headings)
    rh = dc.planners.receding_horizon
    return RecedingHorizon(pred, sw.step_m, rh.headings, rh.horizon or 1, rh.beam or 1)


def one_flight(
    dc: DroneConfig,
    name: str,
    terrain: Terrain,
    free: FreeSpace,
    gp: SparseGP,
    sigma_t: float,
    feats: np.ndarray,
    seed: int,
    snapshots: tuple[int, ...],
) -> MissionResult:
    grid = dc.map.grid(terrain.extent_m, sigma_t)
    planner = make_planner(dc, name, grid, free, sigma_t)
    twin = FlightTwin(
        dc.camera, feats, np.random.default_rng([seed, 0]), settings=dc.flight, yaw=dc.localisation.yaw_rad
    )
    t0 = time.perf_counter()
    res = fly(
        planner,
        twin,
        dc.lidar,
        terrain,
        grid,
        gp,
        free,
        np.asarray(dc.start_xy, dtype=float),
        dc.budget.steps,
        sigma_t,
        np.random.default_rng([seed, 1]),
        snapshot_steps=snapshots,
        volume=dc.volume,
    )
    res.timings_s["wall"] = time.perf_counter() - t0
    res.timings_s["fused"] = float(grid.fused)
    check_against_truth(res, terrain, grid, dc.map.prior_sigma_m)
    return res


def run(cfg: Config, ctx: StageContext) -> dict[str, Any]:
    dc = cfg.drone
    name = dc.planner
    if dc.budget.steps < 1:
        raise ConfigError("drone.budget.steps", f"the planner budget must be at least one step, got {dc.budget.steps}")
    if not dc.seeds:
        raise ConfigError("drone.seeds", "no seed: at least one flight is needed")
    sdir = scene_dir(cfg.paths.drone_dir, dc.scene)
    tz = load_npz(ctx.inp(sdir) / TERRAIN_FILE, "drone_terrain")
    fz = load_npz(ctx.inp(sdir) / FREE_FILE, "drone_localisation")
    terrain, sigma_t, v_true = terrain_from(tz), float(tz["sigma_t"]), float(tz["volume_m3"])
    free = free_from(fz, dc)
    start = np.asarray(dc.start_xy, dtype=float)
    if not free.free(start)[0]:
        raise ConfigError("drone.start_xy", f"start ({start[0]:.2f}, {start[1]:.2f}) m lies outside C_free")
    grid0 = dc.map.grid(terrain.extent_m, sigma_t)
    make_planner(dc, name, grid0, free, sigma_t)  # a bad planner config fails here, before any flight
    gp = dc.map.gp(grid0)
    snaps = tuple(s for s in dc.budget.snapshot_steps if 0 <= s <= dc.budget.steps)
    t0 = time.perf_counter()
    # the seeds' flights side by side over `workers` processes (ddtp.parallel; 0: one per core)
    results: list[MissionResult] = process_map(
        call,
        [
            (one_flight, (dc, name, terrain, free, gp, sigma_t, fz["features"], s, snaps if i == 0 else ()))
            for i, s in enumerate(dc.seeds)
        ],
        cfg.workers,
    )
    wall = time.perf_counter() - t0
    arrays: dict[str, np.ndarray] = {}
    per_seed = []
    with stage_run(cfg, ctx, {"scene": dc.scene, "planner": name}) as log:
        for seed, r in zip(dc.seeds, results):
            rec = {"seed": seed, **score(r, v_true), **r.checks, "timings_s": r.timings_s}
            per_seed.append(rec)
            for key, val in (
                ("waypoints", r.waypoints),
                ("path_xy", r.path_xy),
                ("volume_m3", r.volume_m3),
                ("volume_sd_m3", r.volume_sd_m3),
                ("samples", r.samples),
            ):
                arrays[f"seed{seed}/{key}"] = val
            for step, maps in r.snapshots.items():
                arrays[f"snapshot{step}/mean"], arrays[f"snapshot{step}/sd"] = maps["mean"], maps["sd"]
            with log.child(
                f"{dc.scene}/{name}/seed{seed}", {"scene": dc.scene, "planner": name, "seed": seed}
            ) as child:
                for k, (vk, sk) in enumerate(zip(r.volume_m3, r.volume_sd_m3)):
                    child.metrics({"volume_m3": float(vk), "sigma_v_m3": float(sk)}, step=k)
                child.metrics({k: float(rec[k]) for k in CHILD_METRICS})
            print(
                f"{dc.scene} {name} seed {seed}: V = {rec['volume_m3']:.2f} m^3 (true {v_true:.2f}), error {rec['rel_error_pct']:+.2f} %, "
                f"sigma/mu {rec['sigma_over_mu_pct']:.3f} % (with covariances {rec['sigma_full_over_mu_pct']:.3f} %); "
                f"calibrated: error {rec['cal_rel_error_pct']:+.2f} %, sigma/mu {rec['cal_sigma_over_mu_pct']:.3f} %, "
                f"{rec['samples']} returns, {r.flight_s:.0f} s flown, {r.timings_s['wall']:.1f} s wall"
            )
        fuse_s = sum(p["timings_s"]["fuse"] for p in per_seed)
        metrics = {
            "scene": dc.scene,
            "planner": name,
            "true_volume_m3": v_true,
            "seeds": list(dc.seeds),
            "steps": dc.budget.steps,
            "step_m": square_wave(dc).step_m,
            **summarise(per_seed),
            "fusion_measurements_per_s": float(sum(p["timings_s"]["fused"] for p in per_seed) / fuse_s)
            if fuse_s
            else None,
            "flight_wall_s_median": float(np.median([p["timings_s"]["wall"] for p in per_seed])),
            "stage_wall_s": wall,
            "per_seed": per_seed,
        }
        arrays["summary_json"] = np.array(json.dumps(metrics))
        write_npz(ctx.out(sdir) / flight_file(name), **arrays)
        mpath = ctx.out(cfg.paths.metrics_dir) / metrics_name("drone_flight", dc.scene, name)
        write_json(mpath, {k: v for k, v in metrics.items()})
        log.metrics({k: v for k, v in metrics.items() if k.endswith(("_mean", "coverage_2sigma"))})
        log.artifact(mpath)
    return metrics
