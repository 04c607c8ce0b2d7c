"""OB-ILC (ddtp.ilc): the lifted model, the gradient models, Algorithm 1 on known processes, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg

from ddtp.errors import ArgumentError
from ddtp.ilc import (
    ANNGradient,
    ILCSettings,
    ILCSolveError,
    LiftedLinearGradient,
    ModelProcess,
    SmoothedANNGradient,
    init,
    rms_error_um,
    run_trials,
)
from ddtp.model.ann import AxisANN, ModelSpec, Scaling
from ddtp.model.sensitivity import output_and_jacobian
from ddtp.status import SolverStatus
from ddtp.sysid import LTIModel

RATE = 400.0


def stage_like_lti() -> LTIModel:
    """A 4-state, two-axis closed-loop-like model: per axis a damped second-order lag, weakly coupled."""
    wn, z = 2 * np.pi * 40.0, 0.7
    a1 = np.array([[0.0, 1.0], [-(wn**2), -2 * z * wn]])
    a = scipy.linalg.block_diag(a1, a1 * 1.2)
    b = np.array([[0.0, 0.0], [wn**2, 0.01 * wn**2], [0.0, 0.0], [0.0, 1.44 * wn**2]])
    c = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    return LTIModel(a, b, c, np.zeros((2, 2)), {})


def letter_like_target(n: int = 160) -> np.ndarray:
    """A smooth closed path 4 mm across, started and ended at rest (min-jerk time law)."""
    s = np.linspace(0.0, 1.0, n)
    tau = 10 * s**3 - 15 * s**4 + 6 * s**5
    th = 2 * np.pi * tau
    return np.column_stack([2e-3 * np.cos(th) - 2e-3, 1e-3 * np.sin(2 * th)])


def tiny_ann(axis: str, seed: int, history: int = 8) -> AxisANN:
    torch = pytest.importorskip("torch")
    torch.manual_seed(seed)
    spec = ModelSpec(
        name="t", axis=axis, history=history, hidden=[16, 8], negative_slope=0.01, rate_hz=RATE, generation=1
    )
    return AxisANN(spec, Scaling([1e-3] * history, 0.0, 1e-5))


def test_lifted_matrix_reproduces_the_model_and_is_its_exact_gradient():
    lti = stage_like_lti()
    lm = LiftedLinearGradient(lti, RATE, rtol=1e-9)
    rng = np.random.default_rng(0)
    u = np.cumsum(np.cumsum(rng.normal(0, 1e-6, (120, 2)), 0), 0) + [0.01, -0.02]
    g = lm.matrix(120)
    pred = lti.predict(u, 1.0 / RATE)
    assert np.max(np.abs(lm.predict_lifted(u) - pred)) < 1e-12 and np.array_equal(lm.predict(u), pred)
    # the ILC's truncation (Markov parameters below 0.1 % dropped) moves it, a little
    off = np.abs(LiftedLinearGradient(lti, RATE, rtol=1e-3).predict_lifted(u) - pred).max()
    assert 1e-12 < off < 1e-2 * np.abs(pred - u[0]).max()
    du = rng.normal(0, 1e-6, (120, 2))
    change = lti.predict(u + du, 1.0 / RATE) - pred
    assert np.allclose(
        np.concatenate([change[:, 0], change[:, 1]]), g @ np.concatenate([du[:, 0], du[:, 1]]), atol=1e-15
    )
    assert lm.jacobian(u) is g  # constant: built once per N


def test_ann_gradient_matches_the_dense_jacobian_with_a_fixed_pattern():
    models = (tiny_ann("x", 1), tiny_ann("y", 2))
    grad = ANNGradient(models)
    rng = np.random.default_rng(1)
    u1 = np.cumsum(rng.normal(0, 1e-5, (40, 2)), 0)
    f1, f2 = grad.jacobian(u1), grad.jacobian(u1 + 3e-4)
    assert f1.shape == (80, 80) and f1.nnz == f2.nnz and np.array_equal(f1.indices, f2.indices)
    dense = f1.toarray()
    for k, m in enumerate(models):
        _, jac = output_and_jacobian(m, u1[:, k])
        assert np.allclose(dense[k * 40 : (k + 1) * 40, k * 40 : (k + 1) * 40], jac)
    assert np.all(dense[:40, 40:] == 0) and np.all(dense[40:, :40] == 0)  # per-axis networks


def test_smoothed_gradient_tends_to_the_exact_one_for_a_small_perturbation():
    models = (tiny_ann("x", 3), tiny_ann("y", 4))
    u = np.cumsum(np.random.default_rng(2).normal(0, 1e-5, (30, 2)), 0)
    exact = ANNGradient(models).jacobian(u).toarray()
    tiny = SmoothedANNGradient(models, sigma_m=1e-12, samples=2).jacobian(u).toarray()
    wide = SmoothedANNGradient(models, sigma_m=5e-3, samples=16).jacobian(u).toarray()
    assert np.allclose(tiny, exact, atol=1e-9)
    assert not np.allclose(wide, exact, atol=1e-6)  # a wide perturbation averages over other linear regions
    # the batched pass is the mean of the exact Jacobians at the seeded perturbations, one at a time
    rng = np.random.default_rng(0)
    by_hand = np.mean(
        [ANNGradient(models).jacobian(u + rng.normal(0.0, 5e-3, u.shape)).toarray() for _ in range(16)], 0
    )
    np.testing.assert_allclose(wide, by_hand, rtol=0, atol=1e-12)
    with pytest.raises(ArgumentError, match="'sigma_m'.*sigma_m > 0"):
        SmoothedANNGradient(models, sigma_m=0.0, samples=4)


def settings(**kw) -> ILCSettings:
    base = dict(rate_hz=RATE, workspace_m=(-0.05, 0.05, -0.05, 0.05), max_iterations=6, c=0.5, step_tolerance_um=0.0)
    return ILCSettings(**{**base, **kw})


def test_obilc_converges_on_a_mismatched_linear_process_and_keeps_the_limits():
    truth = stage_like_lti()
    slow = LTIModel(truth.A * 0.8, truth.B * 0.8, truth.C, truth.D, {})  # 20 % slower model: a wrong gradient
    target = letter_like_target()
    s = settings(max_iterations=8)
    ilc = init(target, LiftedLinearGradient(slow, RATE), s)
    process = ModelProcess(lambda u: truth.predict(u, 1.0 / RATE), 0.0, np.random.default_rng(0))
    res = run_trials(ilc, process, 8)
    assert len(res.rms_um) == 9 and res.status == "max_iterations"
    assert res.rms_um[-1] < res.rms_um[0] / 10, res.rms_um
    assert res.rms_um[-1] == pytest.approx(rms_error_um(res.last[1], target))
    u = res.last[0]
    dt = 1.0 / RATE
    tol = 1e-6  # OSQP's tolerance, relative to the limits
    assert np.abs(np.diff(u, 1, axis=0)).max() / dt <= s.v_max_m_s * (1 + tol)
    assert np.abs(np.diff(u, 2, axis=0)).max() / dt**2 <= s.a_max_m_s2 * 1.01
    assert np.abs(np.diff(u, 3, axis=0)).max() / dt**3 <= s.j_max_m_s3 * 1.01
    assert [r.k for r in ilc.history] == list(range(1, 9))
    assert ilc.history[1].eta == pytest.approx(2**-0.5)  # eta_k = eta_0 k^-c


def test_obilc_stops_when_the_step_is_small():
    truth = stage_like_lti()
    target = letter_like_target()
    ilc = init(target, LiftedLinearGradient(truth, RATE), settings(max_iterations=50, step_tolerance_um=0.5, c=0.0))
    res = run_trials(ilc, lambda u: truth.predict(u, 1.0 / RATE), 50)
    assert res.status == "converged" and ilc.converged and len(res.rms_um) < 20


def test_a_failed_qp_is_reported_and_the_trials_so_far_are_kept():
    truth = stage_like_lti()
    target = letter_like_target()
    ilc = init(target, LiftedLinearGradient(truth, RATE), settings(osqp_max_iterations=1))
    res = run_trials(ilc, lambda u: truth.predict(u, 1.0 / RATE), 5)
    assert res.status == SolverStatus.QP_FAILED
    assert "did not solve" in res.message and "maximum iterations" in res.message.lower()
    assert len(res.rms_um) == 1 and len(ilc.history) == 1
    with pytest.raises(ILCSolveError, match="iteration 2"):
        ilc.step(truth.predict(ilc.input, 1.0 / RATE))


def test_bad_input_gives_one_line_errors():
    lm = LiftedLinearGradient(stage_like_lti(), RATE)
    target = letter_like_target()
    with pytest.raises(ArgumentError, match="'target'.*workspace"):
        init(target + [0.052, 0.0], lm, settings())
    with pytest.raises(ArgumentError, match="'target'.*v_max"):
        init(target[::20], lm, settings(v_max_m_s=0.1))
    with pytest.raises(ArgumentError, match="'target'"):
        init(target[:, :1], lm, settings())
    with pytest.raises(ArgumentError, match="'rate_hz'"):
        init(target, LiftedLinearGradient(stage_like_lti(), 1000.0), settings())
    with pytest.raises(ArgumentError, match="'u0'"):
        init(target, lm, settings(), u0=target[:-1])
    ilc = init(target, lm, settings())
    with pytest.raises(ArgumentError, match="'y'"):
        ilc.step(np.full_like(target, np.nan))


def test_the_workspace_constraint_holds_when_the_target_touches_it():
    truth = stage_like_lti()
    base = letter_like_target()
    target = base + [0.05 - base[:, 0].max(), 0.0]  # it touches the right edge of W, x = 0.05
    ilc = init(target, LiftedLinearGradient(truth, RATE), settings(max_iterations=3, c=0.0))
    res = run_trials(ilc, lambda u: truth.predict(u, 1.0 / RATE), 3)
    assert res.rms_um[-1] < res.rms_um[0] / 5
    assert ilc.workspace_solves > 0  # the step without (3.10d) left W
    assert ilc.p[:, 0].max() <= 0.05 + 1e-8  # p = the QP's output estimate, kept inside W by (3.10d)


def test_obilc_with_an_ann_gradient_updates_its_qp_in_place():
    """A changing F: OSQP is set up once and its P values updated each iteration (fixed pattern)."""
    models = (tiny_ann("x", 5), tiny_ann("y", 6))
    grad = ANNGradient(models)
    truth = stage_like_lti()
    target = letter_like_target(80)
    tight = settings(
        max_iterations=4, osqp_eps_rel=1e-3
    )  # both QPs solved to the same accuracy, well below the check's 0.05 um
    ilc = init(target, grad, tight)
    res = run_trials(ilc, lambda u: truth.predict(u, 1.0 / RATE), 4)
    assert len(res.rms_um) == 5 and res.status != SolverStatus.QP_FAILED
    assert len(ilc._solvers) == 1 and ilc._qp_pattern is not None  # noqa: SLF001 - one setup, then updates
    # the in-place-updated QP predicts the same next output as a fresh QP at the same state (the
    # output is what the QP determines; du itself is loose in directions F barely sees)
    fresh = init(target, grad, tight, u0=ilc.u)
    fresh.p, fresh.k = ilc.p.copy(), ilc.k
    y = truth.predict(ilc.input, 1.0 / RATE)
    ilc.step(y)
    fresh.step(y)
    assert np.abs(ilc.p - fresh.p).max() < 0.05e-6
