"""Reference solver of stage 2 (2.10) for one axis: the same problem in CasADi, solved by IPOPT.

:func:`ddtp.optim.stage2.solve_axis` solves (2.10) with a Gauss-Newton SQP written for it.  To
judge that solver, this module states the SAME problem (:class:`~ddtp.optim.stage2.AxisProblem`,
micrometres) as an NLP for IPOPT, with the network written out as CasADi operations:

    min_{r, s_t, s_v, s_a}  sum_i (gamma_i - Xi_bar_i)^2
                            + rho_tol sum s_t + rho_lim (sum s_v + sum s_a)           (2.10a)
    s.t.  gamma = f_nlm(windows of r)  (front padding r_0, tail holding r_{n-1})       (2.10b)
          |gamma_i - Xi_bar_i| <= mu + s_t,i                                           (2.10c)
          lo <= gamma_i <= hi                           (hard)                         (2.10d)
          |d gamma_i| <= v_out + s_v,i,  |d2 gamma_i| <= a_out + s_a,i                 (2.10e, f)
          |D1 r| <= v_in,  |D2 r| <= a_in               (hard, the machine's input limits)
          s >= 0.

As the thesis remarks for (2.10c), the tolerance is an exact L1 penalty written with slacks; the
output limits (2.10e, f) are treated the same way, as in the SQP.  At the optimum every slack
equals its violation max(0, |.| - bound), so the objective above is exactly
:meth:`AxisProblem.merit` at any point that obeys the workspace (whose L1 penalty in ``merit``
is then zero).  The input difference operators are those of
:func:`ddtp.optim.stage2.input_difference_operators` (at rest before the start, held after the
end).

Two equivalent statements (``formulation``):

* ``"condensed"``: variables r and the slacks, gamma(r) substituted everywhere (it then appears
  in seven constraint blocks, each carrying the dense band of J = dgamma/dr);
* ``"lifted"`` (default): gamma is a variable z too, with z = f_nlm(r) as n + tail equality
  constraints and the workspace as bounds on z.  Same optimum, J appears once, and the objective
  is quadratic in z; at full size (h = 200, 117k weights, 420 outputs) an IPOPT iteration is
  6-9x faster than in the condensed form (0.19 vs 1.2 s exact, 0.21 vs 1.85 s L-BFGS, 2 cores).

Fair configuration:

* same instance, same units (um), same start: the input projected onto the input limits
  (:func:`ddtp.optim.stage2.project_inputs`) unless ``r_init_um`` is given, and the slacks (and
  z) at their optimal values for that input;
* the network is the checkpoint's weights in float64, batched (one ``mtimes`` per layer over all
  windows), not expanded to scalar graphs;
* derivatives (``derivatives="structured"``, default): window k feeds only gamma_k, so ONE
  reverse sweep of the network gives every window's gradient, scattered onto r's columns to
  form J; the constraint Jacobian, objective gradient and Hessian of the Lagrangian are then
  assembled from J and the (linear) rest.  CasADi's own AD (``derivatives="ad"``) gives the same
  values (tested) but colours J's band into ~h forward sweeps: 5 (L-BFGS) to 20 s (exact) per
  iteration at full size (condensed form);
* ``hessian="exact"``: the exact Hessian of the Lagrangian.  LeakyReLU has zero curvature almost
  everywhere, so it is 2 J^T J (condensed) or the constant 2 I on z (lifted), exactly what
  CasADi's AD computes as well, and the Gauss-Newton model the SQP uses; ``"limited-memory"`` is
  IPOPT's L-BFGS, the usual choice when second derivatives are costly;
* IPOPT with MUMPS, ``tol`` 1e-8, otherwise its defaults except ``bound_relax_factor`` 0: by
  default IPOPT relaxes every bound by 1e-8 of its size, which leaves the input limits violated
  by ~1e-6 um, and the machine's guard (:mod:`ddtp.plant.limits`) has no tolerance (the SQP's
  QPs keep them exactly);
* the result is scored by the same function as the SQP's: ``ap.merit`` of the torch model's
  gamma at IPOPT's input (float32; where an L1-penalised limit is active, the float32/float64
  difference of the network, ~1e-5 um, costs rho_lim times as much in the score; IPOPT's own
  float64 value is in the stats).

Caveat, measured on toy networks: the network is only piecewise smooth, and IPOPT (which assumes
C^2) sometimes cycles near the kinks and stops at ``max_iter`` or in restoration; the status is
reported as such, never called a success.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np
import scipy.sparse as sp

from ddtp.model.ann import AxisANN
from ddtp.model.sensitivity import window_index
from ddtp.optim.stage2 import UM, AxisProblem, AxisSolution, FloatArray, input_difference_operators, project_inputs
from ddtp.status import from_ipopt

FORMULATIONS = ("lifted", "condensed")
DERIVATIVES = ("structured", "ad")
HESSIANS = ("exact", "limited-memory")


def casadi_network(model: AxisANN) -> Callable[[ca.MX], ca.MX]:
    """gamma (1, n_out) in um as a CasADi expression of the raw windows W (h, n_out) in um.

    Column k of W is the window r_{k-h} .. r_{k-1} (oldest first).  The features are
    (W - W[h-1, :]) / input_scale, the network's output is scaled back and the latest input added,
    exactly as :func:`ddtp.model.sensitivity.output_and_jacobian`, but in float64.
    """
    h = model.spec.history
    slope = float(model.spec.negative_slope)
    state = {k: v.detach().cpu().double().numpy() for k, v in model.net.state_dict().items()}
    linears = sorted({k.rsplit(".", 1)[0] for k in state}, key=lambda k: int(k.split(".")[-1]))
    layers = [(ca.DM(state[f"{k}.weight"]), ca.DM(state[f"{k}.bias"])) for k in linears]
    inv = ca.DM(1.0 / (np.asarray(model.scaling.input_scale_m, dtype=float) * UM))  # 1/um
    out_scale = float(model.scaling.output_scale_m) * UM
    out_mean = float(model.scaling.output_mean_m) * UM

    def gamma(w: ca.MX) -> ca.MX:
        if w.size1() != h:
            raise ValueError(f"windows have {w.size1()} rows, the model's history is {h}")
        cols = w.size2()
        last = w[h - 1, :]
        x = (w - ca.repmat(last, h, 1)) * ca.repmat(inv, 1, cols)
        for k, (wk, bk) in enumerate(layers):
            x = ca.mtimes(wk, x) + ca.repmat(bk, 1, cols)
            if k < len(layers) - 1:
                x = ca.fmax(x, slope * x)
        return x * out_scale + out_mean + last

    return gamma


class _IterationRecorder(ca.Callback):
    """IPOPT's iteration callback: wall time, IPOPT's objective and the input r at each iterate."""

    def __init__(self, nx: int, ng: int, t0: list[float], n_r: int) -> None:
        ca.Callback.__init__(self)
        self.nx, self.ng, self.t0, self.n_r = nx, ng, t0, n_r
        self.history: list[tuple[float, float]] = []
        self.inputs: list[FloatArray] = []
        self.construct("ddtp_ipopt_iterations", {})

    def get_n_in(self) -> int:
        return ca.nlpsol_n_out()

    def get_n_out(self) -> int:
        return 1

    def get_name_in(self, i: int) -> str:
        return ca.nlpsol_out(i)

    def get_name_out(self, i: int) -> str:
        return "ret"

    def get_sparsity_in(self, i: int) -> ca.Sparsity:
        n = ca.nlpsol_out(i)
        if n in ("x", "lam_x"):
            return ca.Sparsity.dense(self.nx)
        if n in ("g", "lam_g"):
            return ca.Sparsity.dense(self.ng)
        if n == "f":
            return ca.Sparsity.dense(1)
        return ca.Sparsity(0, 0)

    def eval(self, arg: list[ca.DM]) -> list[ca.DM]:
        self.history.append((time.perf_counter() - self.t0[0], float(arg[ca.nlpsol_out().index("f")])))
        self.inputs.append(np.asarray(arg[ca.nlpsol_out().index("x")], dtype=float).ravel()[: self.n_r].copy())
        return [ca.DM(0)]


def _scored_history(ap: AxisProblem, recorder: _IterationRecorder) -> list[tuple[float, float]]:
    """Every iterate scored as the SQP is scored (:meth:`AxisProblem.merit` of the torch model); an
    iterate outside the machine's input limits (hard constraints, which IPOPT's interior iterates
    may not yet meet) scores infinity."""
    di1, di2 = input_difference_operators(ap.n)
    out = []
    for (t, _), r in zip(recorder.history, recorder.inputs):
        ok = np.all(np.abs(di1 @ r) <= ap.v_in_um * (1 + 1e-9) + 1e-9) and np.all(
            np.abs(di2 @ r) <= ap.a_in_um * (1 + 1e-9) + 1e-9
        )
        g, _ = ap.gamma(r, jacobian=False)
        out.append((t, ap.merit(g, r) if ok else float("inf")))
    return out


def _scatter_jacobian(n: int, n_out: int, h: int, grad_w: ca.MX) -> ca.MX:
    """J = dgamma/dr (n_out, n), sparse with the band of :func:`window_index`, from the windows'
    gradients ``grad_w`` (h, n_out): J[k, idx[k, j]] += grad_w[j, k] (the clipped positions of
    the front padding and the tail add up)."""
    idx = window_index(n, n_out, h)
    rows, cols = np.repeat(np.arange(n_out), h), idx.ravel()
    pattern = sp.csc_matrix((np.ones(len(rows)), (rows, cols)), shape=(n_out, n))
    pattern.sum_duplicates()
    pattern.sort_indices()
    position = sp.csc_matrix(
        (np.arange(1, pattern.nnz + 1, dtype=float), pattern.indices, pattern.indptr), shape=(n_out, n)
    )
    nz = np.asarray(position[rows, cols]).ravel().astype(np.int64) - 1
    # vec(grad_w) is column-major: entry j + h k is window k's position j, the order of rows/cols
    scatter = sp.csc_matrix((np.ones(len(rows)), (nz, np.arange(len(rows)))), shape=(pattern.nnz, h * n_out))
    sparsity = ca.Sparsity(n_out, n, pattern.indptr.tolist(), pattern.indices.tolist())
    return ca.MX(sparsity, ca.mtimes(ca.DM(scatter), ca.vec(grad_w)))


@dataclass
class Stage2Nlp:
    """One axis of (2.10) as a CasADi NLP: variables x = [r, (z,) s_t, s_v, s_a], bounds, and
    the derivative functions IPOPT is handed (empty for ``derivatives="ad"``)."""

    formulation: str
    x: ca.MX
    f: ca.MX
    g: ca.MX
    r: ca.MX
    gamma: ca.MX  # f_nlm(r), (n_out, 1)
    lbx: FloatArray
    ubx: FloatArray
    lbg: FloatArray
    ubg: FloatArray
    derivatives: dict[str, ca.Function] = field(default_factory=dict)

    def start(self, ap: AxisProblem, r0_um: FloatArray) -> FloatArray:
        """x0 for the input r0: z = gamma(r0) and every slack at its optimum max(0, violation)."""
        g0 = np.asarray(ca.Function("gamma0", [self.r], [self.gamma])(r0_um), dtype=float).ravel()
        e0 = g0 - ap.target_um
        parts = (
            [r0_um]
            + ([g0] if self.formulation == "lifted" else [])
            + [
                np.maximum(np.abs(e0) - ap.tol_um, 0.0),
                np.maximum(np.abs(np.diff(g0)) - ap.v_out_um, 0.0),
                np.maximum(np.abs(np.diff(g0, 2)) - ap.a_out_um, 0.0),
            ]
        )
        return np.concatenate(parts)


def build_nlp(ap: AxisProblem, formulation: str = "lifted", derivatives: str = "structured") -> Stage2Nlp:
    """(2.10) for one axis as a CasADi NLP (module docstring)."""
    if formulation not in FORMULATIONS:
        raise ValueError(f"formulation must be one of {FORMULATIONS}, not {formulation!r}")
    if derivatives not in DERIVATIVES:
        raise ValueError(f"derivatives must be one of {DERIVATIVES}, not {derivatives!r}")
    n, no, h = ap.n, ap.n_out, ap.model.spec.history
    nv, na = no - 1, no - 2
    inf = np.inf
    net = casadi_network(ap.model)
    w_sym = ca.MX.sym("w", h, no)
    gamma_w = net(w_sym)  # (1, no)
    r = ca.MX.sym("r", n)
    s_t, s_v, s_a = ca.MX.sym("s_t", no), ca.MX.sym("s_v", nv), ca.MX.sym("s_a", na)
    z = ca.MX.sym("z", no) if formulation == "lifted" else None
    x = ca.vertcat(r, *([z] if z is not None else []), s_t, s_v, s_a)
    nx = x.size1()
    idx = window_index(n, no, h)  # (no, h): row-major = columns of W
    w = ca.reshape(r[idx.ravel().tolist()], h, no)
    gamma = ca.Function("gamma_of_windows", [w_sym], [gamma_w.T])(w)  # (no, 1)

    # f and g as functions of x and a stand-in gp for gamma(r): both are (at most) quadratic in
    # (x, gp) and g is linear, so all curvature the network could add is its own (zero a.e.)
    gp = ca.MX.sym("gamma", no)
    y = z if z is not None else gp  # the output the objective sees
    e = y - ca.DM(ap.target_um)
    di1, di2 = input_difference_operators(n)
    e1 = sp.diags([-np.ones(nv), np.ones(nv)], [0, 1], shape=(nv, no), format="csc")
    e2 = sp.diags([np.ones(na), -2 * np.ones(na), np.ones(na)], [0, 1, 2], shape=(na, no), format="csc")
    d1y, d2y = ca.mtimes(ca.DM(e1), y), ca.mtimes(ca.DM(e2), y)
    f_e = ca.sumsqr(e) + ap.rho_tol * ca.sum1(s_t) + ap.rho_lim * (ca.sum1(s_v) + ca.sum1(s_a))
    if ap.w_in > 0:  # the input smoothness term of ddtp.optim.stage2 (quadratic in r)
        f_e = f_e + ap.w_in * ca.sumsqr(ca.mtimes(ca.DM(di2), r))
    parts = [  # (expression, lower, upper)
        (e - s_t, -inf, ap.tol_um),
        (e + s_t, -ap.tol_um, inf),
        (d1y - s_v, -inf, ap.v_out_um),
        (d1y + s_v, -ap.v_out_um, inf),
        (d2y - s_a, -inf, ap.a_out_um),
        (d2y + s_a, -ap.a_out_um, inf),
        (ca.mtimes(ca.DM(di1), r), -ap.v_in_um, ap.v_in_um),
        (ca.mtimes(ca.DM(di2), r), -ap.a_in_um, ap.a_in_um),
    ]
    if z is not None:
        parts.insert(0, (z - gp, 0.0, 0.0))
        y_lo, y_hi = np.full(no, ap.lo_um), np.full(no, ap.hi_um)
        lbx = np.concatenate([np.full(n, -inf), y_lo, np.zeros(no + nv + na)])
        ubx = np.concatenate([np.full(n, inf), y_hi, np.full(no + nv + na, inf)])
    else:
        parts.append((gp, ap.lo_um, ap.hi_um))
        lbx = np.concatenate([np.full(n, -inf), np.zeros(no + nv + na)])
        ubx = np.full(nx, inf)
    g_e = ca.vertcat(*(q[0] for q in parts))
    lbg = np.concatenate([np.full(q[0].size1(), q[1]) for q in parts])
    ubg = np.concatenate([np.full(q[0].size1(), q[2]) for q in parts])
    f, g = ca.substitute([f_e, g_e], [gp], [gamma])  # graph substitution: f (lifted) needs no network

    funcs: dict[str, ca.Function] = {}
    if derivatives == "structured":
        # one call gives gamma and all windows' gradients (one forward, one reverse sweep)
        net_grad = ca.Function("gamma_and_grad_of_windows", [w_sym], [gamma_w.T, ca.gradient(ca.sum2(gamma_w), w_sym)])
        gamma_d, grad_w = net_grad(w)
        jx = ca.horzcat(_scatter_jacobian(n, no, h, grad_w), ca.MX(no, nx - n))  # dgamma/dx
        lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", g_e.size1())
        gf_x, gf_g = ca.gradient(f_e, x), ca.gradient(f_e, gp)
        grad_f, jac_g, hess = gf_x, ca.jacobian(g_e, x), ca.jacobian(gf_x, x)
        if ca.depends_on(f_e, gp):  # condensed: chain rule through J
            grad_f = grad_f + ca.mtimes(jx.T, gf_g)
            cross = ca.mtimes(ca.jacobian(gf_x, gp), jx)
            hess = hess + cross + cross.T + ca.mtimes(ca.mtimes(jx.T, ca.jacobian(gf_g, gp)), jx)
        jac_g = jac_g + ca.mtimes(ca.jacobian(g_e, gp), jx)  # g is linear in gp
        f_d, g_d, grad_f, jac_g, hess = ca.substitute([f_e, g_e, grad_f, jac_g, ca.triu(lam_f * hess)], [gp], [gamma_d])
        p = ca.MX.sym("p", 0)
        funcs = {
            "grad_f": ca.Function("nlp_grad_f", [x, p], [f_d, grad_f], ["x", "p"], ["f", "grad_f_x"]),
            "jac_g": ca.Function("nlp_jac_g", [x, p], [g_d, jac_g], ["x", "p"], ["g", "jac_g_x"]),
            "hess_lag": ca.Function(
                "nlp_hess_l", [x, p, lam_f, lam_g], [hess], ["x", "p", "lam_f", "lam_g"], ["triu_hess_gamma_x_x"]
            ),
        }
    return Stage2Nlp(
        formulation=formulation, x=x, f=f, g=g, r=r, gamma=gamma, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg, derivatives=funcs
    )


def solve_axis_ipopt(
    ap: AxisProblem,
    hessian: str = "limited-memory",
    max_iter: int = 3000,
    max_cpu_time_s: float = 600.0,
    r_init_um: FloatArray | None = None,
    *,
    formulation: str = "lifted",
    derivatives: str = "structured",
    ipopt_options: dict[str, Any] | None = None,
) -> AxisSolution:
    """Solve one axis of (2.10) with IPOPT (module docstring); scored by ``ap.merit`` (torch).

    ``ipopt_options`` override the IPOPT options set here (e.g. ``{"bound_relax_factor": 1e-8}``
    for IPOPT's default relaxation of the hard constraints).  ``stats["solve_s"]`` is IPOPT's
    wall time (the SQP's counterpart); building the CasADi graph is ``stats["build_s"]``.
    """
    if hessian not in HESSIANS:
        raise ValueError(f"hessian must be one of {HESSIANS}, not {hessian!r}")
    t_build = time.perf_counter()
    n = ap.n
    r0 = project_inputs(ap, ap.r_init_um.copy()) if r_init_um is None else np.asarray(r_init_um, dtype=float).copy()
    nlp = build_nlp(ap, formulation, derivatives)
    nx = nlp.x.size1()
    x0 = nlp.start(ap, r0)
    gamma_fn = ca.Function("gamma", [nlp.r], [nlp.gamma])

    t0 = [0.0]
    recorder = _IterationRecorder(nx, nlp.g.size1(), t0, n)
    derivative_fns = dict(nlp.derivatives)
    if hessian != "exact":
        derivative_fns.pop("hess_lag", None)
    opts: dict[str, Any] = {
        "ipopt": {
            "hessian_approximation": hessian,
            "linear_solver": "mumps",
            "print_level": 0,
            "tol": 1e-8,
            "max_iter": int(max_iter),
            "max_cpu_time": float(max_cpu_time_s),
            "sb": "yes",
            "bound_relax_factor": 0.0,
            **(ipopt_options or {}),
        },
        "print_time": False,
        "iteration_callback": recorder,
        **derivative_fns,
    }
    solver = ca.nlpsol("stage2_ipopt", "ipopt", {"x": nlp.x, "f": nlp.f, "g": nlp.g}, opts)
    build_s = time.perf_counter() - t_build

    t0[0] = time.perf_counter()
    sol = solver(x0=x0, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg)
    solve_s = time.perf_counter() - t0[0]
    st = solver.stats()
    message = str(st.get("return_status", "unknown"))
    r_opt = np.asarray(sol["x"], dtype=float).ravel()[:n]

    g_torch, _ = ap.gamma(r_opt, jacobian=False)
    g_init, _ = ap.gamma(r0, jacobian=False)
    phi = ap.merit(g_torch, r_opt)
    g_ca = np.asarray(gamma_fn(r_opt), dtype=float).ravel()
    return AxisSolution(
        r_m=r_opt / UM,
        gamma_m=g_torch / UM,
        objective=phi,
        status=from_ipopt(message),
        message=message,
        stats={
            "iterations": int(st.get("iter_count", -1)),
            "solve_s": solve_s,
            "build_s": build_s,
            "hessian": hessian,
            "formulation": formulation,
            "derivatives": derivatives,
            "objective_initial_um2": ap.merit(g_init, r0),
            "objective_um2": phi,
            "objective_ipopt_um2": float(sol["f"]),  # slack form, float64 CasADi network
            "objective_casadi_merit_um2": ap.merit(g_ca, r_opt),
            "gamma_float32_vs_float64_um": float(np.max(np.abs(g_torch - g_ca))),
            "history": _scored_history(ap, recorder),  # (wall s, the SQP's merit) per iterate: one scoring for both
            "history_ipopt": recorder.history,  # (wall s, IPOPT's own f) per iterate
            "inf_pr": list(st.get("iterations", {}).get("inf_pr", [])),
            # where the time goes: CasADi's evaluations of the NLP's functions vs IPOPT itself
            **{f"{k[7:]}_s": float(v) for k, v in st.items() if k.startswith("t_wall_")},
            **{k: int(v) for k, v in st.items() if k.startswith("n_call_")},
        },
    )
