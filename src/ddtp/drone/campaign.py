"""The volume-estimation flights of Sec. 4.6 as a scene sets them up: the planner its settings name, one
seeded flight scored against the truth, a planner's flights over every seed and their summary, and the
random halls over which sigma^V's calibration is tested.

Every planner flies the same budget: ``budget.steps`` steps of length R = (square wave's length) / steps
from ``start_xy``, at the altitude and yaw of C_free.  A seed draws the vision, IMU and LiDAR noise
(streams ``[seed, 0]`` for the twin, ``[seed, 1]`` for the LiDAR).  Each flight's returns give two
estimates: the thesis's (4.13)-(4.15) and the calibrated one of :mod:`ddtp.drone.volume`.

The settings come as one object, the drone's settings group (``drone``: its ``camera``, ``flight``,
``lidar``, ``map``, ``volume``, ``planners``, ``budget``, ``start_xy``, ``seeds``, ``localisation.yaw_rad``):
errors name the argument (:class:`~ddtp.errors.ArgumentError`), :data:`SETTINGS_PATHS` the field of the
settings it came from, and the stage maps it to its key.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from ddtp.drone.flight import FlightTwin, segment_duration
from ddtp.drone.fusion import HeightGrid
from ddtp.drone.gp import SparseGP
from ddtp.drone.mission import MissionResult, check_against_truth, fly, score, summarise
from ddtp.drone.planning import FreeSpace, Greedy, RecedingHorizon, ScanPredictor, SquareWave, check_start
from ddtp.drone.store import PLANNERS
from ddtp.drone.terrain import RandomPiles, SandHall, Terrain, random_piles
from ddtp.errors import ArgumentError
from ddtp.parallel import call, process_map

if TYPE_CHECKING:
    from ddtp.config.schema import DroneConfig

FloatArray = NDArray[np.float64]
Planner = SquareWave | Greedy | RecedingHorizon
SETTINGS_PATHS = {  # the arguments flight_tasks' errors name -> the field of the drone's settings each came from
    "planner": "planner",
    "rect": "planners.square_wave.rect",
    "legs": "planners.square_wave.legs",
    "steps": "budget.steps",
    "seeds": "seeds",
    "start_xy": "start_xy",
    "free": "localisation.altitude_m",  # the altitude within the LiDAR's d_min of the nominal surface
    "horizon": "planners.receding_horizon.horizon",
    "beam": "planners.receding_horizon.beam",
}


def square_wave(dc: DroneConfig) -> SquareWave:
    """The lawnmower over ``planners.square_wave.rect`` from ``start_xy``: every planner's budget (its
    step R is the square wave's length over ``budget.steps``)."""
    sw = dc.planners.square_wave
    if len(sw.rect) != 4:
        raise ArgumentError("rect", f"needs [x0, x1, y0, y1], got {list(sw.rect)}")
    return SquareWave(tuple(sw.rect), sw.legs, dc.budget.steps, start=tuple(dc.start_xy))  # type: ignore[arg-type]


def make_planner(dc: DroneConfig, name: str, grid: HeightGrid, free: FreeSpace, sigma_t: float) -> Planner:
    """The planner ``name`` (one of :data:`~ddtp.drone.store.PLANNERS`) with its settings
    ``planners.<name>``, on the step R of :func:`square_wave`; the greedy and receding-horizon planners
    predict a segment's scan (:class:`~ddtp.drone.planning.ScanPredictor`, ``planners.predictor``) over
    ``grid`` from the flat nominal surface ``map.prior_mean_m``, for a rest-to-rest segment's duration.
    The square wave is checked against C_free (``rect``); an altitude within the LiDAR's d_min of the
    nominal surface is refused (``free``)."""
    if name not in PLANNERS:
        raise ArgumentError("planner", f"unknown planner {name!r}: one of {', '.join(PLANNERS)}")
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
    # unset: one step, one branch (greedy); a 0 is passed on and refused by RecedingHorizon, never read as 1
    horizon, beam = (1 if v is None else v for v in (rh.horizon, rh.beam))
    return RecedingHorizon(pred, sw.step_m, rh.headings, horizon, beam)


def one_flight(
    dc: DroneConfig,
    name: str,
    terrain: Terrain,
    free: FreeSpace,
    gp: SparseGP,
    sigma_t: float,
    feats: FloatArray,
    seed: int,
    snapshots: tuple[int, ...],
) -> MissionResult:
    """One flight of planner ``name`` over ``terrain`` with the noise of ``seed`` (GP maps kept at the
    steps ``snapshots``), its wall and fusion counts in ``timings_s`` and its map checked against the
    truth (:func:`~ddtp.drone.mission.check_against_truth`)."""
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


def flight_tasks(
    dc: DroneConfig, terrain: Terrain, free: FreeSpace, sigma_t: float, feats: FloatArray
) -> list[tuple[Any, tuple]]:
    """Planner ``dc.planner``'s flights over ``terrain``, one per seed of ``dc.seeds``, as tasks for
    :func:`ddtp.parallel.process_map` (``(call, tasks, workers)``: the seeds side by side; each gives its
    :func:`one_flight`); the first seed keeps the GP maps at ``budget.snapshot_steps``, and all share one GP.
    A bad budget (``steps``), no seed (``seeds``), a start outside C_free (``start_xy``) or a planner its
    settings cannot build fails here, before any flight."""
    name = dc.planner
    if dc.budget.steps < 1:
        raise ArgumentError("steps", f"the planner budget must be at least one step, got {dc.budget.steps}")
    if not dc.seeds:
        raise ArgumentError("seeds", "no seed: at least one flight is needed")
    check_start(free, dc.start_xy)
    grid0 = dc.map.grid(terrain.extent_m, sigma_t)
    make_planner(dc, name, grid0, free, sigma_t)
    gp = dc.map.gp(grid0)
    snaps = tuple(s for s in dc.budget.snapshot_steps if 0 <= s <= dc.budget.steps)
    return [
        (one_flight, (dc, name, terrain, free, gp, sigma_t, feats, s, snaps if i == 0 else ()))
        for i, s in enumerate(dc.seeds)
    ]


def seed_record(seed: int, result: MissionResult, true_volume_m3: float) -> dict[str, Any]:
    """One flight's record: its seed, :func:`~ddtp.drone.mission.score` against V, its checks against the
    truth and its timings."""
    return {"seed": seed, **score(result, true_volume_m3), **result.checks, "timings_s": result.timings_s}


def flights_summary(
    dc: DroneConfig, per_seed: list[dict[str, Any]], true_volume_m3: float, stage_wall_s: float
) -> dict[str, Any]:
    """A planner's flights over a scene (:func:`seed_record` each): the budget, the summary over the seeds
    (:func:`~ddtp.drone.mission.summarise`), the fusion rate (measurements per second of fusing), the
    median flight's wall time, and the records themselves."""
    fuse_s = sum(p["timings_s"]["fuse"] for p in per_seed)
    return {
        "scene": dc.scene,
        "planner": dc.planner,
        "true_volume_m3": true_volume_m3,
        "seeds": list(dc.seeds),
        "steps": dc.budget.steps,
        "step_m": square_wave(dc).step_m,
        **summarise(per_seed),
        "fusion_measurements_per_s": float(sum(p["timings_s"]["fused"] for p in per_seed) / fuse_s) if fuse_s else None,
        "flight_wall_s_median": float(np.median([p["timings_s"]["wall"] for p in per_seed])),
        "stage_wall_s": stage_wall_s,
        "per_seed": per_seed,
    }


def fly_seeds(
    dc: DroneConfig,
    terrain: Terrain,
    free: FreeSpace,
    sigma_t: float,
    feats: FloatArray,
    true_volume_m3: float,
    workers: int = 0,
) -> tuple[list[MissionResult], dict[str, Any]]:
    """Planner ``dc.planner``'s flights over ``terrain`` (:func:`flight_tasks`: refused before any flight
    where they cannot be flown), side by side over ``workers`` processes (0: one per core), and their
    :func:`flights_summary` against the true volume ``true_volume_m3`` (each seed's :func:`seed_record` in
    its ``per_seed``; ``stage_wall_s``: the flights' wall time)."""
    tasks = flight_tasks(dc, terrain, free, sigma_t, feats)
    t0 = time.perf_counter()
    results: list[MissionResult] = process_map(call, tasks, workers)
    wall = time.perf_counter() - t0
    per_seed = [seed_record(s, r, true_volume_m3) for s, r in zip(dc.seeds, results)]
    return results, flights_summary(dc, per_seed, true_volume_m3, wall)


def random_halls(hall: SandHall, piles: RandomPiles, halls: int, seed: int) -> list[SandHall]:
    """``halls`` random warehouse layouts (:func:`~ddtp.drone.terrain.random_piles`, from the generator of
    ``seed``) in ``hall``'s extent, grain and roughness; hall k's roughness is drawn from ``seed + k``."""
    rng = np.random.default_rng(seed)
    return [
        replace(hall, piles=random_piles(piles, tuple(hall.extent_m), rng), seed=seed + k)  # type: ignore[arg-type]
        for k in range(halls)
    ]


def hall_flight(
    dc: DroneConfig, planner: str, hall: SandHall, free: FreeSpace, feats: FloatArray, seed: int
) -> dict[str, Any]:
    """One planner's flight over one random hall, scored against its true volume."""
    terrain = hall.terrain()
    sigma_t, v_true = terrain.slope_sigma(), terrain.volume_m3()
    gp = dc.map.gp(dc.map.grid(terrain.extent_m, sigma_t))
    r = one_flight(dc, planner, terrain, free, gp, sigma_t, feats, seed, ())
    return {
        "planner": planner,
        "seed": seed,
        "true_volume_m3": v_true,
        "sigma_t": sigma_t,
        **score(r, v_true),
        **r.checks,
    }


def fly_halls(
    dc: DroneConfig, halls: list[SandHall], planners: list[str], free: FreeSpace, feats: FloatArray, workers: int = 0
) -> list[dict[str, Any]]:
    """Every planner of ``planners`` once over every hall (the hall's index the flight's seed), in hall
    order, side by side over ``workers`` processes: each flight's :func:`hall_flight` record with its
    ``hall`` and its number of ``piles``."""
    tasks = [(hall_flight, (dc, p, h, free, feats, k)) for k, h in enumerate(halls) for p in planners]
    flights: list[dict[str, Any]] = process_map(call, tasks, workers)
    for f, (_, (_, _, h, _, _, k)) in zip(flights, tasks):
        f["hall"], f["piles"] = k, len(h.piles)
    return flights
