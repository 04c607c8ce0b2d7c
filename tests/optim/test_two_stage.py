"""The glue between stage 1 (2.8) and stage 2 (2.10): stage 1's input at the machine's rate and the
stage-2 problem built from conf/optim and the plant."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import known_system
from ddtp.geometry.contour import Contour
from ddtp.geometry.references import constant_speed
from ddtp.geometry.shapes import circle
from ddtp.optim.stage1 import Stage1Result, surrogate_target
from ddtp.optim.two_stage import (
    constant_speed_input,
    predicted_output,
    stage1_handover,
    stage1_input,
    stage2_from_stage1,
    stage2_problem,
)
from ddtp.status import SolverStatus


def _result(t_s, r_m):
    t_s, r_m = np.asarray(t_s, float), np.asarray(r_m, float)
    return Stage1Result(t_s, t_s, r_m, r_m, t_s, float(t_s[-1]), SolverStatus.CONVERGED)


def test_stage1_input_is_the_linear_input_at_the_machine_rate(cfg):
    rate = float(cfg.plant.input_rate_hz)
    res = _result([0.0, 0.5, 1.0], [[0.1, 0.1], [0.1002, 0.1], [0.1002, 0.1001]])  # slow: no limit active
    r = stage1_input(res, int(rate) + 1, cfg.optim, cfg.plant)
    assert r.shape == (int(rate) + 1, 2)
    t = np.arange(len(r)) / rate
    np.testing.assert_allclose(r[:, 0], np.interp(t, res.t_s, res.r_m[:, 0]), atol=1e-9)
    np.testing.assert_allclose(r[:, 1], np.interp(t, res.t_s, res.r_m[:, 1]), atol=1e-9)
    # past stage 1's end the input holds its last value
    assert np.allclose(stage1_input(res, int(1.5 * rate), cfg.optim, cfg.plant)[-1], res.r_m[-1], atol=1e-9)


def test_stage1_input_is_projected_onto_the_input_limits(cfg):
    rate = float(cfg.plant.input_rate_hz)
    res = _result(
        [0.0, 0.01, 1.0], [[0.1, 0.1], [0.11, 0.1], [0.11, 0.1]]
    )  # 10 mm in 10 ms: far past the acceleration limit
    r = stage1_input(res, int(rate), cfg.optim, cfg.plant)
    v = np.abs(np.diff(r, axis=0)).max() * rate
    a = np.abs(np.diff(r, 2, axis=0)).max() * rate**2
    assert v <= cfg.optim.v_max_m_s * (1 + 1e-6)
    assert a <= cfg.optim.input_limit_margin * cfg.plant.limits.a_abs_max_m_s2 * (1 + 1e-6)


def test_stage2_problem_takes_its_limits_from_conf(cfg):
    rate = float(cfg.plant.input_rate_hz)
    xi = np.full((50, 2), 0.1)
    p = stage2_problem(xi, xi.copy(), (None, None), cfg.optim, cfg.plant)
    oc, w = cfg.optim, cfg.plant.workspace
    assert p.dt_s == pytest.approx(1 / rate) and p.tail == round(oc.settle_s * rate)
    assert (p.tolerance_m, p.v_max_m_s, p.a_max_m_s2, p.input_v_max_m_s) == (
        oc.tolerance_m,
        oc.v_max_m_s,
        oc.a_max_m_s2,
        oc.v_max_m_s,
    )
    assert p.input_a_max_m_s2 == pytest.approx(oc.input_limit_margin * cfg.plant.limits.a_abs_max_m_s2)
    assert p.workspace_m == (w.x_min_m, w.x_max_m, w.y_min_m, w.y_max_m)


def test_stage2_starts_from_stage1s_handover(cfg):
    """Xi_bar (2.9) and stage 1's resampled input on the same samples become the problem's target and
    start: the step that hands stage 1 to stage 2, written once."""
    rate = float(cfg.plant.input_rate_hz)
    line = Contour(np.array([[0.1, 0.1], [0.1002, 0.1]]), closed=False, name="line")
    points = np.array([[0.1, 0.1], [0.1001, 0.1], [0.1002, 0.1]])
    s_m, t_s = np.array([0.0, 1e-4, 2e-4]), np.array([0.0, 0.5, 1.0])
    res = Stage1Result(s_m, t_s, points, points, np.zeros(3), 1.0, SolverStatus.CONVERGED)
    xi_bar, r1 = stage1_handover(line, res, cfg.optim, cfg.plant)
    np.testing.assert_array_equal(xi_bar, surrogate_target(line, res, rate))
    np.testing.assert_array_equal(r1, stage1_input(res, len(xi_bar), cfg.optim, cfg.plant))
    short, _ = stage1_handover(line, res, cfg.optim, cfg.plant, samples=50)
    assert short.shape == (50, 2)
    p = stage2_from_stage1(line, res, (None, None), cfg.optim, cfg.plant)
    np.testing.assert_array_equal(p.target_m, xi_bar)
    np.testing.assert_array_equal(p.r_init_m, r1)
    assert p.tail == round(cfg.optim.settle_s * rate)


def test_constant_speed_input_is_the_projected_baseline_with_the_held_tail(cfg):
    rate = float(cfg.plant.input_rate_hz)
    c = circle(2e-3, 256)
    c = Contour(c.vertices + 0.1, closed=True, name="circle")
    r = constant_speed_input(c, 0.5, cfg.optim, cfg.plant)
    settle = round(cfg.optim.settle_s * rate)
    raw = constant_speed(c, 0.5, rate)
    assert len(r) == len(raw) + settle
    np.testing.assert_array_equal(r[len(raw) :], np.repeat(r[len(raw) - 1 : len(raw)], settle, axis=0))
    # slow enough for no limit to act: the projection leaves it as it was
    np.testing.assert_allclose(r[: len(raw)], raw, atol=1e-9)


def test_without_an_ann_the_prediction_is_the_linear_models():
    lti = known_system()
    r = np.column_stack([np.linspace(0.1, 0.101, 200), np.full(200, 0.1)])
    np.testing.assert_array_equal(predicted_output(r, 400.0, None, lti), lti.predict(r, 1 / 400.0))
