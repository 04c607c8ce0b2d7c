"""Stage 1 (2.8): time-optimal contouring with the linear model, fixed spatial discretisation.

The target Xi(s) is sampled at N points equally spaced in arc length, Xi_k = Xi(s_k); the time
steps Delta tau_k between them are decision variables, so T = sum_k Delta tau_k is one too.
The continuous-time linear model (2.3) is marched by RK4 over each step (2.5), the input
interpolated linearly between r_k and r_{k+1} (as the machine interpolates its reference; with
r_k held over the step the stage, at rest at r_0, could not move in the first step, and a free
initial jump of r would be an input the machine refuses):

    min   sum_k Delta tau_k + w sum_k ||d2 r_k||^2                                   (2.8a)
    s.t.  z_{k+1} = f_lm(z_k, r_k, Delta tau_k),  gamma_k = C z_k + D r_k          (2.8b, c)
          Delta tau_k >= 0 (here >= tau_min > 0)                                     (2.8d)
          gamma_k in W                                                              (2.8e)
          nu_k = R(alpha_k) (gamma_k - Xi_k),  nu_k1 = 0,  |nu_k2| <= mu_k          (2.8f-h)
          |gamma_{k+1} - gamma_k| <= v_max Delta tau_k                              (2.8i)
          |d2 gamma_k| <= a_max                                                      (2.8j)

with w = 1/(N-2) as in (2.8a) and the discrete derivatives (2.8i, j) multiplied out so that no
constraint divides by a decision variable; d2 is the second derivative on the uneven time grid, or the
thesis's operator as written (``Stage1Settings.acceleration``; on the fixed spatial grid the latter
bounds only the path's turning).  alpha_k is the direction of the
local frame's x^l axis (Fig. 2.7), taken from the central difference Xi_{k+1} - Xi_{k-1}, which
stays defined at corners.  The stage waits at rest at its first input r_0 (z_0 = -A^{-1} B r_0), as on the machine.

Positions are scaled to millimetres inside the NLP (IPOPT works best with variables of order
one); the Result is in SI units.  CasADi's ``Opti`` builds the NLP with exact sparse
derivatives, IPOPT (MUMPS) solves it, initialised with the constant-speed traversal (Sec. 2.4).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
import scipy.linalg
import scipy.sparse
from numpy.typing import NDArray

from ddtp.errors import DdtpError
from ddtp.geometry.contour import Contour
from ddtp.geometry.kinematics import time_optimal_profile
from ddtp.optim.settings import Stage1Settings
from ddtp.status import SolverStatus, from_ipopt
from ddtp.sysid import LTIModel

FloatArray = NDArray[np.float64]
MM = 1e3  # metres -> millimetres inside the NLP


@dataclass
class Stage1Problem:
    """Problem (2.8) for one contour.

    Attributes
    ----------
    contour
        Target geometry Xi.
    model
        Continuous-time linear model (2.3), SI units.
    n_points
        N, points of the spatial discretisation.
    a_max_m_s2, v_max_m_s
        Per-axis output acceleration and speed limits (2.8i, j).
    tolerance_m
        mu, the allowed deviation (2.8h).
    workspace_m
        (x_min, x_max, y_min, y_max) of W (2.8e).
    smoothness_weight
        w in (2.8a); ``None`` gives the thesis's 1/(N-2).
    initial_duration_s
        T of the constant-speed initial guess.
    input_a_max_m_s2
        The machine's absolute limit on the input's acceleration (Table 1.1), imposed like (2.8j)
        on r with the stage at rest before the start and after the end; ``None``: no limit.
        Without it the optimiser may ask for inputs the machine refuses.
    settle_s
        How long after the end the output counts (``end_condition`` "hold").
    settings
        How (2.8) is transcribed and solved (:class:`~ddtp.optim.settings.Stage1Settings`).
    """

    contour: Contour
    model: LTIModel
    n_points: int
    a_max_m_s2: float
    v_max_m_s: float
    tolerance_m: float
    workspace_m: tuple[float, float, float, float]
    initial_duration_s: float
    settle_s: float
    smoothness_weight: float | None = None
    input_a_max_m_s2: float | None = None
    settings: Stage1Settings = field(default_factory=Stage1Settings)


@dataclass
class Stage1Result:
    """Solution of (2.8), SI units, with the solver's status and statistics.

    Attributes
    ----------
    s_m : (N,) arc length of the points Xi_k
    t_s : (N,) time t_k at which Xi_k is to be reached, t_0 = 0
    r_m : (N, 2) input at the times t_k, linear in between
    gamma_m : (N, 2) model output at the points
    deviation_m : (N,) nu_k2, signed deviation in the local frame
    duration_s : T
    status : how IPOPT ended (:class:`~ddtp.status.SolverStatus`); ``success`` is ``status.ok``
    message : IPOPT's return status
    stats : iterations, wall time, objective
    z_m : (N, n_z) the model's state at the points (the receding horizon starts from it)
    output_delay_s : delta, how much later than t_k the identified model reaches Xi_k under the input
        hold it was identified with (:attr:`ddtp.sysid.lti.LTIModel.hold_delay_s`): (2.5) integrates
        the input linear between the points; :func:`surrogate_target` reads the time law delta later
    """

    s_m: FloatArray
    t_s: FloatArray
    r_m: FloatArray
    gamma_m: FloatArray
    deviation_m: FloatArray
    duration_s: float
    status: SolverStatus
    message: str = ""
    stats: dict[str, Any] = field(default_factory=dict)
    z_m: FloatArray | None = None  # (N, n_z) model state at the points
    output_delay_s: float = 0.0  # delta: the identified model's hold against (2.5)'s linear input

    @property
    def success(self) -> bool:
        return self.status.ok

    def stretched(self, duration_s: float) -> Stage1Result:
        """The same points and input values on the time law scaled to last ``duration_s``:
        t_k -> t_k T'/T.  Only the times change: the input's velocities scale by T/T' and its
        accelerations by (T/T')^2, so a stretch T' >= T keeps every limit of (2.8)."""
        return dataclasses.replace(self, t_s=self.t_s * (duration_s / self.duration_s), duration_s=duration_s)


class DurationUnreachable(DdtpError):
    """Stage 1 needs more than the requested duration even at the largest a_max it may use."""

    def __init__(self, duration_s: float, a_max_m_s2: float, needed_s: float) -> None:
        self.duration_s, self.a_max_m_s2, self.needed_s = duration_s, a_max_m_s2, needed_s
        super().__init__(
            f"stage 1 needs {needed_s:.3f} s even at a_max {a_max_m_s2:g} m/s^2, more than {duration_s:g} s"
        )


def a_max_for_duration(
    solve: Callable[[float], Stage1Result], duration_s: float, bracket: Sequence[float], iterations: int
) -> tuple[float, Stage1Result, list[tuple[float, Stage1Result]]]:
    """The a_max whose stage-1 time T_1(a_max) is closest below ``duration_s``.

    T_1 falls as a_max grows, so ``iterations`` bisection steps in log a_max over ``bracket`` =
    (lo, hi) close in on T_1 = T from below; a solve that fails counts as too slow.

    Parameters
    ----------
    solve
        a_max -> the stage-1 result (2.8) at that acceleration limit.
    duration_s
        T, the duration to reach.
    bracket
        (lo, hi) in m/s^2: T_1(hi) must be <= T.
    iterations
        Bisection steps after the check at hi.

    Returns
    -------
    (a_max, result, trace): the largest-T_1 feasible a_max found, its result, every (a_max, result) solved.

    Raises
    ------
    DurationUnreachable
        T_1(hi) > T.
    """
    lo, hi = (float(b) for b in bracket)
    trace: list[tuple[float, Stage1Result]] = []

    def at(a: float) -> Stage1Result:
        r = solve(a)
        trace.append((a, r))
        return r

    best_a, best = hi, at(hi)
    if best.duration_s > duration_s:
        raise DurationUnreachable(duration_s, hi, best.duration_s)
    for _ in range(iterations):
        mid = math.sqrt(lo * hi)
        r = at(mid)
        if r.success and r.duration_s <= duration_s:
            hi, best_a, best = mid, mid, r
        else:
            lo = mid
    return best_a, best, trace


def frame_angles(points: FloatArray, closed: bool) -> FloatArray:
    """alpha_k: direction of the central difference Xi_{k+1} - Xi_{k-1} (one-sided at open ends)."""
    if closed:
        prev, nxt = np.roll(points, 1, axis=0), np.roll(points, -1, axis=0)
        # the sampled closed contour repeats its first point at the end
        prev[0], nxt[-1] = points[-2], points[1]
    else:
        prev = np.vstack([points[:1], points[:-1]])
        nxt = np.vstack([points[1:], points[-1:]])
    d = nxt - prev
    return np.arctan2(d[:, 1], d[:, 0])


def rk4_polynomials(a: FloatArray, b: FloatArray, substeps: int) -> list[FloatArray]:
    """The RK4 recursion of (2.5) over one interval as polynomials in its length Delta tau.

    For z' = A z + B (r_0 + theta (r_1 - r_0)), theta = t / Delta tau, RK4 with ``substeps`` steps
    of Delta tau / substeps is linear in (z, r_0, r_1) with coefficients polynomial in Delta tau:
    the state after substep j is sum_m Delta tau^m C_j[m] [z; r_0; r_1], degree 4 j.  Returns
    C_1 .. C_substeps, arrays (4 j + 1, nz, nz + 2 m); the same arithmetic as :func:`rk4_simulate`, with
    the powers of Delta tau collected (exact up to rounding, about 1e-16 relative).
    """
    nz, m = a.shape[0], b.shape[1]
    deg = 4 * substeps
    h = 1.0 / substeps  # substep length per unit of Delta tau

    def times_tau(poly: FloatArray, factor: float) -> FloatArray:
        out = np.zeros_like(poly)
        out[1:] = poly[:-1] * factor
        return out

    def input_term(theta: float) -> FloatArray:
        out = np.zeros((deg + 1, nz, nz + 2 * m))
        out[0, :, nz : nz + m] = b * (1.0 - theta)
        out[0, :, nz + m :] = b * theta
        return out

    def f(zz: FloatArray, theta: float) -> FloatArray:
        return np.einsum("ij,kjl->kil", a, zz) + input_term(theta)

    z = np.zeros((deg + 1, nz, nz + 2 * m))
    z[0, :, :nz] = np.eye(nz)
    out = []
    for j in range(substeps):
        th = j * h
        k1 = f(z, th)
        k2 = f(z + times_tau(k1, h / 2), th + h / 2)
        k3 = f(z + times_tau(k2, h / 2), th + h / 2)
        k4 = f(z + times_tau(k3, h), th + h)
        z = z + times_tau(k1 + 2 * k2 + 2 * k3 + k4, h / 6)
        out.append(z[: 4 * (j + 1) + 1].copy())
    return out


def _horner(coeffs: FloatArray, tau: ca.MX, u: ca.MX) -> ca.MX:
    """Rows k of sum_m tau_k^m u_k C[m]^T, for u (n, nz + 2 m) and tau (n,): the polynomial
    state map of :func:`rk4_polynomials` applied to every interval at once."""
    nz = coeffs.shape[1]
    acc = ca.mtimes(u, ca.DM(coeffs[-1].T))
    for c_m in coeffs[-2::-1]:
        acc = ca.repmat(tau, 1, nz) * acc + ca.mtimes(u, ca.DM(c_m.T))
    return acc


def rk4_simulate(
    model: LTIModel, r: FloatArray, dt: FloatArray, z0: FloatArray, substeps: int
) -> tuple[FloatArray, FloatArray]:
    """(z, gamma) of the RK4 recursion (2.5) in numpy: the initial guess and a check."""
    a, b, c, d = model.A, model.B, model.C, model.D
    z = np.zeros((len(r), a.shape[0]))
    z[0] = z0
    for k in range(len(r) - 1):
        h, x, dth = dt[k] / substeps, z[k], 1.0 / substeps
        f = lambda zz, th, k=k: a @ zz + b @ (r[k] + th * (r[k + 1] - r[k]))  # noqa: E731
        for j in range(substeps):
            th = j * dth
            k1 = f(x, th)
            k2 = f(x + h / 2 * k1, th + dth / 2)  # noqa: E702
            k3 = f(x + h / 2 * k2, th + dth / 2)
            k4 = f(x + h * k3, th + dth)  # noqa: E702
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        z[k + 1] = x
    return z, z @ c.T + r @ d.T


def max_step(p: Stage1Problem) -> float:
    """Upper bound on Delta tau_k: RK4's accuracy, and the path between two points.

    RK4: h |lambda_max(A)| <= rk4_max_h_lambda on every substep.  Path: only the points are
    constrained by (2.8h), so a long step lets the output leave the contour between Xi_k and
    Xi_{k+1} and come back (IPOPT finds that: 100 ms steps with 3 mm excursions on letter r).
    With the acceleration bounded by a_max, an output that leaves a chord and returns within
    Delta tau strays at most a_max Delta tau^2 / 8 from it; keeping that below mu gives
    Delta tau <= sqrt(8 mu / a_max).  A stop at a point must stay possible, which takes up to
    2 sqrt(2 Delta s / a_max) for the point spacing Delta s: the bound is the larger of the two,
    and the first one governs when N is chosen from the tolerance (Delta s <= 2 mu).
    """
    rk4 = p.settings.rk4_substeps * p.settings.rk4_max_h_lambda / float(np.max(np.abs(np.linalg.eigvals(p.model.A))))
    if p.settings.interval_checks:
        return float(rk4)
    spacing = p.contour.length / (p.n_points - 1)
    path = max(np.sqrt(8.0 * p.tolerance_m / p.a_max_m_s2), 2.0 * np.sqrt(2.0 * spacing / p.a_max_m_s2))
    return float(min(rk4, path))


def toeplitz_gram(h: FloatArray) -> FloatArray:
    """T^T T of the lower-triangular Toeplitz matrix T = toeplitz(h, 0) (n x n), in O(n^2).

    (T^T T)_ij = sum_(k >= max(i, j)) h_(k-i) h_(k-j) = c_l(n - 1 - max(i, j)) with the lag l = |i - j|
    and c_l(L) = sum_(m <= L) h_m h_(m+l): one cumulative sum per lag, where the product T.T @ T costs
    n^3 (27 GFLOP at the 3,000 samples of a slow letter, seconds of every stage-1 start)."""
    h = np.asarray(h, dtype=float)
    n = len(h)
    gram = np.empty((n, n))
    rows = np.arange(n)
    for lag in range(n):
        c = np.cumsum(h[: n - lag] * h[lag:])[::-1]  # c_l(n - 1 - j) for j = lag .. n - 1
        gram[rows[: n - lag], rows[lag:]] = c
        gram[rows[lag:], rows[: n - lag]] = c
    return gram


def second_difference_gram(n: int) -> FloatArray:
    """D2^T D2 (n x n, dense) of the second difference D2 ((n - 2) x n): its five bands, exact."""
    d2 = scipy.sparse.diags([np.ones(n - 2), -2.0 * np.ones(n - 2), np.ones(n - 2)], [0, 1, 2], shape=(n - 2, n))
    return np.asarray((d2.T @ d2).toarray())


def _inverse_input(model: LTIModel, target: FloatArray, dt: float, smoothing: float) -> FloatArray:
    """Input r whose model output follows ``target`` (n, 2) sampled at ``dt``, from rest at its start.

    Regularised least squares on the lifted (Toeplitz) model, axis by axis (the identified
    cross-coupling is below 1e-5 and is left to the NLP):
    min ||G (r - r_0) - (target - r_0)||^2 + smoothing ||D2 r||^2, with G = T[:, 1:] (r_0 is pinned)
    and its normal equations' G^T G from :func:`toeplitz_gram` (O(n^2), not the n^3 product)."""
    d = model.discretize(dt)
    n = len(target)
    r = np.empty_like(target)
    ad_pow = np.eye(d.Ad.shape[0])
    markov = np.empty((n, 2, 2))
    markov[0] = d.D
    for k in range(1, n):
        markov[k] = d.C @ ad_pow @ d.Bd
        ad_pow = d.Ad @ ad_pow
    smooth = smoothing * second_difference_gram(n)[1:, 1:]
    for j in range(2):
        h = markov[:, j, j]
        # r_0 = target_0 is pinned (the stage rests there), the later inputs are free
        y = target[:, j] - target[0, j]
        lhs = toeplitz_gram(h)[1:, 1:] + smooth
        rhs = np.correlate(y, h, mode="full")[n - 1 :][1:]  # G^T y: (T^T y)_i = sum_m h_m y_(i+m)
        r[0, j] = target[0, j]
        r[1:, j] = target[0, j] + scipy.linalg.solve(lhs, rhs, assume_a="pos")
    return r


def initial_guess(
    p: Stage1Problem, s: FloatArray, xi: FloatArray, tau_max: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """A near-feasible start for (2.8): (Delta tau, r, z) at the N points.

    The thesis starts from the constant-speed traversal; with a 20 um band that start is far
    outside the band (the stage lags by hundreds of um), and IPOPT spends hundreds of
    iterations, or fails, restoring feasibility.  Here the time law is the kinematic
    time-optimal one (no model, same limits) slowed by ``initial_slowdown``, and the input is
    the linear model's regularised inverse along it (:func:`_inverse_input`), so the model's
    output starts on the contour.  The times t_k are then those at which that output crosses
    the normal of Xi_k (nu_k1 = 0 of (2.8g)), not the kinematic ones: the identified model is
    non-minimum phase and lags the target by up to hundreds of um at the start, and a start
    that violates the equality (2.8g) by that much sends IPOPT's restoration phase to a
    millimetres-off local optimum (measured: letter u at a_max 3, objective 1371 s).
    ``settings.initial_guess = "constant_speed"`` gives the thesis's start instead (the ablation
    stage compares the two).
    """
    prof = time_optimal_profile(p.contour, p.a_max_m_s2, p.v_max_m_s, ds=min(2e-5, p.contour.length / (4 * len(s))))
    t_k = p.settings.initial_slowdown * np.interp(s, prof.s, prof.t)
    if p.settings.initial_guess == "constant_speed":  # the thesis's start: r on the contour, uniform in s
        return _model_along(
            p, xi, np.clip(np.diff(t_k[-1] * (s - s[0]) / (s[-1] - s[0])), p.settings.tau_min_s, tau_max)
        )
    dt_f = 1e-3
    t_f = np.arange(0.0, t_k[-1] + p.settings.initial_settle_s, dt_f)
    s_f = np.interp(t_f, t_k, s)
    r_f = _inverse_input(p.model, p.contour.point_at(s_f), dt_f, p.settings.initial_smoothing)
    t_k = _crossing_times(p, t_f, r_f, xi, t_k)
    dt0 = np.clip(np.diff(t_k), p.settings.tau_min_s, tau_max)
    t_k = np.concatenate([[0.0], np.cumsum(dt0)])
    r_k = np.column_stack([np.interp(t_k, t_f, r_f[:, j]) for j in range(2)])
    return _model_along(p, r_k, dt0)


def _model_along(p: Stage1Problem, r_k: FloatArray, dt0: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(Delta tau, r, z) of a start: the model's states under r_k from rest at r_0 (2.8b, c)."""
    z0 = -np.linalg.solve(p.model.A, p.model.B @ r_k[0])
    z_k, _ = rk4_simulate(p.model, r_k, dt0, z0, p.settings.rk4_substeps)
    return dt0, r_k, z_k


def _crossing_times(
    p: Stage1Problem, t_f: FloatArray, r_f: FloatArray, xi: FloatArray, t_kin: FloatArray
) -> FloatArray:
    """t_k: the first time after t_{k-1} at which the model's output under r_f crosses the normal
    of Xi_k (linear interpolation between samples); the kinematic time where it never does."""
    d = p.model.discretize(float(t_f[1] - t_f[0]))
    gain0 = p.model.D - p.model.C @ np.linalg.solve(p.model.A, p.model.B)  # static gain
    g_f = d.simulate(r_f - r_f[0]) + gain0 @ r_f[0]  # from rest at r_f[0]
    alpha = frame_angles(xi, p.contour.closed)
    tang = np.column_stack([np.cos(alpha), np.sin(alpha)])
    t_k = np.empty(len(xi))
    t_k[0], i = 0.0, 0
    for k in range(1, len(xi)):
        ahead = (g_f[i:] - xi[k]) @ tang[k]
        hit = np.flatnonzero(ahead >= 0.0)
        if len(hit) == 0 or hit[0] == 0:
            j = i + (hit[0] if len(hit) else len(ahead) - 1)
            t_k[k] = max(t_f[j], t_k[k - 1])
        else:
            j = i + hit[0]
            a0, a1 = (g_f[j - 1] - xi[k]) @ tang[k], (g_f[j] - xi[k]) @ tang[k]
            t_k[k] = max(t_f[j - 1] + (t_f[j] - t_f[j - 1]) * (-a0) / (a1 - a0), t_k[k - 1])
        i = max(j - 1, 0)
    return t_k


@dataclass
class Window:
    """One receding-horizon piece of (2.8): the points ``start`` .. ``stop - 1`` of the full
    discretisation (:func:`ddtp.optim.receding.solve_stage1_receding`).

    z0_m, r0_m: state and input at point ``start``, fixed (None: the start, at rest at a free r_0);
    prev: (r, gamma, Delta tau) of the point before ``start``, so that (2.8j) and the input's
    acceleration limit hold across the junction; guess: (Delta tau, r, z) over the window;
    terminal: impose the end condition at the window's last point even if it is not the contour's
    (a terminal constraint: the stage could stop there, so the next window is feasible too)."""

    start: int
    stop: int
    z0_m: FloatArray | None = None
    r0_m: FloatArray | None = None
    prev: tuple[FloatArray, FloatArray, float] | None = None
    guess: tuple[FloatArray, FloatArray, FloatArray] | None = None
    terminal: bool = True


def solve_stage1(
    p: Stage1Problem,
    ipopt_options: dict[str, Any] | None = None,
    window: Window | None = None,
    coarse_start: bool = True,
) -> Stage1Result:
    """Solve (2.8) with IPOPT; the Result carries the status, never a silent failure.

    With ``window``, only that piece of the discretisation (its times start at 0); the end
    condition applies only to the window that reaches the last point.  A problem of more than 1.5
    times ``settings.coarse_points`` points (no window) starts from its coarse solution
    (:func:`coarse_guess`) unless ``coarse_start`` is false."""
    n_all = p.n_points
    if n_all < 4:
        raise ValueError(f"stage 1 needs at least 4 points, got {n_all}")
    s, xi = p.contour.sample(n_all)
    alpha = frame_angles(xi, p.contour.closed)
    first, final = True, True
    if window is not None:
        if not 0 <= window.start < window.stop <= n_all or window.stop - window.start < 3:
            raise ValueError(f"window [{window.start}, {window.stop}) must hold 3 or more of the {n_all} points")
        sl = slice(window.start, window.stop)
        s, xi, alpha = s[sl], xi[sl], alpha[sl]
        first, final = window.start == 0 and window.z0_m is None, window.stop == n_all or window.terminal
    n = len(s)
    a, b, c, d = p.model.A, p.model.B, p.model.C, p.model.D
    nz = a.shape[0]
    w = 1.0 / (n - 2) if p.smoothness_weight is None else p.smoothness_weight

    opti = ca.Opti()
    tau = opti.variable(n - 1)
    r = opti.variable(n, 2)  # mm
    z = opti.variable(n, nz)  # mm (the model is linear: states scale with positions)
    rest = -np.linalg.solve(a, b)  # z at rest under a constant input r: z = -A^{-1} B r
    if first:
        opti.subject_to(z[0, :].T == ca.mtimes(ca.DM(rest), r[0, :].T))  # the stage waits at rest at r_0
    else:
        assert window is not None and window.z0_m is not None and window.r0_m is not None
        opti.subject_to(z[0, :].T == ca.DM(window.z0_m * MM))
        opti.subject_to(r[0, :].T == ca.DM(window.r0_m * MM))
    if p.settings.end_condition not in ("hold", "rest", "free"):
        raise ValueError(f"end_condition must be 'hold', 'rest' or 'free', got {p.settings.end_condition!r}")
    if p.settings.end_condition == "rest" and final:
        opti.subject_to(z[n - 1, :].T == ca.mtimes(ca.DM(rest), r[n - 1, :].T))
    # (2.5) over all intervals at once: RK4 on the linear model with the input linear over the
    # interval is a polynomial in Delta tau with constant matrix coefficients (rk4_polynomials), so
    # z_{k+1} = sum_m Delta tau_k^m C_m [z_k; r_k; r_{k+1}] is a handful of vector operations on
    # the whole trajectory (Horner in Delta tau): its derivatives cost 8x less to evaluate than
    # those of the RK4 recursion mapped interval by interval (measured at N = 1000)
    polys = rk4_polynomials(a, b, p.settings.rk4_substeps)
    u_all = ca.horzcat(z[:-1, :], r[:-1, :], r[1:, :])  # (n - 1, nz + 4)
    z_next = _horner(polys[-1], tau, u_all)  # (n - 1, nz)
    opti.subject_to(z[1:, :].T == z_next.T)
    # the output inside the interval, at the substeps 2/8, 4/8, 6/8 (interval_checks): only the
    # points Xi_k are constrained by (2.8h), and without these checks IPOPT takes 100 ms steps in
    # which the output leaves the contour by millimetres and comes back (measured on letter r)
    checks = [j for j in range(1, p.settings.rk4_substeps) if j % max(1, p.settings.rk4_substeps // 4) == 0]
    # chord frame of each interval: the output must stay within mu of the chord's line and
    # between its ends (extended by mu), a linear constraint on the intermediate outputs
    chord = xi[1:] - xi[:-1]
    clen = np.linalg.norm(chord, axis=1)
    cu = chord / clen[:, None]
    for j in checks if p.settings.interval_checks else []:
        theta = j / p.settings.rk4_substeps
        g_in = ca.mtimes(_horner(polys[j - 1], tau, u_all), ca.DM(c.T)) + ca.mtimes(
            r[:-1, :] + theta * (r[1:, :] - r[:-1, :]), ca.DM(d.T)
        )
        gx, gy = g_in[:, 0], g_in[:, 1]
        ex_, ey_ = gx - xi[:-1, 0] * MM, gy - xi[:-1, 1] * MM
        along = ca.DM(cu[:, 0]) * ex_ + ca.DM(cu[:, 1]) * ey_
        across = -ca.DM(cu[:, 1]) * ex_ + ca.DM(cu[:, 0]) * ey_
        mu_c = p.tolerance_m * MM
        opti.subject_to(opti.bounded(-mu_c, across, mu_c))
        opti.subject_to(opti.bounded(-mu_c, along, ca.DM(clen * MM + mu_c)))
    gamma = ca.mtimes(z, ca.DM(c.T)) + ca.mtimes(r, ca.DM(d.T))
    cos, sin = np.cos(alpha), np.sin(alpha)
    ex, ey = gamma[:, 0] - xi[:, 0] * MM, gamma[:, 1] - xi[:, 1] * MM
    nu1 = ca.DM(cos) * ex + ca.DM(sin) * ey
    nu2 = -ca.DM(sin) * ex + ca.DM(cos) * ey
    mu = p.tolerance_m * MM
    opti.subject_to(nu1 == 0)
    if p.settings.tolerance_penalty is None:
        opti.subject_to(opti.bounded(-mu, nu2, mu))
        excess = 0
    else:  # exact L1 penalty with slacks (as the thesis does in stage 2): always feasible
        slack = opti.variable(n)
        opti.subject_to(slack >= 0)
        opti.subject_to(opti.bounded(-mu - slack, nu2, mu + slack))
        opti.set_initial(slack, 0.0)
        excess = p.settings.tolerance_penalty * ca.sum1(slack)
    x0, x1, y0, y1 = (v * MM for v in p.workspace_m)
    opti.subject_to(opti.bounded(x0, gamma[:, 0], x1))
    opti.subject_to(opti.bounded(y0, gamma[:, 1], y1))
    tau_max = max_step(p)
    tau_rk4 = p.settings.rk4_substeps * p.settings.rk4_max_h_lambda / float(np.max(np.abs(np.linalg.eigvals(a))))
    tau_hi = np.full(n - 1, tau_max)
    # the first step, from rest, may be as long as RK4 allows.  The identified model is non-minimum
    # phase (D = -0.44): the output's response at the end of an input ramp of length tau from rest
    # is negative for tau below ~11 ms (x) and ~15 ms (y), so with a shorter first step the stage
    # can only move forward by moving its input backwards by millimetres first, and IPOPT ends
    # on that branch, millimetres off the contour (letters u and h at a_max 3, where the path
    # bound is 14.6 ms).  From rest the output moves along the chord, so the path argument of
    # max_step does not apply to this step.
    if first:
        tau_hi[0] = max(tau_max, tau_rk4)
    if p.settings.end_condition == "rest" and final:  # coming to rest takes the stage's settling time
        tau_hi[-3:] = max(tau_max, tau_rk4)
    opti.subject_to(opti.bounded(p.settings.tau_min_s, tau, ca.DM(tau_hi)))
    dg = gamma[1:, :] - gamma[:-1, :]
    vmax = p.v_max_m_s * MM
    for j in range(2):
        opti.subject_to(opti.bounded(-vmax * tau, dg[:, j], vmax * tau))
    amax = p.a_max_m_s2 * MM
    tt = tau[:-1] * tau[1:]
    second, bound = _acceleration_form(p.settings.acceleration)
    d2g = second(gamma[:-2, :], gamma[1:-1, :], gamma[2:, :], tau[:-1], tau[1:])
    for j in range(2):
        opti.subject_to(opti.bounded(-amax * bound(tau[:-1], tau[1:]), d2g[:, j], amax * bound(tau[:-1], tau[1:])))
    if not first and window is not None and window.prev is not None:  # (2.8j) across the junction
        r_p, g_p, tau_p = window.prev
        jg = second(ca.DM(g_p).T * MM, gamma[0, :], gamma[1, :], tau_p, tau[0])
        for j in range(2):
            opti.subject_to(opti.bounded(-amax * bound(tau_p, tau[0]), jg[j], amax * bound(tau_p, tau[0])))
    d2r = (r[2:, :] - 2 * r[1:-1, :] + r[:-2, :]) / ca.repmat(tt, 1, 2) / MM  # m/s^2, as in (2.8a)
    if p.input_a_max_m_s2 is not None:
        ain = p.input_a_max_m_s2 * MM
        d2r_raw = second(r[:-2, :], r[1:-1, :], r[2:, :], tau[:-1], tau[1:])
        for j in range(2):
            opti.subject_to(
                opti.bounded(-ain * bound(tau[:-1], tau[1:]), d2r_raw[:, j], ain * bound(tau[:-1], tau[1:]))
            )
            # from rest before the start, and into rest after the end (r_{-1} = r_0, r_N = r_{N-1}; both
            # forms agree there: a step of zero motion beside one of tau)
            if first:
                opti.subject_to(opti.bounded(-ain * tau[0] ** 2, r[1, j] - r[0, j], ain * tau[0] ** 2))
            elif window is not None and window.prev is not None:
                r_p, _, tau_p = window.prev
                jr = second(ca.DM(r_p).T * MM, r[0, :], r[1, :], tau_p, tau[0])
                opti.subject_to(opti.bounded(-ain * bound(tau_p, tau[0]), jr[j], ain * bound(tau_p, tau[0])))
            if final:
                opti.subject_to(opti.bounded(-ain * tau[-1] ** 2, r[n - 1, j] - r[n - 2, j], ain * tau[-1] ** 2))
    if p.settings.end_condition == "hold" and final:
        excess = excess + _hold_constraints(opti, p, z[n - 1, :].T, r[n - 1, :].T, xi[-1] * MM, alpha[-1])
    opti.minimize(ca.sum1(tau) + w * ca.sumsqr(d2r) + excess)

    # initial guess: a feasible traversal (see initial_guess)
    coarse = None
    if window is not None and window.guess is not None:
        dt0, r_init, z_init = window.guess
    else:
        cp = p.settings.coarse_points
        if coarse_start and window is None and cp is not None and n_all > 1.5 * cp:
            coarse = solve_stage1(coarse_problem(p), ipopt_options, coarse_start=False)
        if coarse is not None and coarse.success:
            dt0, r_init, z_init = coarse_guess(p, coarse, s, tau_max)
        else:
            dt0, r_init, z_init = initial_guess(p, s, xi, tau_max)
    opti.set_initial(tau, dt0)
    opti.set_initial(r, r_init * MM)
    opti.set_initial(z, z_init * MM)
    # the adaptive barrier update: the same optima at the default sizes in 10-40 % fewer iterations, and
    # at N = 1000 (letter r) a better one (T 0.572 against 0.743 s with the monotone update); no bound
    # relaxation (IPOPT's default 1e-8 lets (2.8i, j) and the input limits be exceeded by 1e-11 m); the
    # inertia correction's first Hessian perturbation 0.1 instead of 1e-4: where the Hessian of (2.8) (the
    # products of Delta tau with states and outputs in (2.5), (2.8i, j)) is indefinite, the perturbation it
    # needs is of order 0.01-10 (lg(rg) -2.4 .. 0.9 at N = 1000), which IPOPT reached from 1e-4 in several
    # factorisations per iteration.  Measured over the geometry's contours (their default N): the same optima
    # (objectives within 1e-8), at a_max 0.1 in 347 s against 398 s (35 contours), at a_max 1 in 201 s against
    # 214 s (33), spiral2_r30mm at a_max 1 in 28 s where from 1e-4 it ran past 6 min; at a_max 3 no iteration
    # needs a perturbation (the same iterates); letter r at N = 1000 in 40 + 36 iterations, not 92 + 60
    opts = {
        "ipopt.print_level": 0,
        "print_time": False,
        "ipopt.sb": "yes",
        "ipopt.max_iter": p.settings.max_iterations,
        "ipopt.tol": 1e-8,
        "ipopt.linear_solver": "mumps",
        "ipopt.mu_strategy": "adaptive",
        "ipopt.bound_relax_factor": 0.0,
        "ipopt.first_hessian_perturbation": 0.1,
    }
    opts.update(ipopt_options or {})
    opti.solver("ipopt", opts)
    t0 = time.perf_counter()
    try:
        sol = opti.solve()
        ok = True
    except RuntimeError:
        sol = opti.debug
        ok = False
    wall = time.perf_counter() - t0
    stats = opti.stats()
    message = str(stats.get("return_status", "unknown"))
    status = from_ipopt(message) if ok or not from_ipopt(message).ok else SolverStatus.FAILED
    tau_v = np.atleast_1d(np.asarray(sol.value(tau), dtype=float)).ravel()
    r_v = np.asarray(sol.value(r), dtype=float) / MM
    g_v = np.asarray(sol.value(gamma), dtype=float) / MM
    nu2_v = np.asarray(sol.value(nu2), dtype=float).ravel() / MM
    z_v = np.asarray(sol.value(z), dtype=float).reshape(n, nz) / MM
    t = np.concatenate([[0.0], np.cumsum(tau_v)])
    return Stage1Result(
        s_m=s,
        t_s=t,
        r_m=r_v,
        gamma_m=g_v,
        deviation_m=nu2_v,
        duration_s=float(t[-1]),
        status=status,
        message=message,
        z_m=z_v,
        output_delay_s=p.model.hold_delay_s,
        stats={
            "iterations": int(stats.get("iter_count", -1)),
            "solve_s": wall + (coarse.stats["solve_s"] if coarse is not None else 0.0),
            "objective": float(sol.value(opti.f)),
            "n_points": n,
            **(
                {
                    "coarse_points": coarse.stats["n_points"],
                    "coarse_iterations": coarse.stats["iterations"],
                    "coarse_status": str(coarse.status),
                    "coarse_s": coarse.stats["solve_s"],
                }
                if coarse is not None
                else {}
            ),
        },
    )


def coarse_problem(p: Stage1Problem) -> Stage1Problem:
    """``p`` on ``p.settings.coarse_points`` points, with the same w (N - 2) of (2.8a)."""
    n_c = int(p.settings.coarse_points or p.n_points)
    w = None if p.smoothness_weight is None else p.smoothness_weight * (p.n_points - 2) / max(n_c - 2, 1)
    return dataclasses.replace(p, n_points=n_c, smoothness_weight=w)


def coarse_guess(
    p: Stage1Problem, coarse: Stage1Result, s: FloatArray, tau_max: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(Delta tau, r, z) at the points ``s`` from a solve on fewer points: its t(s) and r(s)
    interpolated linearly in arc length, the model's states simulated along them from rest (so
    (2.8b) holds from the start and only the output constraints are approximate)."""
    t = np.interp(s, coarse.s_m, coarse.t_s)
    dt0 = np.clip(np.diff(t), p.settings.tau_min_s, tau_max)
    r = np.column_stack([np.interp(s, coarse.s_m, coarse.r_m[:, j]) for j in range(2)])
    return _model_along(p, r, dt0)


def discrete_acceleration(x_m: FloatArray, t_s: FloatArray, form: str = "nonuniform") -> FloatArray:
    """The acceleration (2.8j) bounds at the inner points of a sampled path x (n, 2) at times t (n,):
    the second derivative on the uneven grid (``"nonuniform"``) or the thesis's operator (``"thesis"``),
    m/s^2, (n - 2, 2) (``Stage1Settings.acceleration``)."""
    x, tau = np.asarray(x_m, dtype=float), np.diff(np.asarray(t_s, dtype=float))[:, None]
    if form == "nonuniform":
        v = np.diff(x, axis=0) / tau
        return 2.0 * np.diff(v, axis=0) / (tau[:-1] + tau[1:])
    return (x[2:] - 2 * x[1:-1] + x[:-2]) / (tau[:-1] * tau[1:])


def _acceleration_form(form: str) -> tuple[Callable[..., Any], Callable[..., Any]]:
    """(second, bound) such that |second(g_0, g_1, g_2, h_1, h_2)| <= a bound(h_1, h_2) is the acceleration
    limit at g_1 between steps h_1 (g_0 -> g_1) and h_2 (g_1 -> g_2), multiplied out so that nothing is
    divided by a step (``Stage1Settings.acceleration``): ``"thesis"``, (g_2 - 2 g_1 + g_0) <= a h_1 h_2;
    ``"nonuniform"``, (g_2 - g_1) h_1 - (g_1 - g_0) h_2 <= a h_1 h_2 (h_1 + h_2) / 2."""
    if form == "nonuniform":

        def second(g0: Any, g1: Any, g2: Any, h1: Any, h2: Any) -> Any:
            return (g2 - g1) * _cols(h1, g0) - (g1 - g0) * _cols(h2, g0)

        return second, lambda h1, h2: 0.5 * h1 * h2 * (h1 + h2)
    return (lambda g0, g1, g2, h1, h2: g2 - 2 * g1 + g0), (lambda h1, h2: h1 * h2)


def _cols(h: Any, like: Any) -> Any:
    """h (a column of steps, or one step) beside each column of ``like``."""
    return ca.repmat(h, 1, like.shape[1]) if getattr(h, "shape", (1,))[0] > 1 else h


def _hold_constraints(
    opti: ca.Opti, p: Stage1Problem, z_n: ca.MX, r_n: ca.MX, xi_n: FloatArray, alpha_n: float
) -> ca.MX:
    """After the end, r_N held: gamma(t) = C e^{At} z_N + (C A^{-1} (e^{At} - I) B + D) r_N, linear in
    (z_N, r_N), stays within mu of Xi_N in both local coordinates at ``end_checks`` times in
    (0, settle_s]; L1-penalised like (2.8h) (hard if tolerance_penalty is None).  Returns the penalty."""
    a, b, c, d = p.model.A, p.model.B, p.model.C, p.model.D
    rot = np.array([[np.cos(alpha_n), np.sin(alpha_n)], [-np.sin(alpha_n), np.cos(alpha_n)]])
    mu = p.tolerance_m * MM
    rows_z, rows_r, offs = [], [], []
    for t in np.linspace(0.0, p.settle_s, p.settings.end_checks + 1)[1:]:
        e = scipy.linalg.expm(a * t)
        rows_z.append(rot @ c @ e)
        rows_r.append(rot @ (c @ np.linalg.solve(a, (e - np.eye(len(a))) @ b) + d))
        offs.append(rot @ xi_n)
    nu = (
        ca.mtimes(ca.DM(np.vstack(rows_z)), z_n)
        + ca.mtimes(ca.DM(np.vstack(rows_r)), r_n)
        - ca.DM(np.concatenate(offs))
    )
    if p.settings.tolerance_penalty is None:
        opti.subject_to(opti.bounded(-mu, nu, mu))
        return ca.MX(0)
    slack = opti.variable(nu.shape[0])
    opti.subject_to(slack >= 0)
    opti.subject_to(opti.bounded(-mu - slack, nu, mu + slack))
    opti.set_initial(slack, 0.0)
    return p.settings.tolerance_penalty * ca.sum1(slack)


def surrogate_target(contour: Contour, result: Stage1Result, rate_hz: float, samples: int | None = None) -> FloatArray:
    """Xi_bar (2.9): the target sampled at the fixed rate along stage 1's time profile s(t), read
    delta = ``result.output_delay_s`` later, Xi_bar(t) = Xi(s(t - delta)) (s = s_0 until delta), so that
    its timing is the identified model's (the machine's) and not that of the linear input hold of (2.5):
    through T + delta by default, or ``samples`` samples from t = 0 (a campaign of fixed length)."""
    delay = result.output_delay_s
    if samples is None:
        t = np.arange(0.0, result.duration_s + delay + 0.5 / rate_hz, 1.0 / rate_hz)
    else:
        t = np.arange(samples) / rate_hz
    s = np.interp(t - delay, result.t_s, result.s_m)
    return contour.point_at(s)
