"""Stage 2 (2.10): the ANN's banded Jacobian and the Gauss-Newton SQP's bookkeeping."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conftest import EXACT_SQP, TOY_H, toy_model, toy_problem
from ddtp.model.sensitivity import output_and_jacobian
from ddtp.optim.stage2 import solve_axis
from ddtp.status import SolverStatus


def test_jacobian_matches_finite_differences_and_is_causal():
    model = toy_model()
    rng = np.random.default_rng(3)
    r = 0.01 + np.cumsum(rng.normal(0.0, 2e-5, 60))
    tail = 4
    g, jac = output_and_jacobian(model, r, tail)
    assert jac.shape == (len(r) + tail, len(r))
    plain, _ = output_and_jacobian(model, r, tail, jacobian=False)
    np.testing.assert_allclose(g, plain, atol=1e-12)
    eps = 1e-7
    fd = np.empty_like(jac)
    for k in range(len(r)):
        rp, rm = r.copy(), r.copy()
        rp[k] += eps
        rm[k] -= eps
        fd[:, k] = (output_and_jacobian(model, rp, tail, False)[0] - output_and_jacobian(model, rm, tail, False)[0]) / (
            2 * eps
        )
    assert np.abs(fd - jac).max() < 2e-3 * np.abs(jac).max()
    # causal and banded: gamma_i depends on r_{i-h} .. r_{i-1} only (r_0 repeats before the start)
    for i in range(1, len(r)):
        assert np.all(jac[i, i:] == 0.0)
        assert np.all(jac[i, 1 : max(1, i - TOY_H)] == 0.0)
    # offset-free: shifting the whole input shifts every output by the same amount
    np.testing.assert_allclose(jac.sum(axis=1), 1.0, atol=1e-6)


def test_sqp_decreases_the_merit_and_keeps_the_input_limits():
    ap = toy_problem()
    sol = solve_axis(ap, EXACT_SQP)
    assert sol.success, sol.status
    phis = [phi for _, phi in sol.stats["history"]]
    assert all(b <= a + 1e-9 for a, b in zip(phis, phis[1:]))
    assert sol.objective < 0.5 * sol.stats["objective_initial_um2"]
    r = sol.r_m * 1e6
    d1 = np.diff(r)
    d2 = np.diff(np.concatenate([r[:1], r, r[-1:]]), 2)
    assert np.abs(d1).max() <= ap.v_in_um * (1 + 1e-6)
    assert np.abs(d2).max() <= ap.a_in_um * (1 + 1e-6)


def test_an_infeasible_qp_is_reported_not_used():
    # a workspace that the initial output already leaves: the QP (hard workspace) is infeasible
    ap = dataclasses.replace(toy_problem(), hi_um=100.0)
    sol = solve_axis(ap, EXACT_SQP)
    assert not sol.success
    assert sol.status == SolverStatus.QP_FAILED and "infeasible" in sol.message
    # nothing moved: the reported input is the (projected) start, not OSQP's garbage
    assert sol.stats["iterations"] == 1
    assert np.all(np.isfinite(sol.r_m))


def test_input_smoothness_term_smooths_the_input_and_is_scored():
    import pytest

    from ddtp.optim.stage2 import input_difference_operators

    rough_p = toy_problem()
    smooth_p = dataclasses.replace(rough_p, w_in=1.0)
    rough, smooth = solve_axis(rough_p, EXACT_SQP), solve_axis(smooth_p, EXACT_SQP)
    assert rough.success and smooth.success, (rough.status, smooth.status)
    d2 = input_difference_operators(rough_p.n)[1]
    energy = lambda sol: float(np.sum((d2 @ (sol.r_m * 1e6)) ** 2))  # noqa: E731
    assert energy(smooth) < 0.8 * energy(rough)
    # the SQP's merit history decreases with the term included, and the term is scored
    phis = [phi for _, phi in smooth.stats["history"]]
    assert all(b <= a + 1e-9 for a, b in zip(phis, phis[1:]))
    g, _ = smooth_p.gamma(smooth.r_m * 1e6, jacobian=False)
    assert smooth.objective == pytest.approx(smooth_p.merit(g, smooth.r_m * 1e6), rel=1e-9)
    assert smooth_p.merit(g, smooth.r_m * 1e6) > rough_p.merit(g)  # same output, plus w ||D2 r||^2 > 0
    with pytest.raises(ValueError, match="needs the input"):
        smooth_p.merit(g)


def test_smoothed_jacobian_is_the_mean_of_the_jacobians_it_samples():
    from ddtp.model.sensitivity import smoothed_jacobian

    model = toy_model()
    rng = np.random.default_rng(1)
    r = 0.01 + np.cumsum(rng.normal(0.0, 2e-5, 50))
    exact = output_and_jacobian(model, r, 3)[1]
    np.testing.assert_allclose(smoothed_jacobian(model, r, 3, 1e-6, 1, np.random.default_rng(0)), exact, atol=1e-12)
    sigma, k = 5e-6, 5
    pts = np.random.default_rng(7).normal(0.0, sigma, size=(k - 1, len(r)))
    by_hand = (exact + sum(output_and_jacobian(model, r + e, 3)[1] for e in pts)) / k
    np.testing.assert_allclose(smoothed_jacobian(model, r, 3, sigma, k, np.random.default_rng(7)), by_hand, atol=1e-6)
    # still offset-free on average: each row sums to one
    np.testing.assert_allclose(
        smoothed_jacobian(model, r, 3, sigma, k, np.random.default_rng(7)).sum(axis=1), 1.0, atol=1e-5
    )


def test_sqp_with_a_smoothed_jacobian_decreases_the_exact_merit():
    ap = toy_problem()
    sol = solve_axis(ap, dataclasses.replace(EXACT_SQP, jacobian_smoothing_um=0.5, jacobian_samples=4))
    phis = [phi for _, phi in sol.stats["history"]]
    assert all(b <= a + 1e-9 for a, b in zip(phis, phis[1:]))
    g, _ = ap.gamma(sol.r_m * 1e6, jacobian=False)
    assert sol.objective == ap.merit(g, sol.r_m * 1e6) < 0.5 * sol.stats["objective_initial_um2"]
    assert sol.stats["criticality_um2"] is not None and sol.stats["criticality_um2"] >= 0
    # it stops on its first-order measure (the smoothing shrinks with the trust radius, so the
    # model agrees with the merit near r), not on a collapsed trust region
    s = dataclasses.replace(EXACT_SQP, jacobian_smoothing_um=0.5, jacobian_samples=4)
    assert sol.success and sol.status == "converged", sol.status
    assert sol.stats["criticality_um2"] <= s.rel_tolerance * max(sol.objective, 1.0)


def test_the_receding_horizon_with_one_window_is_the_one_shot_solve():
    from ddtp.optim.stage2 import solve_axis_receding

    ap = toy_problem()
    one = solve_axis(ap, EXACT_SQP)
    whole = solve_axis_receding(ap, dataclasses.replace(EXACT_SQP, horizon_samples=ap.n))
    np.testing.assert_array_equal(whole.r_m, one.r_m)
    assert whole.objective == one.objective and whole.stats["windows"] == 1


def test_a_window_moves_only_its_inputs_on_the_whole_merit():
    ap = dataclasses.replace(toy_problem(), w_in=1.0)  # the smoothness term's held rows count too
    from ddtp.optim.stage2 import project_inputs

    r0 = project_inputs(ap, ap.r_init_um.copy())
    g0, _ = ap.gamma(r0, jacobian=False)
    sol = solve_axis(ap, EXACT_SQP, r0_um=r0, free=slice(10, 21))
    assert sol.success, (sol.status, sol.message)
    r = sol.r_m * 1e6
    np.testing.assert_array_equal(r[:10], r0[:10])
    np.testing.assert_array_equal(r[21:], r0[21:])
    assert np.abs(r[10:21] - r0[10:21]).max() > 1.0  # it did move
    g, _ = ap.gamma(r, jacobian=False)
    assert sol.objective == pytest.approx(ap.merit(g, r), rel=1e-12)
    assert sol.objective < ap.merit(g0, r0)
    # the input limits hold across the window's edges, where it meets the held inputs
    d1, d2 = np.diff(r), np.diff(np.concatenate([r[:1], r, r[-1:]]), 2)
    assert np.abs(d1).max() <= ap.v_in_um * (1 + 1e-6)
    assert np.abs(d2).max() <= ap.a_in_um * (1 + 1e-6)


def test_the_receding_horizon_solves_window_by_window():
    from ddtp.optim.stage2 import solve_axis_receding

    ap = toy_problem()
    s = dataclasses.replace(EXACT_SQP, horizon_samples=11, horizon_commit_samples=5)
    sol = solve_axis_receding(ap, s)
    assert sol.success, sol.message
    # windows start at 0, 5, ..., until one holds the last input: 0..10, 5..15, ..., 30..39
    assert sol.stats["windows"] == 7 == sol.stats["windows_converged"]
    assert sol.objective < 0.5 * sol.stats["objective_initial_um2"]
    one = solve_axis(ap, EXACT_SQP)
    assert sol.objective >= one.objective * (1 - 1e-3)  # no better than optimising every input at once
    r = sol.r_m * 1e6
    assert np.abs(np.diff(r)).max() <= ap.v_in_um * (1 + 1e-6)
    with pytest.raises(ValueError, match="horizon_samples"):
        solve_axis_receding(ap, EXACT_SQP)
    from ddtp.errors import ArgumentError

    with pytest.raises(ArgumentError, match="inputs between windows"):
        solve_axis_receding(ap, dataclasses.replace(s, horizon_commit_samples=12))


def test_without_a_tail_the_last_window_ends_at_the_last_input_read():
    """No output reads the last input when nothing follows the end (output i reads r_(i-h) .. r_(i-1)):
    the windows stop before it, so that none is empty, whatever the horizon and the step."""
    from ddtp.optim.stage2 import project_inputs, solve_axis_receding

    base = toy_problem()
    ap = dataclasses.replace(base, tail=0, target_um=base.target_um[: base.n])
    for h, commit in ((13, 13), (39, 39), (1, 1)):
        sol = solve_axis_receding(ap, dataclasses.replace(EXACT_SQP, horizon_samples=h, horizon_commit_samples=commit))
        assert sol.success, (h, commit, sol.message)
        assert sol.stats["windows"] == -(-(ap.n - 1) // commit)
        assert sol.r_m[-1] * 1e6 == project_inputs(ap, ap.r_init_um.copy())[-1]  # unread: left at the start
    with pytest.raises(ValueError, match="no output reads"):
        solve_axis(ap, EXACT_SQP, free=slice(ap.n - 1, ap.n))
