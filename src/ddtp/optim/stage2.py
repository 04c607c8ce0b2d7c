"""Stage 2 (2.10): fixed-time refinement of the input with the ANN, by Gauss-Newton SQP + OSQP.

Given the surrogate target Xi_bar (2.9) at the model's rate and stage 1's input as the start,

    min_r   sum_i ||gamma_i - Xi_bar_i||^2                                            (2.10a)
    s.t.    gamma_i = f_nlm(r_{i-h}, ..., r_{i-1})                                    (2.10b)
            |gamma_i - Xi_bar_i| <= mu            (exact L1 penalty with slacks, Sec. 2.4) (2.10c)
            gamma_i in W                                                              (2.10d)
            |d gamma_i| <= v_max,  |d2 gamma_i| <= a_max                              (2.10e, f)

with |.| per axis.  (2.10f) at a_max = 1 m/s^2 allows 6.25 um per sample^2 at 400 Hz, the
size of the ANN's own sample-to-sample jitter, so it cannot hold exactly; as a penalty with the
same weight as (2.10c) it keeps the output smooth without dominating (a weight of 10^4 made
each QP take 15,000 OSQP iterations, measured on letter r).  Two additions keep the result runnable on the machine: (2.10e, f) are also
exact L1 penalties (a linearisation can make them momentarily unreachable), and the input
itself obeys the machine's absolute limits (the guard of Table 1.1 refuses anything faster),
|d r| <= v_max and |d2 r| <= a_abs, with the stage at rest before the start.  After the last
sample the input is held for ``tail`` samples, as on the machine, and those outputs count too:
the stage must also come to rest on the contour.

The per-axis networks make (2.10) separable: each axis is its own problem of size M.  Each is
solved by a trust-region Gauss-Newton SQP written here (no library does SQP on a torch model):

1. gamma(r) and the banded Jacobian J = dgamma/dr from one batched torch backward pass
   (:mod:`ddtp.model.sensitivity`, ~5 ms for 400 windows);
2. the QP in (d, e, slacks), micrometres: min ||e||^2 + rho sum s,  e = e0 + J d, the linearised
   constraints on e, the input limits on r + d and the box |d| <= Delta, solved by OSQP with
   warm start and a fixed sparsity pattern (only J's values change between iterations);
3. the step is accepted if the exact penalty merit phi (the objective with the slacks at their
   optimum) decreases by at least 10 % of the QP's predicted decrease; Delta adapts.

The model's second derivatives are zero almost everywhere (LeakyReLU), so Gauss-Newton is the
exact Hessian of (2.10a) here.  Every result carries the status and statistics; an OSQP failure
or a non-converged solve is reported, never silently used.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import NDArray

from ddtp.errors import ArgumentError
from ddtp.model.ann import AxisANN
from ddtp.model.sensitivity import output_and_jacobian, smoothed_jacobian, window_index
from ddtp.optim.settings import Stage2Settings
from ddtp.status import SolverStatus

FloatArray = NDArray[np.float64]
UM = 1e6  # metres -> micrometres inside the QPs
_OK = (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE)


@dataclass
class Stage2Problem:
    """Problem (2.10) for both axes.

    Attributes
    ----------
    target_m : (M, 2) surrogate target Xi_bar at the model's rate
    r_init_m : (M, 2) initial input (stage 1's, resampled)
    models : the x and y networks
    dt_s : sample period of target, input and model
    tolerance_m : mu
    workspace_m : (x_min, x_max, y_min, y_max)
    v_max_m_s, a_max_m_s2 : output limits (2.10e, f)
    input_v_max_m_s, input_a_max_m_s2 : the machine's limits on the input
    tail : samples the input is held after the end
    """

    target_m: FloatArray
    r_init_m: FloatArray
    models: tuple[AxisANN, AxisANN]
    dt_s: float
    tolerance_m: float
    workspace_m: tuple[float, float, float, float]
    v_max_m_s: float
    a_max_m_s2: float
    input_v_max_m_s: float
    input_a_max_m_s2: float
    tail: int = 0


@dataclass
class AxisSolution:
    """One axis's solution and the solver's record."""

    r_m: FloatArray
    gamma_m: FloatArray
    objective: float  # phi, um^2 (the exact penalty merit)
    status: SolverStatus
    message: str = ""  # the solver's own account (IPOPT's return status, the SQP's reason)
    stats: dict[str, Any] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.status.ok


@dataclass
class Stage2Result:
    """Solution of (2.10): input (M, 2), predicted output (M + tail, 2), status per axis."""

    r_m: FloatArray
    gamma_m: FloatArray
    axes: tuple[AxisSolution, AxisSolution]

    @property
    def success(self) -> bool:
        return all(a.success for a in self.axes)

    @property
    def objective(self) -> float:
        return float(sum(a.objective for a in self.axes))

    @property
    def status(self) -> SolverStatus:
        """Converged when both axes did, else the first axis's that did not."""
        return next((a.status for a in self.axes if not a.success), SolverStatus.CONVERGED)

    @property
    def message(self) -> str:
        return "; ".join(
            f"{ax}: {a.status}" + (f" ({a.message})" if a.message else "") for ax, a in zip("xy", self.axes)
        )

    @property
    def stats(self) -> dict[str, Any]:
        return {
            "objective_um2": self.objective,
            "solve_s": float(sum(a.stats.get("solve_s", 0.0) for a in self.axes)),
            **{f"{ax}_{k}": v for ax, a in zip("xy", self.axes) for k, v in a.stats.items() if not isinstance(v, list)},
        }


# --------------------------------------------------------------------------------------------
@dataclass
class AxisProblem:
    """One axis of (2.10) in micrometres, as the SQP and the IPOPT reference both see it."""

    model: AxisANN
    target_um: FloatArray  # (n_out,) Xi_bar extended over the tail
    r_init_um: FloatArray  # (n,)
    tol_um: float
    lo_um: float
    hi_um: float
    v_out_um: float  # per sample: v_max * dt
    a_out_um: float  # per sample^2: a_max * dt^2
    v_in_um: float
    a_in_um: float
    tail: int
    rho_tol: float
    rho_lim: float
    w_in: float = 0.0  # input smoothness: + w_in ||D2 r||^2 (not in (2.10); see Stage2Settings)

    @property
    def n(self) -> int:
        return len(self.r_init_um)

    @property
    def n_out(self) -> int:
        return self.n + self.tail

    def gamma(self, r_um: FloatArray, jacobian: bool = True) -> tuple[FloatArray, FloatArray | None]:
        g, jac = output_and_jacobian(self.model, r_um / UM, self.tail, jacobian)
        return g * UM, jac

    def merit(self, gamma_um: FloatArray, r_um: FloatArray | None = None) -> float:
        """phi: (2.10a) plus the exact L1 penalties of (2.10c-f), plus w_in ||D2 r||^2 when w_in > 0
        (then ``r_um`` is required)."""
        smooth = 0.0
        if self.w_in > 0:
            if r_um is None:
                raise ValueError("merit with input smoothness needs the input r")
            d2 = input_difference_operators(self.n)[1] @ r_um
            smooth = self.w_in * float(d2 @ d2)
        e = gamma_um - self.target_um
        pos = lambda x: np.maximum(x, 0.0).sum()  # noqa: E731
        d1, d2 = np.diff(gamma_um), np.diff(gamma_um, 2)
        return smooth + float(
            e @ e
            + self.rho_tol * pos(np.abs(e) - self.tol_um)
            + self.rho_lim
            * (
                pos(np.abs(d1) - self.v_out_um)
                + pos(np.abs(d2) - self.a_out_um)
                + pos(self.lo_um - gamma_um)
                + pos(gamma_um - self.hi_um)
            )
        )


def axis_problems(p: Stage2Problem, settings: Stage2Settings) -> list[AxisProblem]:
    """Split (2.10) into its two axis problems, micrometres."""
    target = np.vstack([p.target_m, np.repeat(p.target_m[-1:], p.tail, axis=0)])
    x0, x1, y0, y1 = p.workspace_m
    out = []
    for j, (lo, hi) in enumerate(((x0, x1), (y0, y1))):
        model = p.models[j]
        if abs(model.spec.rate_hz * p.dt_s - 1.0) > 1e-9:
            raise ValueError(
                f"model {model.spec.name}/{model.spec.axis} runs at {model.spec.rate_hz} Hz, the problem at {1 / p.dt_s} Hz"
            )
        out.append(
            AxisProblem(
                model=model,
                target_um=target[:, j] * UM,
                r_init_um=p.r_init_m[:, j] * UM,
                tol_um=p.tolerance_m * UM,
                lo_um=lo * UM,
                hi_um=hi * UM,
                v_out_um=p.v_max_m_s * p.dt_s * UM,
                a_out_um=p.a_max_m_s2 * p.dt_s**2 * UM,
                v_in_um=p.input_v_max_m_s * p.dt_s * UM,
                a_in_um=p.input_a_max_m_s2 * p.dt_s**2 * UM,
                tail=p.tail,
                rho_tol=settings.tolerance_penalty,
                rho_lim=settings.limit_penalty,
                w_in=settings.input_smoothness,
            )
        )
    return out


def input_difference_operators(n: int) -> tuple[sp.csc_matrix, sp.csc_matrix]:
    """D1 r = r_i - r_{i-1} (i = 1..n-1) and D2 r = r_{i+1} - 2 r_i + r_{i-1} (i = 0..n-1), with
    r_{-1} = r_0 (at rest before the start) and r_n = r_{n-1} (held after the end): the guard's
    finite differences (:mod:`ddtp.plant.limits`)."""
    d1 = sp.diags([-np.ones(n - 1), np.ones(n - 1)], [0, 1], shape=(n - 1, n))
    d2 = sp.diags([np.ones(n - 1), -2 * np.ones(n), np.ones(n - 1)], [-1, 0, 1], shape=(n, n)).tolil()
    d2[0, 0] = -1.0
    d2[n - 1, n - 1] = -1.0
    return d1.tocsc(), d2.tocsc()


class _AxisQP:
    """The SQP's QP for one axis; the sparsity pattern is fixed, J's values are updated.

    With ``free`` (a slice of the inputs) the step d moves those inputs only, the others held: the QP
    keeps the outputs they move (output i reads r_(i-h) .. r_(i-1)) and two held ones on each side,
    so that every difference (2.10e, f) a step can change is in it, and the input limits' rows that
    touch them, with the held inputs' share in the bounds.  Its objective is then the merit's
    linearisation up to a constant (the receding horizon's window, :func:`solve_axis_receding`)."""

    def __init__(self, ap: AxisProblem, settings: Stage2Settings, free: slice | None = None) -> None:
        self.ap = ap
        idx_all = window_index(ap.n, ap.n_out, ap.model.spec.history)
        di1_all, di2_all = input_difference_operators(ap.n)
        if free is None or (free.start in (0, None) and (free.stop is None or free.stop >= ap.n)):
            self.free, self.rows = None, slice(0, ap.n_out)
            idx, di1, di2 = idx_all, di1_all, di2_all
            self.di1_r, self.di2_r = di1_all, di2_all
        else:
            k0, k1 = free.start or 0, min(free.stop, ap.n)
            self.free = slice(k0, k1)
            moved = np.nonzero(((idx_all >= k0) & (idx_all < k1)).any(axis=1))[0]
            if not len(moved):
                raise ValueError(f"no output reads the inputs {k0}..{k1 - 1} of {ap.n} (tail {ap.tail})")
            self.rows = slice(max(int(moved[0]) - 2, 0), min(int(moved[-1]) + 3, ap.n_out))
            idx = idx_all[self.rows] - k0
            touch1 = np.nonzero(np.asarray(abs(di1_all[:, k0:k1]).sum(axis=1)).ravel() > 0)[0]
            touch2 = np.nonzero(np.asarray(abs(di2_all[:, k0:k1]).sum(axis=1)).ravel() > 0)[0]
            self.di1_r, self.di2_r = di1_all[touch1].tocsc(), di2_all[touch2].tocsc()
            di1, di2 = self.di1_r[:, k0:k1].tocsc(), self.di2_r[:, k0:k1].tocsc()
        n = ap.n if self.free is None else self.free.stop - self.free.start
        no = self.rows.stop - self.rows.start
        self.n, self.no = n, no
        mask = np.zeros((no, n), dtype=bool)
        inside = (idx >= 0) & (idx < n)
        mask[np.broadcast_to(np.arange(no)[:, None], idx.shape)[inside], idx[inside]] = True
        self.j_rows, self.j_cols = np.nonzero(mask)
        # variables x = [d (n), e (no), s_t (no), s_v (no-1), s_a (no-2)]
        self.sizes = (n, no, no, no - 1, no - 2)
        self.nx = sum(self.sizes)
        self.settings = settings
        eye = lambda k: sp.identity(k, format="csc")  # noqa: E731
        z = lambda r, c: sp.csc_matrix((r, c))  # noqa: E731
        e1 = sp.diags([-np.ones(no - 1), np.ones(no - 1)], [0, 1], shape=(no - 1, no), format="csc")
        e2 = sp.diags(
            [np.ones(no - 2), -2 * np.ones(no - 2), np.ones(no - 2)], [0, 1, 2], shape=(no - 2, no), format="csc"
        )
        nt, nv, na = no, no - 1, no - 2
        m1, m2 = di1.shape[0], di2.shape[0]
        self._blocks_fixed = [
            # e - s_t <= tol ; e + s_t >= -tol
            sp.hstack([z(no, n), eye(no), -eye(no), z(no, nv), z(no, na)]),
            sp.hstack([z(no, n), eye(no), eye(no), z(no, nv), z(no, na)]),
            # D1 e -/+ s_v ; D2 e -/+ s_a
            sp.hstack([z(nv, n), e1, z(nv, nt), -eye(nv), z(nv, na)]),
            sp.hstack([z(nv, n), e1, z(nv, nt), eye(nv), z(nv, na)]),
            sp.hstack([z(na, n), e2, z(na, nt), z(na, nv), -eye(na)]),
            sp.hstack([z(na, n), e2, z(na, nt), z(na, nv), eye(na)]),
            # workspace on e (hard), slacks >= 0
            sp.hstack([z(no, n), eye(no), z(no, nt + nv + na)]),
            sp.hstack([z(nt + nv + na, n + no), eye(nt + nv + na)]),
            # input limits on r + d (hard), trust region box on d
            sp.hstack([di1, z(m1, no + nt + nv + na)]),
            sp.hstack([di2, z(m2, no + nt + nv + na)]),
            sp.hstack([eye(n), z(n, no + nt + nv + na)]),
        ]
        self.di1, self.di2, self.e1, self.e2 = di1, di2, e1, e2
        p_diag = np.concatenate([np.full(n, 1e-8), np.full(no, 2.0), np.zeros(nt + nv + na)])
        self.P = sp.diags(p_diag, format="csc")
        self._smooth = 2.0 * ap.w_in * (di2.T @ di2).tocsc() if ap.w_in > 0 else None
        # its gradient 2 w D2'D2 r over the whole input (the held inputs' rows included)
        self._smooth_r = None if self.free is None or ap.w_in <= 0 else 2.0 * ap.w_in * (di2.T @ self.di2_r).tocsc()
        if self._smooth is not None:  # + w ||D2 (r + d)||^2: Hessian 2 w D2'D2 on d, gradient 2 w D2'D2 r
            self.P = sp.block_diag([sp.diags(np.full(n, 1e-8)) + self._smooth, sp.diags(p_diag[n:])], format="csc")
        self.q = np.concatenate([np.zeros(n + no), np.full(nt, ap.rho_tol), np.full(nv + na, ap.rho_lim)])
        self.solver: osqp.OSQP | None = None
        self._pattern: NDArray[np.int32] | None = None

    def _matrix(self, jac: FloatArray) -> sp.csc_matrix:
        n, no = self.n, self.no
        if self.free is not None:
            jac = jac[self.rows, self.free]
        jb = sp.csc_matrix((-jac[self.j_rows, self.j_cols], (self.j_rows, self.j_cols)), shape=(no, n))
        top = sp.hstack([jb, sp.identity(no, format="csc"), sp.csc_matrix((no, self.nx - n - no))])
        return sp.vstack([top, *self._blocks_fixed], format="csc")

    def _bounds(self, e0: FloatArray, r_um: FloatArray, radius: float) -> tuple[FloatArray, FloatArray]:
        ap = self.ap
        n, no = self.n, self.no
        nv, na, ns = no - 1, no - 2, 3 * no - 3
        xi = ap.target_um[self.rows]
        e0 = e0[self.rows]
        inf = np.inf
        dxi1, dxi2 = self.e1 @ xi, self.e2 @ xi
        dr1, dr2 = self.di1_r @ r_um, self.di2_r @ r_um
        lo = np.concatenate(
            [
                e0,
                np.full(no, -inf),
                np.full(no, -ap.tol_um),
                np.full(nv, -inf),
                -ap.v_out_um - dxi1,
                np.full(na, -inf),
                -ap.a_out_um - dxi2,
                ap.lo_um - xi,
                np.zeros(ns),
                -ap.v_in_um - dr1,
                -ap.a_in_um - dr2,
                np.full(n, -radius),
            ]
        )
        hi = np.concatenate(
            [
                e0,
                np.full(no, ap.tol_um),
                np.full(no, inf),
                ap.v_out_um - dxi1,
                np.full(nv, inf),
                ap.a_out_um - dxi2,
                np.full(na, inf),
                ap.hi_um - xi,
                np.full(ns, inf),
                ap.v_in_um - dr1,
                ap.a_in_um - dr2,
                np.full(n, radius),
            ]
        )
        return lo, hi

    def solve(
        self, jac: FloatArray, e0: FloatArray, r_um: FloatArray, radius: float
    ) -> tuple[FloatArray | None, str, int]:
        """Step d (um) of the QP, OSQP's status and iterations; d is None unless solved.  ``jac``,
        ``e0`` and ``r_um`` are the whole axis's; d moves the free inputs only."""
        a = self._matrix(jac)
        lo, hi = self._bounds(e0, r_um, radius)
        q = self.q
        if self._smooth is not None:
            q = self.q.copy()
            q[: self.n] = self._smooth @ r_um if self._smooth_r is None else self._smooth_r @ r_um
        if self.solver is None or self._pattern is None or not np.array_equal(a.indices, self._pattern):
            s = self.settings
            self.solver = osqp.OSQP()
            self.solver.setup(
                self.P,
                q,
                a,
                lo,
                hi,
                verbose=False,
                polishing=True,
                warm_starting=True,
                eps_abs=s.osqp_eps_abs,
                eps_rel=s.osqp_eps_rel,
                max_iter=s.osqp_max_iterations,
            )
            self._pattern = a.indices.copy()
        else:
            self.solver.update(q=q, Ax=a.data, l=lo, u=hi)
        res = self.solver.solve(raise_error=False)
        status = res.info.status
        if res.info.status_val not in [int(v) for v in _OK]:
            return None, status, int(res.info.iter)
        return np.asarray(res.x[: self.n], dtype=float), status, int(res.info.iter)


def project_inputs(ap: AxisProblem, r_um: FloatArray) -> FloatArray:
    """The input nearest to ``r_um`` that obeys the axis problem's input limits."""
    return project_onto_input_limits(r_um, ap.v_in_um, ap.a_in_um)


def project_onto_input_limits(r_um: FloatArray, v_in_um: float, a_in_um: float) -> FloatArray:
    """The input nearest to ``r_um`` with |D1 r| <= v_in_um and |D2 r| <= a_in_um (one OSQP QP)."""
    n = len(r_um)
    di1, di2 = input_difference_operators(n)
    a = sp.vstack([di1, di2], format="csc")
    lo = np.concatenate([np.full(n - 1, -v_in_um), np.full(n, -a_in_um)])
    hi = -lo
    if np.all(a @ r_um >= lo - 1e-9) and np.all(a @ r_um <= hi + 1e-9):
        return r_um
    solver = osqp.OSQP()
    solver.setup(
        sp.identity(n, format="csc"),
        -r_um,
        a,
        lo,
        hi,
        verbose=False,
        polishing=True,
        eps_abs=1e-7,
        eps_rel=1e-7,
        max_iter=50000,
    )
    res = solver.solve(raise_error=False)
    if res.info.status_val not in [int(v) for v in _OK]:
        raise RuntimeError(f"projecting the initial input onto the machine's limits failed: OSQP {res.info.status}")
    return np.asarray(res.x, dtype=float)


def solve_axis(
    ap: AxisProblem, settings: Stage2Settings | None = None, r0_um: FloatArray | None = None, free: slice | None = None
) -> AxisSolution:
    """Trust-region Gauss-Newton SQP for one axis (module docstring).

    From ``r0_um`` (default: the problem's initial input projected onto the input limits); with
    ``free`` only those inputs move, the others held (one window of :func:`solve_axis_receding`),
    on the whole axis's merit.

    Stops on a first-order optimality measure: the criticality chi(r) = phi(r) - min_{|d| <=
    Delta_c} m_r(d), the decrease the model m_r (the QP's objective, exact L1 penalties included)
    predicts within a fixed box Delta_c = ``criticality_radius_um``; r is first-order stationary
    for phi exactly when chi = 0 (Yuan's measure for composite non-smooth problems).  The model is
    convex, so chi(Delta) / Delta does not increase with Delta: chi at Delta_c bounds the
    first-order decrease of every larger step, chi(Delta) <= chi(Delta_c) Delta / Delta_c.  The
    default Delta_c is the twin's encoder count (0.1 um): the networks learned from positions
    quantised to it, and what the model promises for input changes below it is not in the data.
    The solve is ``converged`` when chi <= ``rel_tolerance`` * phi: read off the iteration's own
    QP while the trust radius is at least Delta_c (its predicted decrease bounds chi from above),
    from one more QP at Delta_c once the radius is smaller.  A radius below
    ``min_trust_radius_um`` with chi still above the tolerance is ``stalled``, reported as such.
    ``stats["criticality_um2"]`` is the last chi, ``stats["criticality_history"]`` every one.

    With ``jacobian_smoothing_um`` = sigma_0 > 0 the model's slope J is the network's Jacobian
    averaged over r and ``jacobian_samples`` - 1 fixed Gaussian perturbations of it of size sigma =
    min(sigma_0, Delta) (:func:`ddtp.model.sensitivity.smoothed_jacobian`): the exact Jacobian of
    a LeakyReLU network is the slope of the one linear region r lies in, regions a fraction of a
    micrometre wide, and a step the trust region allows crosses many of them; the slope averaged
    over the step's own scale is the one the step sees (as in gradient sampling for non-smooth
    functions).  Shrinking sigma with the trust radius keeps the model consistent with the merit
    near r: with a fixed sigma = 0.5 um every solve on letters r and h and the airfoil (gen-3 ANN,
    both axes) ended with the radius below 1e-3 um and chi up to 1 % of phi, the model promising a
    decrease that the exact merit never showed; with sigma = min(0.5 um, Delta) all six reached
    chi <= 1e-3 phi, on merits within 0.2 % of the fixed-sigma ones and lower in two (``make
    bench-stage2`` measures it against IPOPT).  Steps are accepted on the exact merit.
    """
    s = settings or Stage2Settings()
    t0 = time.perf_counter()
    r = project_inputs(ap, ap.r_init_um.copy()) if r0_um is None else np.array(r0_um, dtype=float)
    moves = slice(None) if free is None else free

    def stepped(d: FloatArray) -> FloatArray:
        if free is None:
            return r + d
        out = r.copy()
        out[free] += d
        return out

    def predicted(d: FloatArray) -> FloatArray:
        return gamma + (jac @ d if free is None else jac[:, moves] @ d)

    def linearise(r_um: FloatArray, sigma_um: float) -> tuple[FloatArray, FloatArray]:
        g, j = ap.gamma(r_um)
        if sigma_um > 0 and s.jacobian_samples > 1:
            rng = np.random.default_rng(0)  # the same perturbations at every iterate: a deterministic model
            j = smoothed_jacobian(ap.model, r_um / UM, ap.tail, sigma_um / UM, s.jacobian_samples, rng)
        return g, j

    gamma, jac = linearise(r, min(s.jacobian_smoothing_um, s.trust_radius_um))
    phi = ap.merit(gamma, r)
    qp = _AxisQP(ap, s, free)
    radius = s.trust_radius_um
    history = [(0.0, phi)]
    chis: list[tuple[int, float]] = []
    phi0 = phi
    status, message = SolverStatus.MAX_ITERATIONS, f"{s.max_iterations} iterations"
    it = qp_iter = rejected = 0
    sigma = min(s.jacobian_smoothing_um, s.trust_radius_um)
    t_jac = t_qp = 0.0

    def criticality() -> float | None:
        """chi at Delta_c, from a QP of its own; None if that QP failed."""
        nonlocal t_qp, qp_iter
        tq = time.perf_counter()
        d_c, _, k_c = qp.solve(jac, gamma - ap.target_um, r, s.criticality_radius_um)
        t_qp += time.perf_counter() - tq
        qp_iter += k_c
        return None if d_c is None else max(phi - ap.merit(predicted(d_c), stepped(d_c)), 0.0)

    for it in range(1, s.max_iterations + 1):
        e0 = gamma - ap.target_um
        tq = time.perf_counter()
        d, qp_status, k = qp.solve(jac, e0, r, radius)
        t_qp += time.perf_counter() - tq
        qp_iter += k
        if d is None:
            status, message = SolverStatus.QP_FAILED, f"OSQP {qp_status} at iteration {it}"
            break
        pred = phi - ap.merit(predicted(d), stepped(d))
        tol = s.rel_tolerance * max(phi, 1.0)
        if radius >= s.criticality_radius_um and pred <= tol:
            chis.append((it, max(pred, 0.0)))
            status, message = SolverStatus.CONVERGED, f"predicted decrease {pred:.3g} um^2 at iteration {it}"
            break
        tj = time.perf_counter()
        r_new = stepped(d)
        g_new, _ = ap.gamma(r_new, jacobian=False)
        phi_new = ap.merit(g_new, r_new)
        ratio = (phi - phi_new) / pred if pred > 0 else -1.0
        step = float(np.max(np.abs(d)))
        if ratio < 0.25:
            radius = 0.25 * min(radius, step)
        elif ratio > 0.75 and step >= 0.9 * radius:
            radius *= 2.0
        sig = min(s.jacobian_smoothing_um, radius)
        if ratio >= s.accept_ratio:
            r = r_new
            gamma, jac = linearise(r, sig)
            phi = phi_new
        elif sig != sigma:
            gamma, jac = linearise(r, sig)
        sigma = sig
        if ratio < s.accept_ratio:
            rejected += 1
        t_jac += time.perf_counter() - tj
        history.append((time.perf_counter() - t0, phi))
        if radius < s.criticality_radius_um and ratio < s.accept_ratio:
            chi = criticality()
            if chi is not None:
                chis.append((it, chi))
                if chi <= s.rel_tolerance * max(phi, 1.0):
                    status, message = SolverStatus.CONVERGED, f"criticality {chi:.3g} um^2 at iteration {it}"
                    break
        if radius < s.min_trust_radius_um:
            last = chis[-1][1] if chis else float("nan")
            status = SolverStatus.STALLED
            message = f"trust region below {s.min_trust_radius_um:g} um with criticality {last:.3g} um^2"
            break
        if time.perf_counter() - t0 > s.time_limit_s:
            status, message = SolverStatus.TIME_LIMIT, f"{s.time_limit_s:g} s"
            break
    wall = time.perf_counter() - t0
    return AxisSolution(
        r_m=r / UM,
        gamma_m=gamma / UM,
        objective=phi,
        status=status,
        message=message,
        stats={
            "iterations": it,
            "rejected_steps": rejected,
            "qp_iterations": qp_iter,
            "solve_s": wall,
            "qp_s": t_qp,
            "model_s": t_jac,
            "objective_initial_um2": phi0,
            "objective_um2": phi,
            "criticality_um2": chis[-1][1] if chis else None,
            "criticality_history": chis,
            "history": history,
        },
    )


def solve_axis_receding(ap: AxisProblem, settings: Stage2Settings) -> AxisSolution:
    """(2.10) for one axis by the thesis's receding horizon (Sec. 2.4: "for longer trajectories, due to
    memory constraints, the optimization problem can be solved with a receding horizon strategy. In
    this case we use an horizon of 11 steps"; read here as 11 input samples, the thesis does not say
    of what, nor how far the window moves).

    The window holds H = ``horizon_samples`` inputs r_k .. r_(k+H-1); the inputs before it are the
    ones committed, those after it the current guess (stage 1's, projected onto the input limits).
    :func:`solve_axis` optimises the window on the whole merit phi, which changes only in the outputs
    the window's inputs move (r_j reaches gamma_(j+1) .. gamma_(j+h)): a QP of H inputs and H + h
    outputs instead of M and M + tail.  The window then moves on by ``horizon_commit_samples`` (H // 2
    by default), its unkept part the next window's start, until it holds the last input.  Each window
    stops on the one-shot solve's criticality test, relative to the whole phi.  ``converged`` when
    every window did; else the first other status, with its window in the message."""
    if settings.horizon_samples is None:
        raise ValueError("solve_axis_receding needs settings.horizon_samples")
    t0 = time.perf_counter()
    h = settings.horizon_samples
    commit = settings.horizon_commit_samples or max(h // 2, 1)
    if commit > h:
        raise ArgumentError(
            "settings", f"horizon_commit_samples {commit} > horizon_samples {h}: inputs between windows"
        )
    r = project_inputs(ap, ap.r_init_um.copy())
    phi0 = ap.merit(ap.gamma(r, jacobian=False)[0], r)
    read = min(ap.n, ap.n_out - 1)  # the inputs some output reads (without a tail, no output reads the last)
    windows: list[AxisSolution] = []
    k = 0
    while True:
        stop = min(k + h, read)
        sol = solve_axis(ap, settings, r0_um=r, free=slice(k, stop))
        windows.append(sol)
        r = sol.r_m * UM
        if stop >= read:
            break
        k += commit
    gamma, _ = ap.gamma(r, jacobian=False)
    phi = ap.merit(gamma, r)
    bad = next(((i, w) for i, w in enumerate(windows) if not w.success), None)
    status = SolverStatus.CONVERGED if bad is None else bad[1].status
    message = (
        f"{len(windows)} windows of {h} inputs, {commit} kept each"
        if bad is None
        else f"window {bad[0]} of {len(windows)}: {bad[1].status} ({bad[1].message})"
    )
    total = lambda key: int(sum(w.stats[key] for w in windows))  # noqa: E731
    return AxisSolution(
        r_m=r / UM,
        gamma_m=gamma / UM,
        objective=phi,
        status=status,
        message=message,
        stats={
            "iterations": total("iterations"),
            "rejected_steps": total("rejected_steps"),
            "qp_iterations": total("qp_iterations"),
            "solve_s": time.perf_counter() - t0,
            "qp_s": float(sum(w.stats["qp_s"] for w in windows)),
            "model_s": float(sum(w.stats["model_s"] for w in windows)),
            "objective_initial_um2": phi0,
            "objective_um2": phi,
            "windows": len(windows),
            "horizon_samples": h,
            "commit_samples": commit,
            "windows_converged": sum(w.success for w in windows),
        },
    )


def solve_stage2(p: Stage2Problem, settings: Stage2Settings | None = None) -> Stage2Result:
    """Solve (2.10) for both axes, one shot or by the receding horizon (``settings.horizon_samples``);
    each axis's status travels with the result."""
    s = settings or Stage2Settings()
    solve = solve_axis if s.horizon_samples is None else solve_axis_receding
    sols = tuple(solve(ap, s) for ap in axis_problems(p, s))
    r = np.column_stack([a.r_m for a in sols])
    g = np.column_stack([a.gamma_m for a in sols])
    return Stage2Result(r_m=r, gamma_m=g, axes=(sols[0], sols[1]))  # type: ignore[arg-type]
