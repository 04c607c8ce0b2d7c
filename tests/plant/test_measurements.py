"""ddtp.plant.measurements: stage 1's times on the calibration letter (the twin's own values are
checked against the thesis in test_twin)."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import known_system
from ddtp.geometry.contour import Contour
from ddtp.geometry.shapes import circle
from ddtp.optim.stage1 import solve_stage1
from ddtp.optim.two_stage import stage1_problem
from ddtp.plant.measurements import stage1_times


def test_stage1_times_are_the_two_solves_and_their_ratio(cfg):
    c = circle(2e-3, 128)
    c = Contour(c.vertices + np.array([0.1, 0.1]), closed=True, name="circle")
    lti = known_system()
    out = stage1_times(c, lti, cfg.optim, cfg.plant, [1.0, 3.0])
    assert out["a_max_m_s2"] == [1.0, 3.0] and out["converged"]
    slow = solve_stage1(stage1_problem(c, lti, cfg.optim, cfg.plant))  # cfg.optim.a_max_m_s2 is 1 here
    assert cfg.optim.a_max_m_s2 == 1.0 and out["T_s"][0] == pytest.approx(slow.duration_s)
    assert out["ratio"] == pytest.approx(out["T_s"][1] / out["T_s"][0]) and out["ratio"] < 1.0
