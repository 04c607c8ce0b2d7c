"""Stage 1 with a receding horizon (Fig. 2.12): the stitched trajectory keeps every constraint."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from conftest import known_system, stage1_problem
from ddtp.geometry.shapes import circle
from ddtp.optim.receding import horizon_groups, horizon_metrics, horizon_row, horizon_study, solve_stage1_receding
from ddtp.optim.stage1 import discrete_acceleration, solve_stage1
from ddtp.optim.two_stage import stage1_problem as problem_of


@pytest.fixture(scope="module")
def solved():
    # the band hard (no L1 penalty): "keeps every constraint" is then what IPOPT's convergence means; with
    # a soft band (penalty 10) a window may re-time the step into a point its predecessor placed and pay
    # for a small excess (0.55 µm at H = 8 on an Intel Xeon host, none on the AMD host before it)
    p = stage1_problem(tol=200e-6, n=48, penalty=None)
    return p, solve_stage1(p), {h: solve_stage1_receding(p, h) for h in (8, 16, 48)}


def test_one_shot_horizon_is_the_one_shot_solve(solved):
    p, one, rh = solved
    assert rh[48].problems == 1
    np.testing.assert_allclose(rh[48].t_s, one.t_s, atol=1e-9)
    np.testing.assert_allclose(rh[48].r_m, one.r_m, atol=1e-9)


def test_windows_stitch_into_a_trajectory_that_keeps_the_limits(solved):
    p, one, rh = solved
    for h in (8, 16):
        res = rh[h]
        assert res.success, res.statuses
        assert res.problems > p.n_points // h  # windows of h points moving h // 2 at a time
        tau = np.diff(res.t_s)
        assert np.all(tau > 0)
        # (2.8j) across every junction too, on the stitched output
        a = discrete_acceleration(res.gamma_m, res.t_s, p.settings.acceleration)
        assert np.all(np.abs(a) <= p.a_max_m_s2 * (1 + 1e-6) + 1e-9)
        assert np.all(np.abs(np.diff(res.gamma_m, axis=0)) <= p.v_max_m_s * tau[:, None] * (1 + 1e-6) + 1e-12)
        assert np.abs(res.deviation_m).max() <= 200e-6 * (1 + 1e-4)
        # a shorter look-ahead cannot plan the whole path: never faster than the one-shot solve here
        assert res.duration_s >= one.duration_s * (1 - 1e-6)


def test_bad_horizon_is_refused():
    p = stage1_problem(n=20)
    with pytest.raises(ValueError, match="horizon"):
        solve_stage1_receding(p, 3)
    with pytest.raises(ValueError, match="commit"):
        solve_stage1_receding(p, 8, commit=8)


def test_groups_sum_their_shapes_and_are_relative_to_the_one_shot_solve():
    def rows(ts, solves, ok=(True, True, True)):
        return [{"H": h, "T_s": t, "solve_s": c, "success": s} for h, t, c, s in zip((8, 16, 32), ts, solves, ok)]

    per_shape = {
        "a": rows([2.0, 1.5, 1.0], [1.0, 2.0, 4.0]),
        "b": rows([4.0, 3.0, 2.0], [3.0, 2.0, 4.0], (True, False, True)),
    }
    groups = horizon_groups(per_shape, {"both": ("a", "b", "missing"), "b": ("b",), "none": ("missing",)})
    assert set(groups) == {"both", "b"}  # a group without any shape has no curve
    both = groups["both"]
    assert [r["H"] for r in both] == [8, 16, 32]
    assert [r["T_s"] for r in both] == [6.0, 4.5, 3.0] and [r["solve_s"] for r in both] == [4.0, 4.0, 8.0]
    assert [r["T_rel"] for r in both] == [2.0, 1.5, 1.0] and [r["solve_rel"] for r in both] == [0.5, 0.5, 1.0]
    assert [r["success"] for r in both] == [True, False, True]


def test_a_row_reads_the_stitched_result(solved):
    _, _, rec = solved
    row = horizon_row(16, rec[16])
    assert row["H"] == 16 and row["T_s"] == rec[16].duration_s and row["problems"] == rec[16].problems
    assert row["max_deviation_um"] == pytest.approx(np.abs(rec[16].deviation_m).max() * 1e6)


def test_the_study_solves_each_shape_at_each_horizon_and_one_shot(cfg):
    """H clipped to N and the one-shot solve added, increasing; the study's band replaces the settings'
    one; the one-shot row is stage 1 solved once over N points."""
    c = circle(0.005, n=400).transformed(offset=(0.1, 0.1))
    oc = dataclasses.replace(cfg.optim, a_max_m_s2=1.0)
    per_shape = horizon_study({"o": c}, known_system(), oc, cfg.plant, [8, 40], 16, 200e-6, workers=1)
    (rows,) = per_shape.values()
    assert list(per_shape) == ["o"] and [r["H"] for r in rows] == [8, 16]
    assert rows[0]["problems"] > 1 and rows[1]["problems"] == 1 and all(r["success"] for r in rows)
    one = solve_stage1(
        dataclasses.replace(
            problem_of(c, known_system(), dataclasses.replace(oc, tolerance_m=200e-6), cfg.plant), n_points=16
        )
    )
    assert rows[1]["T_s"] == pytest.approx(one.duration_s, rel=1e-9)
    assert max(r["max_deviation_um"] for r in rows) <= 200.0 * (1 + 1e-4)


def test_metrics_name_each_group_and_horizon():
    groups = {"letters": [{"H": 8, "T_rel": 1.5, "solve_rel": 0.5}, {"H": 16, "T_rel": 1.0, "solve_rel": 1.0}]}
    assert horizon_metrics(groups) == {
        "letters_T_rel_H8": 1.5,
        "letters_solve_rel_H8": 0.5,
        "letters_T_rel_H16": 1.0,
        "letters_solve_rel_H16": 1.0,
    }
