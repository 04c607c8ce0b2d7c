"""Optimisation-based ILC with SQP steps (Sec. 3.3, Algorithm 1), for any gradient model.

The problem (3.4) with the case study's cost and constraints (3.12):

    min_{u,p}  J = sum_i Q_a ||p(i) - Xi(i)||^2 + R_a ||d2 u(i)||^2                   (3.12a)
    s.t.       p = f(u)                                                              (3.12b)
               p(i) in W,  |d u| <= v_max,  |d2 u| <= a_max,  |d3 u| <= j_max        (3.12c-f)

is solved over the trials k = 1, 2, ... by the data-corrected SQP subproblem (3.10):

    min_{du,dp}  1/2 dz' B dz + grad J(z_k)' dz                                       (3.10a)
    s.t.         dp = F(u_k) du + (y_k - p_k)                                        (3.10b)
                 u_k + du in U,  p_k + dp in Y                                       (3.10c, d)

with z = (u, p), F from a :mod:`gradient model <ddtp.ilc.gradients>`, the models' Hessian
taken as zero (3.9b) so that B = grad^2 J = 2 blkdiag(R_a D2'D2, Q_a I) comes from the cost
alone (S = 0), and the damped update (3.11) z_{k+1} = z_k + eta_k dz*, eta_k = eta_0 k^-c.
The multipliers of the last QP's inequality rows (sigma*, OSQP's scaled units) are kept in
:attr:`OBILC.lam`; lambda* of (3.10b) is eliminated with dp in the condensed form.

Conventions (where the thesis is silent):

- p_0 is the first measurement y_0 (the data-correction term of (3.10b) then starts at zero).
- (3.12d-f) hold on the interior, over the ranges the thesis gives.  The machine rests at u(0)
  before the start and holds u(N-1) after the end; across those two transitions only the
  machine's own limit is imposed, |u(1) - u(0)| and |u(N-1) - u(N-2)| <= ``boundary_a_max_m_s2``
  dt^2 (the padded acceleration rows; the padded velocity rows are identically zero and the
  padded jerk rows are left out).  The inputs therefore start and stop with up to
  ``boundary_a_max_m_s2`` of acceleration and unbounded jerk, as the non-optimised input does.
  Without this the interior limits a_max 2 / j_max 500 force a slow start from rest that costs
  some 120 um rms on letter r.
- An initial input outside (3.12d-f) is accepted.  With eta_1 = eta_0 = 1 (the default) the first
  update lands in the feasible set, and later iterates are convex combinations of feasible points.
  With eta_0 < 1 and an infeasible u_0 the iterates approach the set without reaching it.
- ``regularise_per_sample``: the thesis's d2 u(i) carries 1/dt^2 (its Notation).  With
  Q_a = 1e6, R_a = 1e-2 in SI units that term outweighs a 10 um error 250-fold at 400 Hz.  Measured
  on letter r (LM gradients, NL2 true, 12 steps), it ends at 41.7 um from the stage-1 start and
  55.1 um from the constant-speed start.  The default applies R_a to the second difference in metres
  per sample^2 (without 1/dt^2), and ends at 11.9 and 37.3 um.  Its nearly singular Hessian in u
  makes each QP about 15x slower (85 against 5 ms).  Both readings are available.
- The stopping rule: the rms of dz* (um, over u and p) below ``step_tolerance_um``, or
  ``max_iterations`` trials.  dp* contains y_k - p_k, which stays at the level of the measurement
  noise, so with a noisy process the rule fires only for a tolerance above that level.

The QP is solved by OSQP in micrometres (objective divided by Q_a 1e-12), in condensed form
(see :meth:`OBILC.step`), set up once; later iterations only update q, the bounds and (for a
non-constant F) the values of P, with warm start.  Every status is checked: a failed QP raises :class:`ILCSolveError` after its iteration
is recorded, so a campaign keeps what it has logged.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import osqp
import scipy.sparse as sp
from numpy.typing import NDArray

from ddtp.errors import ArgumentError, DdtpError
from ddtp.ilc.gradients import GradientModel, check_rate
from ddtp.ilc.settings import ILCSettings
from ddtp.status import SolverStatus

FloatArray = NDArray[np.float64]
UM = 1e6
_OK = (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE)


class ILCSolveError(DdtpError):
    """The QP (3.10) of an iteration did not solve (status in the message)."""

    exit_code = 4


@dataclass
class IterationRecord:
    """One SQP step: the trial it used and what the QP did."""

    k: int
    rms_um: float  # rms of ||y_k(i) - Xi(i)|| over i
    max_um: float
    eta: float
    dz_rms_um: float
    jacobian_s: float
    qp_s: float
    qp_iterations: int
    status: SolverStatus  # converged: OSQP solved the QP (3.10), accurately or not (message says which)
    message: str  # OSQP's own status ("solved", "solved inaccurate", "primal infeasible", ...)


def _difference(m: int, order: int) -> sp.csr_matrix:
    d = sp.identity(m, format="csr")
    for _ in range(order):
        d = (d[1:] - d[:-1]).tocsr()
    return d


def _padding(n: int, pad: int) -> sp.csr_matrix:
    """E (n + 2 pad, n): pad copies of u(0), u, pad copies of u(n-1)."""
    rows = np.arange(n + 2 * pad)
    cols = np.clip(rows - pad, 0, n - 1)
    return sp.csr_matrix((np.ones(len(rows)), (rows, cols)), shape=(n + 2 * pad, n))


def rms_error_um(y: FloatArray, target: FloatArray) -> float:
    """rms over samples of the distance ||y(i) - Xi(i)|| (Fig. 3.1's e_i), micrometres."""
    return float(np.sqrt(np.mean(np.sum((np.asarray(y) - target) ** 2, axis=1))) * UM)


class OBILC:
    """The learning policy (3.2): state x = (u, p, lambda, sigma), update T (3.11), output q(x) = u.

    Use :func:`init` (or this constructor), run :attr:`input` on the process, pass the measured
    output to :meth:`step`, run what it returns, and repeat until :attr:`done`.  Where the
    measurement comes from (the twin, a model, a file, a real machine) is the caller's affair.
    """

    def __init__(
        self,
        target: FloatArray,
        model: GradientModel,
        settings: ILCSettings,
        u0: FloatArray | None = None,
    ) -> None:
        s = settings
        self.settings = s
        self.target = self._check_target(np.asarray(target, dtype=float), s)
        n = len(self.target)
        check_rate(model, s.rate_hz)
        self.model = model
        u = self.target.copy() if u0 is None else np.asarray(u0, dtype=float)
        if u.shape != self.target.shape or not np.all(np.isfinite(u)):
            raise ArgumentError("u0", f"the initial input must be finite with shape {self.target.shape}, got {u.shape}")
        self._check_workspace(u, s, "u0", "the initial input")
        self.n = n
        self.u = u
        self.p: FloatArray | None = None
        self.lam: FloatArray | None = None
        self.k = 0
        self.history: list[IterationRecord] = []
        self.converged = False
        self.workspace_solves = 0  # QPs re-solved with the workspace rows (3.10d)
        self._build_operators()

    # ---------------------------------------------------------------------------- checks ----
    @staticmethod
    def _check_workspace(xy: FloatArray, s: ILCSettings, key: str, what: str) -> None:
        x0, x1, y0, y1 = s.workspace_m
        bad = (xy[:, 0] < x0) | (xy[:, 0] > x1) | (xy[:, 1] < y0) | (xy[:, 1] > y1)
        if np.any(bad):
            i = int(np.argmax(bad))
            raise ArgumentError(
                key,
                f"{what} leaves the workspace x [{x0}, {x1}], y [{y0}, {y1}] m at sample {i}: "
                f"({xy[i, 0]:.4f}, {xy[i, 1]:.4f}) m",
            )

    @classmethod
    def _check_target(cls, target: FloatArray, s: ILCSettings) -> FloatArray:
        if target.ndim != 2 or target.shape[1] != 2 or len(target) < 8 or not np.all(np.isfinite(target)):
            raise ArgumentError("target", f"the target must be a finite (N >= 8, 2) array, got shape {target.shape}")
        cls._check_workspace(target, s, "target", "the target")
        v = np.abs(np.diff(target, axis=0)) * s.rate_hz
        if v.max() > s.v_max_m_s * (1 + 1e-9):
            i = int(np.argmax(v.max(axis=1)))
            raise ArgumentError(
                "target", f"the target moves at {v.max():.3f} m/s at sample {i}, above v_max {s.v_max_m_s} m/s"
            )
        return target

    # -------------------------------------------------------------------------- operators ----
    def _build_operators(self) -> None:
        s, n = self.settings, self.n
        dt = 1.0 / s.rate_hz
        d2 = _difference(n, 2)
        w = (s.r_a / s.q_a) * (1.0 if s.regularise_per_sample else dt**-4)
        self._w = w
        self._lap = sp.block_diag([d2.T @ d2, d2.T @ d2], format="csc")  # L'L on the lifted u
        e = _padding(n, s.rest_padding)
        rows, lims = [], []
        pad = s.rest_padding
        boundary = {1: s.v_max_m_s, 2: s.boundary_a_max_m_s2, 3: np.inf}
        for order, lim in ((1, s.v_max_m_s), (2, s.a_max_m_s2), (3, s.j_max_m_s3)):
            dpad = _difference(n + 2 * pad, order) @ e
            # row i of the padded difference spans samples i .. i + order of the padded input;
            # it is interior (3.12d-f) when all of them are u(0) .. u(N-1), else a rest transition
            first = np.arange(dpad.shape[0])
            interior = (first >= pad) & (first + order <= pad + n - 1)
            keep = interior | np.isfinite(boundary[order])
            rows.append(dpad[keep])
            lim_rows = np.where(interior, lim, boundary[order])[keep]
            lims.append(lim_rows * dt**order * UM)
        dops = sp.vstack(rows, format="csr")
        self._diff = sp.block_diag([dops, dops], format="csc")
        self._diff_lim = np.concatenate(lims * 2)
        self._reg = (2.0 * w * self._lap).tocsc()
        self._qp_pattern: tuple[sp.csc_matrix, NDArray[np.int64], NDArray[np.int64]] | None = None
        self._solvers: dict[bool, osqp.OSQP] = {}

    def _lift(self, xy: FloatArray) -> FloatArray:
        return np.concatenate([xy[:, 0], xy[:, 1]]) * UM

    def _unlift(self, v: FloatArray) -> FloatArray:
        return np.column_stack([v[: self.n], v[self.n :]]) / UM

    def _hessian(self, f: sp.csc_matrix) -> sp.csc_matrix:
        """P = 2 (F'F + w L'L), upper triangle, on a pattern fixed at the first iteration."""
        full = (2.0 * (f.T @ f) + self._reg).tocsc()
        if self._qp_pattern is None:
            # the structural pattern (all stored entries set to one): a value that is exactly zero at
            # the first iteration must not drop its position from the pattern for good
            ones = f.copy()
            ones.data = np.ones_like(ones.data)
            reg = self._reg.copy()
            reg.data = np.ones_like(reg.data)
            pat = sp.triu(ones.T @ ones + reg, format="csc")
            pat.sort_indices()
            coo = pat.tocoo()
            order = np.lexsort((coo.row, coo.col))
            self._qp_pattern = (pat, coo.row[order], coo.col[order])
        pat, r, c = self._qp_pattern
        out = pat.copy()
        out.data = np.asarray(full[r, c]).ravel() if full.nnz else np.zeros(len(r))
        return out

    # ------------------------------------------------------------------------------ step ----
    @property
    def input(self) -> FloatArray:
        """q(x_k): the input to run in the next trial, (N, 2) metres."""
        return self.u.copy()

    @property
    def done(self) -> bool:
        return self.converged or self.k >= self.settings.max_iterations

    def _solve(
        self,
        f: sp.csc_matrix,
        p_mat: sp.csc_matrix,
        q: FloatArray,
        lo: FloatArray,
        hi: FloatArray,
        w_lo: FloatArray,
        w_hi: FloatArray,
        with_workspace: bool,
    ) -> Any:
        s = self.settings
        a = sp.vstack([self._diff, f], format="csc") if with_workspace else self._diff
        if with_workspace:
            lo, hi = np.concatenate([lo, w_lo]), np.concatenate([hi, w_hi])
        solver = self._solvers.get(with_workspace)
        if solver is None:
            solver = osqp.OSQP()
            solver.setup(
                p_mat,
                q,
                a,
                lo,
                hi,
                verbose=False,
                polishing=False,
                warm_starting=True,
                eps_abs=s.osqp_eps_abs,
                eps_rel=s.osqp_eps_rel,
                max_iter=s.osqp_max_iterations,
            )
            self._solvers[with_workspace] = solver
        elif self.model.constant:
            solver.update(q=q, l=lo, u=hi)
        else:
            solver.update(q=q, l=lo, u=hi, Px=p_mat.data, **({"Ax": a.data} if with_workspace else {}))
        return solver.solve(raise_error=False)

    def step(self, y: FloatArray) -> FloatArray:
        """One SQP step (Algorithm 1, lines 3-6) from the measured output y_k of :attr:`input`.

        The QP (3.10) is solved in condensed form: (3.10b) eliminates dp, so that
        p_k + dp = y_k + F du and the objective is ||y_k + F du - Xi||^2 + w ||L (u_k + du)||^2
        (micrometres), the same QP in du alone, with a positive definite Hessian 2 (F'F + w L'L).
        The workspace rows (3.10d) are added only if the solution without them leaves W (an
        inactive constraint changes nothing); the result is then re-solved with them.

        Returns the next input u_{k+1} (N, 2), metres.
        """
        s = self.settings
        y = np.asarray(y, dtype=float)
        if y.shape != self.target.shape or not np.all(np.isfinite(y)):
            raise ArgumentError(
                "y", f"the measured output must be finite with shape {self.target.shape}, got {y.shape}"
            )
        if self.p is None:
            self.p = y.copy()
        self.k += 1
        eta = s.eta(self.k)
        t0 = time.perf_counter()
        f = self.model.jacobian(self.u)
        t1 = time.perf_counter()
        u_l, p_l, y_l, xi_l = self._lift(self.u), self._lift(self.p), self._lift(y), self._lift(self.target)
        p_mat = self._hessian(f) if (not self.model.constant or self._qp_pattern is None) else self._p_const
        if self.model.constant:
            self._p_const = p_mat
        q = 2.0 * (f.T @ (y_l - xi_l)) + self._reg @ u_l
        x0, x1, y0, y1 = s.workspace_m
        w_lo = np.concatenate([np.full(self.n, x0), np.full(self.n, y0)]) * UM - y_l
        w_hi = np.concatenate([np.full(self.n, x1), np.full(self.n, y1)]) * UM - y_l
        du_now = self._diff @ u_l
        lo, hi = -self._diff_lim - du_now, self._diff_lim - du_now
        res = self._solve(f, p_mat, q, lo, hi, w_lo, w_hi, with_workspace=False)
        ok = res.info.status_val in [int(v) for v in _OK] and res.x is not None and np.all(np.isfinite(res.x))
        if ok:
            move = f @ np.asarray(res.x)
            if np.any(move < w_lo - 1e-6) or np.any(move > w_hi + 1e-6):
                self.workspace_solves += 1
                res = self._solve(f, p_mat, q, lo, hi, w_lo, w_hi, with_workspace=True)
                ok = res.info.status_val in [int(v) for v in _OK] and res.x is not None and np.all(np.isfinite(res.x))
        t2 = time.perf_counter()
        message = str(res.info.status)
        rec = IterationRecord(
            k=self.k,
            rms_um=rms_error_um(y, self.target),
            max_um=float(np.max(np.linalg.norm(y - self.target, axis=1)) * UM),
            eta=eta,
            dz_rms_um=float("nan"),
            jacobian_s=t1 - t0,
            qp_s=t2 - t1,
            qp_iterations=int(res.info.iter),
            status=SolverStatus.CONVERGED if ok else SolverStatus.QP_FAILED,
            message=message,
        )
        if not ok:
            self.history.append(rec)
            raise ILCSolveError(f"the QP (3.10) of iteration {self.k} did not solve: OSQP {message}")
        du = np.asarray(res.x, dtype=float)
        dp = f @ du + (y_l - p_l)  # (3.10b)
        dz = np.concatenate([du, dp])
        rec.dz_rms_um = float(np.sqrt(np.mean(dz**2)))
        self.history.append(rec)
        self.u = self.u + eta * self._unlift(du)
        self.p = self.p + eta * self._unlift(dp)
        self.lam = np.asarray(res.y, dtype=float)
        self.converged = rec.dz_rms_um < s.step_tolerance_um
        return self.input

    def summary(self) -> dict[str, Any]:
        h = self.history
        return {
            "iterations": self.k,
            "converged": self.converged,
            "jacobian_s_median": float(np.median([r.jacobian_s for r in h])) if h else None,
            "qp_s_median": float(np.median([r.qp_s for r in h])) if h else None,
        }


def init(target: FloatArray, model: GradientModel, settings: ILCSettings, u0: FloatArray | None = None) -> OBILC:
    """Start an OB-ILC run: the policy whose :attr:`OBILC.input` is the first trial's input
    (``u0``, or the target itself, the non-optimised input)."""
    return OBILC(target, model, settings, u0)
