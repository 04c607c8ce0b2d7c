"""The IPOPT (CasADi) reference of stage 2 (2.10), and the SQP against it on a small instance."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from conftest import EXACT_SQP, TOY_H, toy_problem
from ddtp.model.sensitivity import window_index
from ddtp.optim.stage2 import AxisProblem, input_difference_operators, solve_axis
from ddtp.optim.stage2_ipopt import build_nlp, casadi_network, solve_axis_ipopt
from ddtp.status import SolverStatus


@pytest.fixture(scope="module")
def ap() -> AxisProblem:
    return toy_problem()


@pytest.fixture(scope="module")
def ours(ap):
    return solve_axis(ap, EXACT_SQP)


@pytest.fixture(scope="module", params=["lifted", "condensed"])
def ipopt_exact(request, ap):
    return solve_axis_ipopt(ap, hessian="exact", formulation=request.param)


@pytest.fixture(scope="module")
def ipopt_lbfgs(ap):
    return solve_axis_ipopt(ap, hessian="limited-memory")


def hard_violation(ap: AxisProblem, r_m: np.ndarray, gamma_m: np.ndarray) -> float:
    """Largest violation (um) of the hard constraints: workspace and the input limits."""
    r, g = r_m * 1e6, gamma_m * 1e6
    d1, d2 = input_difference_operators(ap.n)
    return float(
        max(
            np.max(ap.lo_um - g),
            np.max(g - ap.hi_um),
            np.max(np.abs(d1 @ r)) - ap.v_in_um,
            np.max(np.abs(d2 @ r)) - ap.a_in_um,
        )
    )


def test_casadi_network_matches_torch_model(ap):
    rng = np.random.default_rng(1)
    r = np.cumsum(rng.normal(0.0, 30.0, ap.n))
    idx = window_index(ap.n, ap.n_out, TOY_H)
    w = ca.MX.sym("w", TOY_H, ap.n_out)
    f = ca.Function("f", [w], [casadi_network(ap.model)(w)])
    g_ca = np.asarray(f(ca.DM(r[idx].T)), dtype=float).ravel()
    g_torch, _ = ap.gamma(r, jacobian=False)
    assert g_ca.shape == (ap.n_out,)
    np.testing.assert_allclose(g_ca, g_torch, atol=1e-3)
    # the nonlinear part is not negligible, so the agreement is not just the FIR's
    lin = toy_problem(nonlinear=0.0)
    assert np.max(np.abs(lin.gamma(r, jacobian=False)[0] - g_torch)) > 1.0


@pytest.mark.parametrize("formulation", ["lifted", "condensed"])
def test_structured_derivatives_match_casadi_ad(ap, formulation):
    """The Jacobian, gradient and exact Hessian handed to IPOPT equal CasADi's AD of the same NLP."""
    ad, st = build_nlp(ap, formulation, "ad"), build_nlp(ap, formulation, "structured")
    nx, ng = ad.x.size1(), ad.g.size1()
    rng = np.random.default_rng(2)
    x = np.concatenate([np.cumsum(rng.normal(0.0, 40.0, ap.n)), rng.uniform(0.0, 50.0, nx - ap.n)])
    lam_f, lam_g = ca.MX.sym("lam_f"), ca.MX.sym("lam_g", ng)
    lag = lam_f * ad.f + ca.dot(lam_g, ad.g)
    ref = ca.Function(
        "ref",
        [ad.x, lam_f, lam_g],
        [ad.f, ad.g, ca.gradient(ad.f, ad.x), ca.jacobian(ad.g, ad.x), ca.hessian(lag, ad.x)[0]],
    )
    lf, lg = 0.7, rng.normal(size=ng)
    f0, g0, grad0, jac0, hess0 = (np.array(v) for v in ref(x, lf, lg))
    p = ca.DM(0, 1)
    f1, grad1 = (np.array(v) for v in st.derivatives["grad_f"](x, p))
    g1, jac1 = (np.array(v) for v in st.derivatives["jac_g"](x, p))
    triu = np.array(ca.DM(st.derivatives["hess_lag"](x, p, lf, lg)))
    assert np.array_equal(triu, np.triu(triu))
    np.testing.assert_allclose(f1, f0, rtol=1e-12)
    np.testing.assert_allclose(g1, g0, atol=1e-9)
    np.testing.assert_allclose(grad1, grad0, atol=1e-9)
    np.testing.assert_allclose(jac1, jac0, atol=1e-12)
    np.testing.assert_allclose(triu + np.triu(triu, 1).T, hess0, atol=1e-12)


def test_instance_is_hard(ap, ours):
    """The target cannot be followed within tol, and the input limits bind."""
    g, r = ours.gamma_m * 1e6, ours.r_m * 1e6
    assert np.max(np.abs(g - ap.target_um)) > 2 * ap.tol_um
    d1, d2 = input_difference_operators(ap.n)
    assert np.max(np.abs(d1 @ r)) > ap.v_in_um - 1e-3
    assert np.max(np.abs(d2 @ r)) > ap.a_in_um - 1e-3
    assert ours.stats["objective_initial_um2"] > 3 * ours.objective


def test_sqp_reaches_ipopt_exact_hessian(ap, ours, ipopt_exact):
    assert ipopt_exact.success, ipopt_exact.status
    assert ours.success, ours.status
    # IPOPT's own objective (slacks, float64) is ap.merit at its solution
    st = ipopt_exact.stats
    assert st["objective_initial_um2"] == pytest.approx(ours.stats["objective_initial_um2"])  # same start
    assert st["objective_ipopt_um2"] == pytest.approx(st["objective_casadi_merit_um2"], rel=1e-5)
    assert ours.objective <= 1.01 * ipopt_exact.objective + 1e-6 * ipopt_exact.objective
    for sol in (ours, ipopt_exact):
        assert hard_violation(ap, sol.r_m, sol.gamma_m) <= 1e-6
    assert len(st["history"]) == st["iterations"] + 1


def test_ipopt_limited_memory(ap, ours, ipopt_exact, ipopt_lbfgs):
    assert ipopt_lbfgs.success, ipopt_lbfgs.status
    assert ipopt_lbfgs.objective == pytest.approx(ipopt_exact.objective, rel=0.02)
    assert ours.objective <= 1.01 * ipopt_lbfgs.objective
    assert hard_violation(ap, ipopt_lbfgs.r_m, ipopt_lbfgs.gamma_m) <= 1e-6


def test_ipopt_start_and_hessian_option(ap):
    with pytest.raises(ValueError, match="hessian"):
        solve_axis_ipopt(ap, hessian="bfgs")
    # a given start is used as is; a hit iteration limit is reported, not called a success
    sol = solve_axis_ipopt(ap, hessian="exact", max_iter=3, r_init_um=np.zeros(ap.n))
    assert sol.status == SolverStatus.MAX_ITERATIONS and not sol.success
    assert sol.message == "Maximum_Iterations_Exceeded"  # IPOPT's own words beside it
    assert sol.stats["iterations"] == 3
    assert sol.stats["objective_initial_um2"] == pytest.approx(ap.merit(ap.gamma(np.zeros(ap.n), jacobian=False)[0]))
