"""Stage 1 (2.8) with a receding horizon (Sec. 2.5, "Effect of horizon length", Fig. 2.12).

The one-shot problem over all N points is replaced by a sequence of problems over H points each:
the window [k, k + H) is solved from the state and input the previous windows committed at
point k, its first ``commit`` steps are kept, and the window moves on by that many points; the
window that reaches the last point keeps everything.  Every window ends with the end condition
(the held input keeps the model within mu of its last point, penalised): a terminal constraint
without which a short window commits to speeds it cannot brake from before the next corner, and
the next window is infeasible (measured: letter r, N = 128, H = 32, 16, 8 all failed).  (2.8j) and
the input's acceleration limit hold across every junction (:class:`ddtp.optim.stage1.Window`).
The initial guess of every window is the previous window's plan where they overlap, and the
one-shot initial guess beyond it.

The thesis reports the trajectory time and the computation time against H, both normalised by
the one-shot solve (H = N = 128, 200 um band): the time grows as H shrinks, more for the
airfoil, and the computation is least for the one-shot solve.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ddtp.config.schema import OptimConfig, PlantConfig
from ddtp.geometry.contour import Contour
from ddtp.optim.stage1 import Stage1Problem, Stage1Result, Window, initial_guess, max_step, solve_stage1
from ddtp.optim.two_stage import stage1_problem
from ddtp.parallel import call, process_map
from ddtp.status import SolverStatus
from ddtp.sysid import LTIModel

FloatArray = np.ndarray


@dataclass
class RecedingResult:
    """The stitched trajectory and the cost of getting it."""

    t_s: FloatArray  # (N,) times at the points
    r_m: FloatArray  # (N, 2) inputs at the points
    gamma_m: FloatArray  # (N, 2) model outputs at the points
    deviation_m: FloatArray  # (N,) nu_k2
    problems: int  # number of windows solved
    solve_s: float  # IPOPT time summed over the windows
    wall_s: float  # wall time including the problem builds
    success: bool  # every window solved
    statuses: list[SolverStatus]

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1])


def solve_stage1_receding(
    p: Stage1Problem, horizon: int, commit: int | None = None, ipopt_options: dict | None = None
) -> RecedingResult:
    """Solve (2.8) over windows of ``horizon`` points, keeping ``commit`` steps of each (default
    horizon // 2).  ``horizon >= n_points`` is the one-shot solve."""
    n = p.n_points
    if horizon < 4:
        raise ValueError(f"the horizon must hold at least 4 points, got {horizon}")
    commit = max(1, horizon // 2) if commit is None else commit
    if not 1 <= commit < horizon:
        raise ValueError(f"commit must be in [1, horizon), got {commit} for horizon {horizon}")
    t_wall = time.perf_counter()
    s, xi = p.contour.sample(n)
    dt_g, r_g, z_g = initial_guess(p, s, xi, max_step(p))
    t, r, g, dev = np.zeros(n), np.zeros((n, 2)), np.zeros((n, 2)), np.zeros(n)
    k, z0, r0, prev = 0, None, None, None
    last: tuple[Stage1Result, int] | None = None
    problems, solve_s, statuses, ok = 0, 0.0, [], True
    while True:
        stop = min(k + horizon, n)
        if n - stop < 3:  # a last sliver of fewer than 3 points joins this window
            stop = n
        guess = (dt_g[k : stop - 1].copy(), r_g[k:stop].copy(), z_g[k:stop].copy())
        if last is not None:  # warm start: the previous window's plan where it overlaps this one
            res_p, k_p = last
            o = min(len(res_p.t_s) - (k - k_p), stop - k)  # overlapping points
            assert res_p.z_m is not None
            guess[0][: o - 1] = np.diff(res_p.t_s)[k - k_p : k - k_p + o - 1]
            guess[1][:o], guess[2][:o] = res_p.r_m[k - k_p : k - k_p + o], res_p.z_m[k - k_p : k - k_p + o]
        # a window warm-started at its predecessor's plan: IPOPT's monotone barrier update (the adaptive one,
        # stage 1's default, left that neighbourhood for a far worse optimum on some windows: letter u at
        # H = 16, T 3.97 s and 8 mm off the contour, measured); the window that is the whole contour is
        # the one-shot problem and solved as such
        opts = ipopt_options if stop - k == n else {"ipopt.mu_strategy": "monotone", **(ipopt_options or {})}
        res: Stage1Result = solve_stage1(p, opts, Window(k, stop, z0, r0, prev, guess))
        problems += 1
        solve_s += res.stats["solve_s"]
        statuses.append(res.status)
        ok &= res.success
        keep = stop - k if stop == n else commit
        t[k : k + keep + (0 if stop == n else 1)] = t[k] + res.t_s[: keep + (0 if stop == n else 1)]
        r[k : k + keep], g[k : k + keep], dev[k : k + keep] = res.r_m[:keep], res.gamma_m[:keep], res.deviation_m[:keep]
        if stop == n:
            break
        assert res.z_m is not None
        prev = (res.r_m[keep - 1], res.gamma_m[keep - 1], float(res.t_s[keep] - res.t_s[keep - 1]))
        z0, r0 = res.z_m[keep], res.r_m[keep]
        last = (res, k)
        k += keep
    return RecedingResult(
        t_s=t,
        r_m=r,
        gamma_m=g,
        deviation_m=dev,
        problems=problems,
        solve_s=solve_s,
        wall_s=time.perf_counter() - t_wall,
        success=ok,
        statuses=statuses,
    )


def horizon_row(horizon: int, res: RecedingResult) -> dict[str, Any]:
    """One shape's point of Fig. 2.12 at window length H: T, IPOPT time, windows solved, whether every
    window converged, and the largest deviation nu_k2 (µm)."""
    return {
        "H": horizon,
        "T_s": res.duration_s,
        "solve_s": res.solve_s,
        "problems": res.problems,
        "success": res.success,
        "max_deviation_um": float(abs(res.deviation_m).max() * 1e6),
    }


def horizon_study(
    contours: Mapping[str, Contour],
    lti: LTIModel,
    cfg: OptimConfig,
    plant: PlantConfig,
    horizons: Sequence[int],
    n_points: int,
    tolerance_m: float,
    workers: int = 0,
) -> dict[str, list[dict[str, Any]]]:
    """Fig. 2.12's points: each contour's stage 1 (``cfg`` with the band ``tolerance_m``, over
    ``n_points`` points) solved with windows of each H of ``horizons`` (at most N) and one-shot (H = N);
    name -> its :func:`horizon_row` per H, increasing.  The solves run side by side
    (:func:`ddtp.parallel.process_map`, ``workers`` 0: one per core, one thread each)."""
    settings = dataclasses.replace(cfg, tolerance_m=tolerance_m)
    hs = sorted({min(h, n_points) for h in horizons} | {n_points})
    jobs = [
        (name, h, dataclasses.replace(stage1_problem(c, lti, settings, plant), n_points=n_points))
        for name, c in contours.items()
        for h in hs
    ]
    # one BLAS thread per solve matters: the receding-horizon T at H < N follows IPOPT's rounding, which
    # depends on MUMPS's BLAS threads (letter r, H 16: 0.79 s with two threads, 0.62 s with one, each repeatable)
    results = process_map(call, [(solve_stage1_receding, (p, h)) for _, h, p in jobs], workers)
    per_shape: dict[str, list[dict[str, Any]]] = {}
    for (name, h, _), res in zip(jobs, results):
        per_shape.setdefault(name, []).append(horizon_row(h, res))
    return per_shape


def horizon_groups(
    per_shape: Mapping[str, Sequence[Mapping[str, Any]]], groups: Mapping[str, Sequence[str]]
) -> dict[str, list[dict[str, Any]]]:
    """Fig. 2.12's curves: per group, at each H (the rows of every shape, in the same H order, the
    one-shot solve last), T and the IPOPT time summed over the group's shapes, whether all converged,
    and both relative to the one-shot solve (``T_rel``, ``solve_rel``).  Shapes without rows are left
    out; a group with none gets no curve."""
    out: dict[str, list[dict[str, Any]]] = {}
    for g, names in groups.items():
        names = tuple(n for n in names if n in per_shape)
        if not names:
            continue
        rows = []
        for j, first in enumerate(per_shape[names[0]]):
            t = sum(per_shape[n][j]["T_s"] for n in names)
            c = sum(per_shape[n][j]["solve_s"] for n in names)
            rows.append(
                {"H": first["H"], "T_s": t, "solve_s": c, "success": all(per_shape[n][j]["success"] for n in names)}
            )
        one = rows[-1]
        for r in rows:
            r["T_rel"], r["solve_rel"] = r["T_s"] / one["T_s"], r["solve_s"] / one["solve_s"]
        out[g] = rows
    return out


def horizon_metrics(groups: Mapping[str, Sequence[Mapping[str, Any]]]) -> dict[str, float]:
    """The run's metrics: per group and H, ``<group>_T_rel_H<H>`` and ``<group>_solve_rel_H<H>`` of
    :func:`horizon_groups`."""
    out: dict[str, float] = {}
    for g, rows in groups.items():
        for r in rows:
            out.update({f"{g}_T_rel_H{r['H']}": r["T_rel"], f"{g}_solve_rel_H{r['H']}": r["solve_rel"]})
    return out
