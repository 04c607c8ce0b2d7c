"""One volume-estimation flight (Sec. 4.6): plan a waypoint, fly the segment with the twin, cast the
LiDAR from the true poses and map the returns with the estimated ones, fuse them into the height
grid (4.15), predict the surface with the GP (4.13) and the volume (4.14); repeat for the budget.

The LiDAR samples of a segment take the pose of the control step they fall in (100 Hz: the drone
moves at most 1.5 cm within one); they are cast and fused in chunks (``chunk`` samples at a time).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ddtp.drone.flight import FlightTwin, Track
from ddtp.drone.fusion import HeightGrid
from ddtp.drone.gp import SparseGP
from ddtp.drone.lidar import Lidar, scan
from ddtp.drone.planning import FreeSpace, check_start
from ddtp.drone.terrain import Terrain
from ddtp.drone.volume import ReturnBins, VolumeEstimate, VolumeSettings, calibrated_volume
from ddtp.errors import ArgumentError

FloatArray = NDArray[np.float64]


@dataclass
class MissionResult:
    """The flight's waypoints, its true path (decimated), and the volume after every step."""

    planner: str
    waypoints: FloatArray  # (steps + 1, 2)
    path_xy: FloatArray  # true positions, 10 Hz
    volume_m3: FloatArray  # (steps + 1,) GP mean (4.14b); index 0: the prior
    volume_sd_m3: FloatArray  # (steps + 1,) sqrt (4.14c)
    samples: FloatArray  # (steps + 1,) LiDAR returns fused so far
    snapshots: dict[int, dict[str, FloatArray]] = field(default_factory=dict)  # step -> GP mean, sd
    final_mean_m: FloatArray | None = None  # GP mean at the end (grid shape)
    volume_sd_full_m3: float = float("nan")  # with the GP's covariances
    flight_s: float = 0.0
    path_length_m: float = 0.0
    timings_s: dict[str, float] = field(default_factory=dict)
    checks: dict[str, float] = field(default_factory=dict)  # filled by the caller (e.g. errors against the truth)
    calibrated: VolumeEstimate | None = None  # ddtp.drone.volume's estimate at the end (if asked for)


def fly(
    planner: object,
    twin: FlightTwin,
    lidar: Lidar,
    terrain: Terrain,
    grid: HeightGrid,
    gp: SparseGP,
    free: FreeSpace,
    start_xy: FloatArray,
    steps: int,
    sigma_t: float,
    rng: np.random.Generator,
    snapshot_steps: tuple[int, ...] = (),
    chunk: int = 60_000,
    volume: VolumeSettings | None = None,
) -> MissionResult:
    """Fly ``steps`` segments chosen by ``planner`` (``next(k, here, precision)``) from ``start_xy``;
    with ``volume``, also the calibrated estimate of :mod:`ddtp.drone.volume` from the same returns."""
    if steps < 1:
        raise ArgumentError("steps", f"the planner budget must be at least one step, got {steps}")
    check_start(free, start_xy)
    start = np.asarray(start_xy, dtype=float)
    planner.steps = steps  # the receding horizon looks no further than the budget
    twin.reset(np.array([start[0], start[1], free.z]))
    wps, vols, sds, counts, paths = [start], [], [], [0.0], []
    tic = {"plan": 0.0, "fly": 0.0, "scan": 0.0, "fuse": 0.0, "gp": 0.0}

    def record(k: int) -> None:
        t0 = time.perf_counter()
        pred = gp.predict(grid.mu, grid.var)
        tic["gp"] += time.perf_counter() - t0
        vols.append(pred.volume_m3)
        sds.append(pred.volume_sd_m3)
        result.final_mean_m = pred.mean_m.reshape(grid.shape)
        if k in snapshot_steps:
            result.snapshots[k] = {
                "mean": pred.mean_m.reshape(grid.shape),
                "sd": np.sqrt(pred.var_m2).reshape(grid.shape),
            }

    result = MissionResult(
        getattr(planner, "name", type(planner).__name__),
        np.zeros((0, 2)),
        np.zeros((0, 2)),
        np.zeros(0),
        np.zeros(0),
        np.zeros(0),
    )
    record(0)
    t_lidar = 0.0
    bins, tracks, rows = ReturnBins(grid.x_m, grid.y_m), [], 0
    for k in range(steps):
        here = wps[-1]
        t0 = time.perf_counter()
        nxt = np.asarray(planner.next(k, here, 1.0 / grid.var), dtype=float)
        t1 = time.perf_counter()
        track: Track = twin.fly_segment(np.array([nxt[0], nxt[1], free.z]))
        t2 = time.perf_counter()
        dt = track.t_s[1] - track.t_s[0] if len(track.t_s) > 1 else 1.0 / twin.settings.rate_hz
        n = int((track.t_s[-1] - t_lidar) * lidar.samples_per_s)
        ts, alpha = lidar.angles(t_lidar, n)
        t_lidar = ts[-1] + 1.0 / lidar.samples_per_s if n else t_lidar
        idx = np.clip(np.searchsorted(track.t_s - dt, ts, side="right") - 1, 0, len(track.t_s) - 1)
        t_scan = t_fuse = 0.0
        for c in range(0, n, chunk):
            sl = slice(c, c + chunk)
            i = idx[sl]
            ta = time.perf_counter()
            sc = scan(terrain, lidar, track.chi_true[i], track.chi_est[i], track.sigma_x[i], alpha[sl], sigma_t, rng)
            tb = time.perf_counter()
            grid.update(sc.points_m, sc.height_var_m2)
            if volume is not None:
                bins.add(sc.points_m, sc.height_var_m2, rows + i[sc.beams], sc.dz_datt, track.chi_est[i[sc.beams], :3])
            t_fuse += time.perf_counter() - tb
            t_scan += tb - ta
        tic["plan"] += t1 - t0
        tic["fly"] += t2 - t1
        tic["scan"] += t_scan
        tic["fuse"] += t_fuse
        tracks.append(track)
        rows += len(track.t_s)
        wps.append(nxt)
        counts.append(float(grid.fused))
        paths.append(track.chi_true[:: max(int(round(0.1 / dt)), 1), :2])
        record(k + 1)
    result.waypoints = np.array(wps)
    result.path_xy = np.concatenate(paths)
    result.volume_m3, result.volume_sd_m3, result.samples = np.array(vols), np.array(sds), np.array(counts)
    t0 = time.perf_counter()
    result.volume_sd_full_m3 = gp.volume_sd_full(grid.var)
    tic["gp"] += time.perf_counter() - t0
    if volume is not None:
        t0 = time.perf_counter()
        result.calibrated = calibrated_volume(
            bins, Track.concat(tracks), twin.settings, float(gp.kernel.nu), sigma_t, volume
        )
        tic["calibrated"] = time.perf_counter() - t0
    result.flight_s = float(twin.t)
    result.path_length_m = float(np.sum(np.linalg.norm(np.diff(result.waypoints, axis=0), axis=1)))
    result.timings_s = tic
    return result


def cell_means(terrain: Terrain, grid: HeightGrid, sub: int = 5) -> FloatArray:
    """The true mean height of every grid cell (``sub`` x ``sub`` points per cell): a check on a
    flight's map, never one of its inputs."""
    dx, dy = grid.x_m[1] - grid.x_m[0], grid.y_m[1] - grid.y_m[0]
    off = (np.arange(sub) - (sub - 1) / 2) / sub
    return np.mean(
        [terrain.height_at(grid.points[:, 0] + a * dx, grid.points[:, 1] + b * dy) for a in off for b in off], axis=0
    )


def check_against_truth(result: MissionResult, terrain: Terrain, grid: HeightGrid, prior_sigma_m: float) -> None:
    """``result.checks``: the rms error of the final map against the true cell means, and the share of
    cells seen (variance below 1 % of the prior's).  For the calibrated estimate, its error split into the
    cells with returns and the unseen ones the GP predicts (``cal_seen_error_m3``, ``cal_unseen_error_m3``,
    each A sum(mean - true cell mean)) beside their sigmas: which part of sigma^V the truth bears out."""
    truth = cell_means(terrain, grid)
    if result.final_mean_m is not None:
        err = result.final_mean_m.ravel() - truth
        result.checks["cell_rms_error_m"] = float(np.sqrt(np.mean(err**2)))
    result.checks["cells_seen"] = float(np.mean(grid.var < 0.01 * prior_sigma_m**2))
    cal = result.calibrated
    if cal is not None:
        area = grid.area_m2
        e = cal.mean_m - truth
        unseen = np.ones(len(e), bool)
        unseen[cal.seen] = False
        seen_sd = float(np.sqrt(max(cal.volume_sd_m3**2 - cal.unseen_sd_m3**2, 0.0)))
        result.checks |= {
            "cal_seen_error_m3": float(area * e[~unseen].sum()),
            "cal_unseen_error_m3": float(area * e[unseen].sum()),
            "cal_seen_sigma_m3": seen_sd,  # the cells' own errors and the pose's share
            "cal_unseen_sigma_m3": cal.unseen_sd_m3,
            "cal_unseen_cells": int(unseen.sum()),
        }


def score(result: MissionResult, true_volume_m3: float) -> dict[str, float | int | bool]:
    """One flight against the true volume V: the relative error of the final estimate, its sigma
    (diagonal (4.14c) and with the GP's covariances) over mu, |error| / sigma and whether V lies within
    2 sigma; the same for the calibrated estimate (``cal_``) where the flight made one."""
    v, sd, sd_full = float(result.volume_m3[-1]), float(result.volume_sd_m3[-1]), result.volume_sd_full_m3
    out: dict[str, float | int | bool] = {
        "volume_m3": v,
        "sigma_v_m3": sd,
        "sigma_v_full_m3": sd_full,
        "rel_error_pct": 100 * (v - true_volume_m3) / true_volume_m3,
        "sigma_over_mu_pct": 100 * sd / v,
        "sigma_full_over_mu_pct": 100 * sd_full / v,
        "error_over_sigma": abs(v - true_volume_m3) / sd,
        "within_2sigma": bool(abs(v - true_volume_m3) <= 2 * sd),
        "within_2sigma_full": bool(abs(v - true_volume_m3) <= 2 * sd_full),
        "samples": int(result.samples[-1]),
        "path_length_m": result.path_length_m,
        "flight_s": result.flight_s,
    }
    cal = result.calibrated
    if cal is not None:
        err = cal.volume_m3 - true_volume_m3
        out |= {
            "cal_volume_m3": cal.volume_m3,
            "cal_sigma_v_m3": cal.volume_sd_m3,
            "cal_gp_sigma_m3": cal.gp_sd_m3,
            "cal_pose_sigma_m3": cal.pose_sd_m3,
            "cal_rel_error_pct": 100 * err / true_volume_m3,
            "cal_sigma_over_mu_pct": 100 * cal.volume_sd_m3 / cal.volume_m3,
            "cal_error_over_sigma": abs(err) / cal.volume_sd_m3,
            "cal_within_2sigma": bool(abs(err) <= 2 * cal.volume_sd_m3),
            "cal_lengthscale_m": cal.lengthscale_m,
            "cal_sigma_f_m": cal.sigma_f_m,
            "cal_nugget_m": cal.nugget_m,
        }
    return out


def summarise(scores: list[dict]) -> dict[str, float]:
    """Over several flights' :func:`score` records: the mean and spread of the error and of sigma
    over mu, the mean |error| / sigma, and the share of flights whose 2-sigma band holds V (its
    coverage); for the calibrated estimate too (``cal_``) where the flights made one."""
    out: dict[str, float] = {}
    for pre in ("", "cal_"):
        if f"{pre}rel_error_pct" not in scores[0]:
            continue
        err = np.array([s[f"{pre}rel_error_pct"] for s in scores])
        som = np.array([s[f"{pre}sigma_over_mu_pct"] for s in scores])
        out |= {
            f"{pre}rel_error_pct_mean": float(err.mean()),
            f"{pre}rel_error_pct_sd": float(err.std()),
            f"{pre}abs_rel_error_pct_mean": float(np.abs(err).mean()),
            f"{pre}abs_rel_error_pct_max": float(np.abs(err).max()),
            f"{pre}sigma_over_mu_pct_mean": float(som.mean()),
            f"{pre}sigma_over_mu_pct_sd": float(som.std()),
            f"{pre}error_over_sigma_mean": float(np.mean([s[f"{pre}error_over_sigma"] for s in scores])),
            f"{pre}coverage_2sigma": float(np.mean([s[f"{pre}within_2sigma"] for s in scores])),
        }
    out["coverage_2sigma_full"] = float(np.mean([s["within_2sigma_full"] for s in scores]))
    return out


def compare(candidate: list[dict], baseline: list[dict], key: str, paired: bool = False) -> tuple[float, float, float]:
    """Mean of ``key`` over the candidate's flights, over the baseline's, and the standard error of their
    difference: the two sets' standard errors of the mean in quadrature, or, ``paired`` (flight i of each
    over the same terrain), that of the mean of the differences.  Whether a planner beats another by more
    than the flights' scatter."""
    a, b = np.array([s[key] for s in candidate], float), np.array([s[key] for s in baseline], float)
    if min(len(a), len(b)) < 2:
        return float(a.mean()), float(b.mean()), float("inf")
    if paired:
        if len(a) != len(b):
            raise ArgumentError("baseline", f"paired flights need as many of each, got {len(a)} and {len(b)}")
        se = float(np.std(a - b, ddof=1) / np.sqrt(len(a)))
    else:
        se = float(np.sqrt(a.var(ddof=1) / len(a) + b.var(ddof=1) / len(b)))
    return float(a.mean()), float(b.mean()), se
