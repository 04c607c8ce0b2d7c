"""Random input trajectories for identification (Sec. 2.3, "Training data generation").

Each axis chases a sequence of random targets in the workspace with a jerk-limited law, with
velocity, acceleration and jerk limits drawn at random per trajectory (log-uniform) and targets
re-drawn at random times, usually before the last one is reached.  Because the two axes
retarget independently, the 2D path bends with many radii at many speeds; the bang-bang jerk
gives sharp acceleration transitions.  The braking speed accounts for the jerk limit,

    v_allowed(d) = -a^2/j + sqrt(a^4/j^2 + 2 a d),

the largest speed from which a jerk-limited stop fits in the distance d.  It caps the speed
towards the target and towards each wall of the box.  The cap ignores the acceleration already
built up, so with a slow jerk a trajectory can still overshoot a wall; the rare trajectory that
leaves the acceptance box (the workspace) is drawn again from a derived seed.

All trajectories of a call are integrated together (vectorised over trajectories); each draws
its limits, start, targets and retarget times from its own seed, so a trajectory does not
depend on which others are generated with it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class MotionLimits:
    """Limits of one random trajectory (per axis)."""

    v_max: float
    a_max: float
    j_max: float


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(np.exp(rng.uniform(np.log(lo), np.log(hi))))


def _v_allowed(d: NDArray[np.float64], a: NDArray[np.float64], j: NDArray[np.float64]) -> NDArray[np.float64]:
    d = np.maximum(d, 0.0)
    return -a * a / j + np.sqrt(a**4 / j**2 + 2.0 * a * d)


def _integrate(
    seeds: Sequence[int],
    duration_s: tuple[float, float],
    v_range: tuple[float, float],
    a_range: tuple[float, float],
    j_range: tuple[float, float],
    retarget_s: tuple[float, float],
    box: tuple[float, float, float, float],
    rate_hz: float,
) -> tuple[list[NDArray[np.float64]], list[MotionLimits]]:
    """Random trajectories, one per seed, sampled at ``rate_hz``, each starting at rest.

    Parameters
    ----------
    seeds
        One seed per trajectory.
    duration_s, v_range, a_range, j_range, retarget_s
        Ranges [lo, hi] of the duration (uniform), the limits (log-uniform) and the time between
        target changes (uniform, per axis).
    box
        (x_min, x_max, y_min, y_max) the motion stays in, metres.

    Returns
    -------
    trajectories : list of (n_k, 2) arrays, metres
    limits : list of MotionLimits
    """
    dt = 1.0 / rate_hz
    b = len(seeds)
    lo = np.array([box[0], box[2]])
    hi = np.array([box[1], box[3]])
    lims, durations, starts, targets, changes = [], [], [], [], []
    max_changes = int(np.ceil(duration_s[1] / retarget_s[0])) + 2
    for s in seeds:
        rng = np.random.default_rng(int(s))
        lim = MotionLimits(_log_uniform(rng, *v_range), _log_uniform(rng, *a_range), _log_uniform(rng, *j_range))
        lims.append(lim)
        durations.append(float(rng.uniform(*duration_s)))
        starts.append(rng.uniform(lo, hi))
        targets.append(rng.uniform(lo, hi, size=(max_changes + 1, 2)))
        changes.append(np.cumsum(rng.uniform(*retarget_s, size=(max_changes, 2)), axis=0))
    vm = np.array([[l.v_max] for l in lims])
    am = np.array([[l.a_max] for l in lims])
    jm = np.array([[l.j_max] for l in lims])
    tgt = np.stack(targets)  # (b, K+1, 2)
    chg = np.concatenate([np.stack(changes), np.full((b, 1, 2), np.inf)], axis=1)  # (b, K+1, 2)
    n_move = np.array([int(round(d * rate_hz)) + 1 for d in durations])
    # after the moving phase each trajectory brakes to rest (v_des = 0, same limits)
    n_cap = int(n_move.max() + np.ceil((np.max(vm / am + am / jm) * 4.0 + 0.5) * rate_hz))
    p = np.stack(starts)
    v = np.zeros((b, 2))
    a = np.zeros((b, 2))
    k = np.zeros((b, 2), dtype=np.intp)
    rows = np.arange(b)[:, None]
    cols = np.arange(2)[None, :]
    out = np.empty((n_cap, b, 2))
    end = np.full(b, n_cap)
    tau = 4.0 * dt + am / jm
    for i in range(n_cap):
        out[i] = p
        stopping = (i >= n_move)[:, None]
        at_rest = stopping[:, 0] & np.all(np.abs(v) < 1e-6, axis=1) & np.all(np.abs(a) < 1e-3, axis=1)
        end = np.where(at_rest & (end == n_cap), i + 1, end)
        if np.all(end < n_cap):
            break
        t = (i + 1) * dt
        k = k + (t >= chg[rows, k, cols])
        e = tgt[rows, k, cols] - p
        v_des = np.sign(e) * np.minimum(vm, _v_allowed(np.abs(e), am, jm))
        v_des = np.where(stopping, 0.0, v_des)
        # walls: brake with half the acceleration, which leaves room for the lag of the law
        v_des = np.clip(v_des, -_v_allowed(p - lo, 0.5 * am, jm), _v_allowed(hi - p, 0.5 * am, jm))
        a_des = np.clip((v_des - v) / tau, -am, am)
        jerk = np.clip((a_des - a) / dt, -jm, jm)
        a = np.clip(a + jerk * dt, -am, am)
        v = np.clip(v + a * dt, -vm, vm)
        p = p + v * dt
        done = (end < n_cap)[:, None]
        v = np.where(done, 0.0, v)
        a = np.where(done, 0.0, a)
    return [out[: end[j], j].copy() for j in range(b)], lims


def random_motions(
    seeds: Sequence[int],
    duration_s: tuple[float, float],
    v_range: tuple[float, float],
    a_range: tuple[float, float],
    j_range: tuple[float, float],
    retarget_s: tuple[float, float],
    box: tuple[float, float, float, float],
    rate_hz: float,
    accept_box: tuple[float, float, float, float] | None = None,
    max_redraws: int = 20,
) -> tuple[list[NDArray[np.float64]], list[MotionLimits], list[int]]:
    """Random trajectories, one per seed, sampled at ``rate_hz``, each starting and ending at rest.

    Parameters
    ----------
    seeds
        One seed per trajectory.
    duration_s, v_range, a_range, j_range, retarget_s
        Ranges [lo, hi] of the moving time (uniform), the limits (log-uniform) and the time
        between target changes (uniform, per axis).
    box
        (x_min, x_max, y_min, y_max) the targets lie in and the braking law respects, metres.
    accept_box
        A trajectory leaving this box is redrawn (default: ``box``).

    Returns
    -------
    trajectories : list of (n_k, 2) arrays, metres
    limits : list of MotionLimits
    seeds_used : list of int
        The seed each returned trajectory was finally drawn from.
    """
    acc = accept_box or box
    seeds_used = [int(s) for s in seeds]
    trajs: list[NDArray[np.float64] | None] = [None] * len(seeds_used)
    lims: list[MotionLimits | None] = [None] * len(seeds_used)
    todo = list(range(len(seeds_used)))
    for attempt in range(max_redraws + 1):
        got, got_lims = _integrate(
            [seeds_used[k] for k in todo], duration_s, v_range, a_range, j_range, retarget_s, box, rate_hz
        )
        again = []
        for k, r, lim in zip(todo, got, got_lims):
            inside = (
                (r[:, 0].min() >= acc[0])
                & (r[:, 0].max() <= acc[1])
                & (r[:, 1].min() >= acc[2])
                & (r[:, 1].max() <= acc[3])
            )
            if inside:
                trajs[k], lims[k] = r, lim
            else:
                again.append(k)
                seeds_used[k] = int(np.random.SeedSequence([seeds_used[k], attempt + 1]).generate_state(1)[0])
        todo = again
        if not todo:
            break
    if todo:
        raise RuntimeError(f"{len(todo)} random trajectories still leave the box after {max_redraws} redraws")
    return [t for t in trajs if t is not None], [l for l in lims if l is not None], seeds_used
