"""Stage 1 (2.8): time-optimal contouring with the linear model, checked independently."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.linalg

from conftest import known_system, stage1_problem
from ddtp.optim import solve_stage1, surrogate_target
from ddtp.optim.stage1 import (
    DurationUnreachable,
    Stage1Result,
    a_max_for_duration,
    discrete_acceleration,
    second_difference_gram,
    toeplitz_gram,
)
from ddtp.status import SolverStatus


@pytest.fixture(scope="module")
def solved():
    p = stage1_problem()
    return p, solve_stage1(p)


def test_solves_and_keeps_the_tolerance_band(solved):
    p, res = solved
    assert res.success, res.status
    assert np.abs(res.deviation_m).max() <= p.tolerance_m * (1 + 1e-6)
    # the output lies on the normal through each Xi_k (nu_k1 = 0): its distance to Xi_k is |nu_k2|
    _, xi = p.contour.sample(p.n_points)
    np.testing.assert_allclose(np.linalg.norm(res.gamma_m - xi, axis=1), np.abs(res.deviation_m), atol=1e-9)
    assert res.duration_s < 1.0  # faster than the constant-speed initial guess
    assert res.stats["iterations"] > 0 and res.stats["solve_s"] > 0


def test_output_matches_an_exact_simulation_of_the_model(solved):
    p, res = solved
    m = p.model
    z = -np.linalg.solve(m.A, m.B @ res.r_m[0])  # at rest at r_0
    out = [m.C @ z + m.D @ res.r_m[0]]
    nz = m.A.shape[0]
    for k, h in enumerate(np.diff(res.t_s)):
        # exact solution for an input linear in time: augment the state with r and dr/dt
        block = np.zeros((nz + 4, nz + 4))
        block[:nz, :nz], block[:nz, nz : nz + 2] = m.A, m.B
        block[nz : nz + 2, nz + 2 :] = np.eye(2)
        e = scipy.linalg.expm(block * h)
        rate = (res.r_m[k + 1] - res.r_m[k]) / h
        z = e[:nz, :nz] @ z + e[:nz, nz : nz + 2] @ res.r_m[k] + e[:nz, nz + 2 :] @ rate
        out.append(m.C @ z + m.D @ res.r_m[k + 1])
    # the RK4 discretisation error must be negligible against the band: below 1 % of mu
    assert np.abs(np.array(out) - res.gamma_m).max() < 0.01 * p.tolerance_m


def test_velocity_and_acceleration_limits_hold(solved):
    p, res = solved
    tau = np.diff(res.t_s)
    v = np.diff(res.gamma_m, axis=0) / tau[:, None]
    a = discrete_acceleration(res.gamma_m, res.t_s, p.settings.acceleration)
    assert np.abs(v).max() <= p.v_max_m_s * (1 + 1e-6)
    assert np.abs(a).max() <= p.a_max_m_s2 * (1 + 1e-6)


def test_the_thesis_operator_bounds_only_the_turning():
    """(2.8j) as the thesis writes it is zero on a straight line at any time law, so a_max does not slow a
    straight stroke; the second derivative on the uneven grid does (and both hold what they bound)."""
    x = np.column_stack([np.linspace(0.0, 0.01, 11), np.zeros(11)])  # equal steps in space
    t = np.cumsum(np.r_[0.0, np.geomspace(0.02, 0.002, 10)])  # ever faster
    assert np.abs(discrete_acceleration(x, t, "thesis")).max() < 1e-9  # rounding of linspace
    assert np.abs(discrete_acceleration(x, t, "nonuniform")).max() > 10.0
    t_even = np.linspace(0.0, 0.1, 11)
    parabola = np.column_stack([t_even**2, -3 * t_even**2])  # a = (2, -6) exactly, equal steps in time
    for form in ("thesis", "nonuniform"):
        np.testing.assert_allclose(discrete_acceleration(parabola, t_even, form), [[2.0, -6.0]] * 9, rtol=1e-9)
    timed = {}
    for form in ("thesis", "nonuniform"):
        p = stage1_problem(tol=200e-6, a_max=0.2)
        p.settings.acceleration = form
        res = solve_stage1(p)
        assert res.success, res.status
        assert np.abs(discrete_acceleration(res.gamma_m, res.t_s, form)).max() <= 0.2 * (1 + 1e-6)
        timed[form] = res.duration_s
    assert timed["nonuniform"] > 1.05 * timed["thesis"]  # the tangential bound costs time at a low a_max


def test_time_falls_with_a_looser_band_and_a_higher_acceleration_limit(solved):
    _, base = solved
    loose = solve_stage1(stage1_problem(tol=200e-6))
    assert loose.success and loose.duration_s < base.duration_s
    # with the loose band the acceleration limit binds: a lower a_max must cost time
    slow = solve_stage1(stage1_problem(tol=200e-6, a_max=0.2))
    assert slow.success and slow.duration_s > 1.05 * loose.duration_s


def test_surrogate_target_follows_the_time_profile(solved):
    p, res = solved
    xi_bar = surrogate_target(p.contour, res, 400.0)
    assert len(xi_bar) == int(np.floor(res.duration_s * 400 + 0.5)) + 1
    np.testing.assert_allclose(xi_bar[0], p.contour.point_at(0.0), atol=1e-12)
    assert np.allclose(p.contour.distance(xi_bar), 0.0, atol=1e-9)  # every sample lies on the target


def test_surrogate_target_reads_the_time_law_the_models_hold_later(solved):
    """With output_delay_s = delta (a model identified at 400 Hz: 1.25 ms), Xi_bar(t) = Xi(s(t - delta)):
    the undelayed target delta later, at rest at Xi_0 until delta, through T + delta to the end."""
    p, res = solved
    assert res.output_delay_s == p.model.hold_delay_s == 0.0  # known_system() records no rate
    rate, delay = 400.0, 1.25e-3
    late = dataclasses.replace(res, output_delay_s=delay)
    xi_late = surrogate_target(p.contour, late, rate)
    t = np.arange(len(xi_late)) / rate
    expect = p.contour.point_at(np.interp(t - delay, res.t_s, res.s_m))
    np.testing.assert_allclose(xi_late, expect, atol=1e-12)
    assert t[-1] >= res.duration_s + delay - 0.5 / rate
    np.testing.assert_allclose(xi_late[-1], p.contour.point_at(res.s_m[-1]), atol=1e-9)
    np.testing.assert_allclose(xi_late[0], p.contour.point_at(0.0), atol=1e-12)
    assert not np.allclose(xi_late[1:20], surrogate_target(p.contour, res, rate)[1:20], atol=1e-7)
    fixed = surrogate_target(p.contour, late, rate, samples=50)  # a campaign's fixed length
    assert len(fixed) == 50
    np.testing.assert_allclose(fixed, xi_late[:50], atol=1e-12)


def test_input_limit_and_rest_at_the_end_hold():
    # with w = 0 the free input accelerates at hundreds of m/s^2 (bang-bang); the machine's limit
    # makes the hard band unreachable here, so the band is the exact L1 penalty (the default)
    p = stage1_problem(penalty=10.0)
    p.input_a_max_m_s2 = 4.0
    p.settings.end_condition = "rest"
    res = solve_stage1(p)
    assert res.success, res.status
    d2r = discrete_acceleration(res.r_m, res.t_s, p.settings.acceleration)
    assert np.abs(d2r).max() <= 4.0 * (1 + 1e-6)
    free = solve_stage1(stage1_problem(penalty=10.0))
    d2r_free = discrete_acceleration(free.r_m, free.t_s, p.settings.acceleration)
    assert np.abs(d2r_free).max() > 4.0  # the limit binds: without it the input accelerates harder
    # the stage ends at rest at its last input: the output there is the model's static response
    m = p.model
    static = (m.D - m.C @ np.linalg.solve(m.A, m.B)) @ res.r_m[-1]
    np.testing.assert_allclose(res.gamma_m[-1], static, atol=1e-9)


def _held_response(p, res, times):
    """The model's output after the end with r_N held, by an independent exact simulation."""
    from ddtp.optim.stage1 import rk4_simulate

    m = p.model
    z0 = -np.linalg.solve(m.A, m.B @ res.r_m[0])
    z, _ = rk4_simulate(m, res.r_m, np.diff(res.t_s), z0, p.settings.rk4_substeps)
    out = []
    for t in times:
        e = scipy.linalg.expm(m.A * t)
        out.append(m.C @ e @ z[-1] + (m.C @ np.linalg.solve(m.A, (e - np.eye(len(m.A))) @ m.B) + m.D) @ res.r_m[-1])
    return np.array(out)


def test_hold_end_condition_keeps_the_held_output_in_the_band():
    times = np.linspace(0.0, 0.25, 11)[1:]  # the default end_checks over settle_s
    held, free = {}, {}
    for cond, store in (("hold", held), ("free", free)):
        p = stage1_problem()
        p.settings.end_condition = cond
        res = solve_stage1(p)
        assert res.success, res.status
        store["dev"] = np.linalg.norm(_held_response(p, res, times) - p.contour.sample(p.n_points)[1][-1], axis=1)
        store["T"] = res.duration_s
    # both local coordinates within mu: the distance within sqrt(2) mu
    assert held["dev"].max() <= np.sqrt(2) * 20e-6 * (1 + 1e-6)
    assert free["dev"].max() > 2 * 20e-6  # without it the stage overshoots after the end
    assert held["T"] >= free["T"] - 1e-9  # the condition costs time, never saves it


def test_penalised_band_is_feasible_where_the_hard_band_is_not():
    # 0.5 um on a 5 mm circle at 40 points: the hard band is (numerically) out of reach, the
    # exact L1 penalty still returns a trajectory and reports its excess
    hard = solve_stage1(stage1_problem(tol=0.5e-6, n=20))
    soft = solve_stage1(stage1_problem(tol=0.5e-6, n=20, penalty=10.0))
    assert soft.success, soft.status
    assert not hard.success or np.abs(hard.deviation_m).max() <= 0.5e-6 * (1 + 1e-6)
    assert np.isfinite(soft.duration_s) and soft.duration_s > 0


def test_rk4_as_a_polynomial_in_the_step_equals_the_recursion():
    """(2.5) as NLP constraint: the RK4 recursion collected in powers of Delta tau, every substep."""
    from ddtp.optim.stage1 import rk4_polynomials, rk4_simulate

    m = known_system()
    rng = np.random.default_rng(2)
    substeps = 8
    polys = rk4_polynomials(m.A, m.B, substeps)
    assert [len(c) for c in polys] == [4 * j + 1 for j in range(1, substeps + 1)]
    for tau in (1e-4, 3e-3, 2e-2):
        z0, r0, r1 = rng.normal(size=m.A.shape[0]), rng.normal(size=2), rng.normal(size=2)
        zs, _ = rk4_simulate(m, np.vstack([r0, r1]), np.array([tau]), z0, substeps)
        u = np.concatenate([z0, r0, r1])
        poly = sum(tau**k * c @ u for k, c in enumerate(polys[-1]))
        np.testing.assert_allclose(poly, zs[1], rtol=1e-12, atol=1e-12 * np.abs(zs[1]).max())
        one, _ = rk4_simulate(m, np.vstack([r0, r0 + (r1 - r0) / substeps]), np.array([tau / substeps]), z0, 1)
        first = sum(tau**k * c @ u for k, c in enumerate(polys[0]))  # after one substep
        np.testing.assert_allclose(first, one[1], rtol=1e-12, atol=1e-12 * np.abs(one[1]).max())


def _timed(duration_s: float, success: bool = True) -> Stage1Result:
    t = np.linspace(0.0, duration_s, 5)
    z = np.zeros((5, 2))
    return Stage1Result(t, t, z, z, t, duration_s, SolverStatus.CONVERGED if success else SolverStatus.INFEASIBLE)


def test_a_max_for_duration_closes_in_from_below():
    """T_1 = 1 / sqrt(a_max) (a time-optimal law's scaling): T = 0.5 s is a_max = 4."""
    calls = []

    def solve(a):
        calls.append(a)
        return _timed(1.0 / np.sqrt(a))

    a, res, trace = a_max_for_duration(solve, 0.5, (0.1, 100.0), 12)
    assert calls[0] == 100.0 and len(trace) == 13 and [t[0] for t in trace] == calls
    assert res.duration_s <= 0.5 and a >= 4.0
    assert a / 4.0 < 1000.0 ** (0.5**12) * 1.0001  # the bracket's log width halves each step
    with pytest.raises(DurationUnreachable, match="0.100 s even at a_max 100"):
        a_max_for_duration(solve, 0.05, (0.1, 100.0), 3)


def test_a_max_for_duration_takes_a_failed_solve_as_too_slow():
    def solve(a):  # fast enough from a_max 4 on, but the solver fails between 4 and 20
        return _timed(1.0 / np.sqrt(a), success=not 4.0 < a < 20.0)

    a, res, _ = a_max_for_duration(solve, 0.5, (0.1, 100.0), 12)
    assert a >= 20.0 and res.success


def test_stretched_scales_the_time_law_only(solved):
    _, res = solved
    longer = res.stretched(1.1 * res.duration_s)
    assert longer.duration_s == pytest.approx(1.1 * res.duration_s)
    np.testing.assert_allclose(longer.t_s, 1.1 * res.t_s)
    np.testing.assert_array_equal(longer.r_m, res.r_m)
    v = np.diff(res.r_m, axis=0) / np.diff(res.t_s)[:, None]
    v_long = np.diff(longer.r_m, axis=0) / np.diff(longer.t_s)[:, None]
    np.testing.assert_allclose(v_long, v / 1.1)


def test_the_constant_speed_start_is_the_thesis_s_and_reaches_the_same_optimum():
    """Sec. 2.5: (2.8) started from the target geometry traversed at a constant speed (the duration of
    the slowed kinematic time law); IPOPT ends at the same T from it as from ours (the penalised band)."""
    import dataclasses

    from ddtp.optim.stage1 import initial_guess, max_step

    base = stage1_problem(penalty=10.0)
    const = dataclasses.replace(base, settings=dataclasses.replace(base.settings, initial_guess="constant_speed"))
    s, xi = const.contour.sample(const.n_points)
    dt_c, r_c, z_c = initial_guess(const, s, xi, max_step(const))
    dt_m, r_m, _ = initial_guess(base, s, xi, max_step(base))
    np.testing.assert_array_equal(r_c, xi)  # r is the geometry itself
    np.testing.assert_allclose(dt_c / np.diff(s), dt_c[0] / (s[1] - s[0]), rtol=1e-9)  # one speed
    assert np.abs(r_m - xi).max() > 1e-6  # the model-inverted start leads the geometry
    assert z_c.shape == (const.n_points, base.model.A.shape[0])
    a, b = solve_stage1(base), solve_stage1(const)
    assert a.success and b.success
    assert b.duration_s == pytest.approx(a.duration_s, rel=1e-3)


def test_a_fine_problem_starts_from_its_coarse_solution():
    """Stage1Settings.coarse_points: (2.8) on more points starts IPOPT from the same problem solved on
    fewer (its time law and input interpolated in arc length): the same optimum, the coarse solve
    recorded, and the coarse problem keeps w (N - 2)."""
    import dataclasses

    from ddtp.optim.stage1 import coarse_guess, coarse_problem, rk4_simulate

    fine = stage1_problem(n=60)
    fine.smoothness_weight = 1e-3 / (60 - 2)
    direct = solve_stage1(dataclasses.replace(fine, settings=dataclasses.replace(fine.settings, coarse_points=None)))
    fine.settings = dataclasses.replace(fine.settings, coarse_points=30)
    coarse = coarse_problem(fine)
    assert coarse.n_points == 30
    assert coarse.smoothness_weight * (30 - 2) == pytest.approx(fine.smoothness_weight * (60 - 2))
    res = solve_stage1(fine)
    assert res.success and direct.success, (res.status, direct.status)
    assert res.stats["coarse_points"] == 30 and res.stats["coarse_status"] == "converged"
    assert res.duration_s == pytest.approx(direct.duration_s, rel=1e-3)
    # the start: the coarse time law at the fine points, and states that obey the model along it
    c = solve_stage1(coarse, coarse_start=False)
    s, _ = fine.contour.sample(fine.n_points)
    dt0, r0, z0 = coarse_guess(fine, c, s, 1.0)
    np.testing.assert_allclose(np.concatenate([[0.0], np.cumsum(dt0)])[-1], c.duration_s, rtol=1e-9)
    z, _ = rk4_simulate(fine.model, r0, dt0, z0[0], fine.settings.rk4_substeps)
    np.testing.assert_allclose(z, z0, atol=1e-15)
    # a problem not above 1.5 x coarse_points is solved directly
    small = stage1_problem(n=40)
    small.settings = dataclasses.replace(small.settings, coarse_points=30)
    assert "coarse_points" not in solve_stage1(small).stats


def test_the_coarse_start_takes_settings_merged_by_omegaconf():
    """The ablation's variants are OmegaConf merges of the settings, not dataclass instances."""
    from omegaconf import OmegaConf

    p = stage1_problem(n=60)
    p.settings = OmegaConf.merge(OmegaConf.structured(p.settings), {"coarse_points": 30})
    res = solve_stage1(p)
    assert res.success and res.stats["coarse_points"] == 30


@pytest.mark.parametrize("n", [1, 2, 3, 8, 61])
def test_toeplitz_gram_is_the_product_of_the_lifted_model(n):
    """T^T T by lag sums equals the n^3 product for a random impulse response, and D2^T D2's bands
    equal the dense second difference's product exactly."""
    h = np.random.default_rng(n).normal(size=n)
    t = scipy.linalg.toeplitz(h, np.zeros(n))
    np.testing.assert_allclose(toeplitz_gram(h), t.T @ t, rtol=1e-12, atol=1e-12)
    if n >= 3:
        d2 = np.diff(np.eye(n), 2, axis=0)
        np.testing.assert_array_equal(second_difference_gram(n), d2.T @ d2)


def test_toeplitz_gram_of_a_known_response():
    """h = (1, 1): T = [[1, 0], [1, 1]], T^T T = [[2, 1], [1, 1]]."""
    np.testing.assert_array_equal(toeplitz_gram(np.array([1.0, 1.0])), [[2.0, 1.0], [1.0, 1.0]])
