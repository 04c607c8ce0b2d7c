"""The trade-off of Sec. 2.5 (Fig. 2.11): log-log interpolation on the non-optimised curve, the two
headline numbers, and the curve itself from a group of shapes, against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from ddtp.geometry.contour import pooled_l2
from ddtp.geometry.shapes import circle
from ddtp.optim.tradeoff import (
    add_comparisons,
    baseline_curves,
    baseline_grid,
    compare_to_baseline,
    constant_speed_curve,
    gain_metrics,
    headline_ranges,
    interp_loglog,
    time_at_accuracy,
    tradeoff,
    tradeoff_points,
)

T = np.geomspace(0.5, 50.0, 9)
L2 = 300.0 * T**-1.5  # a power law is a straight line in log-log: the interpolation is exact on it


def test_interpolation_is_exact_on_a_power_law_and_never_extrapolates():
    for t in (0.5, 0.77, 3.0, 49.9):
        assert interp_loglog(T, L2, t) == pytest.approx(300.0 * t**-1.5, rel=1e-12)
    assert interp_loglog(T, L2, 0.49) is None and interp_loglog(T, L2, 51.0) is None
    for level in (200.0, 10.0, 0.9):
        assert time_at_accuracy(T, L2, level) == pytest.approx((level / 300.0) ** (-1 / 1.5), rel=1e-12)
    assert time_at_accuracy(T, L2, 1e4) == T[0]  # reached at the first T already
    assert time_at_accuracy(T, L2, 1e-3) is None  # never reached on the grid


def test_headline_numbers_of_one_point():
    # an optimised point at T = 2 s with a quarter of the curve's L2 there: 75 % gain; the curve
    # reaches that L2 at T 4^(1/1.5) times later, so the point takes 4^(-2/3) of the time
    c = compare_to_baseline(2.0, 0.25 * 300.0 * 2.0**-1.5, T, L2)
    assert c["L2_baseline_same_T"] == pytest.approx(300.0 * 2.0**-1.5)
    assert c["accuracy_gain_pct"] == pytest.approx(75.0)
    assert c["T_baseline_same_L2_s"] == pytest.approx(2.0 * 4.0 ** (1 / 1.5))
    assert c["time_fraction_pct"] == pytest.approx(100.0 * 4.0 ** (-1 / 1.5))
    off = compare_to_baseline(100.0, 1e-4, T, L2)  # beyond the curve on both counts
    assert off == {
        "L2_baseline_same_T": None,
        "accuracy_gain_pct": None,
        "T_baseline_same_L2_s": None,
        "time_fraction_pct": None,
    }


def test_constant_speed_curve_shares_the_time_by_length_and_pools_the_group():
    small, big = circle(0.002, n=400), circle(0.006, n=400).transformed(offset=(0.02, 0.0))
    group = {"small": small, "big": big}
    asked: list[tuple[str, float]] = []

    def make_input(c, t):
        asked.append(("small" if c is small else "big", t))
        return np.array([[t]])

    def run(inputs, labels):  # the output: each shape's vertices pushed out radially by 1 um per second
        assert len(labels) == len(inputs) == 2 * 3 and labels[1] == "T 1.00 s (big)"
        outs = []
        for (name, _), u in zip(asked, inputs):
            c = group[name]
            centre = c.vertices.mean(axis=0)
            v = c.vertices - centre
            outs.append(centre + v * (1.0 + 1e-6 * u[0, 0] / np.linalg.norm(v, axis=1))[:, None])
        return outs

    curve = constant_speed_curve(group, [1.0, 2.0, 4.0], make_input, run)
    assert [n for n, _ in asked] == ["small", "big"] * 3
    for k, total in enumerate([1.0, 2.0, 4.0]):
        (_, ts), (_, tb) = asked[2 * k], asked[2 * k + 1]
        assert ts + tb == pytest.approx(total) and tb / ts == pytest.approx(big.length / small.length)
        # pooled over both shapes' samples (400 each): sqrt of the mean of the squared deviations
        assert curve[k] == pytest.approx(np.sqrt((ts**2 + tb**2) / 2) * 1e-6, rel=1e-6)
    # pooled_l2 is one L2 over all samples, not the mean of the shapes' L2: 400 exact samples of the
    # small circle and 100 of the big one 2 um outside give sqrt(100 (2 um)^2 / 500)
    v = big.vertices[:100] - big.vertices.mean(axis=0)
    out = big.vertices.mean(axis=0) + v * (1.0 + 2e-6 / np.linalg.norm(v, axis=1))[:, None]
    assert pooled_l2(group, {"small": small.vertices, "big": out}) == pytest.approx(2e-6 * np.sqrt(0.2), rel=1e-6)


CIRCLES = {"a": circle(2e-3, 400, name="a"), "b": circle(3e-3, 400, name="b")}


def _npz(shapes, offset_um):
    """A ch2_results file's arrays: each shape's outputs at ``offset_um[kind]`` from a circle's outline."""
    out = {}
    for n in shapes:
        c = CIRCLES[n]
        out[f"{n}/duration_s"] = np.array(1.0)
        out[f"{n}/kinematic_duration_s"] = np.array(2.0)
        for kind, off in offset_um.items():
            out[f"{n}/{kind}"] = _off(c, off * 1e-6)
    return out


def _off(c, d_m):
    """Points at distance ``d_m`` outside circle ``c``."""
    v = c.vertices
    centre = v.mean(axis=0)
    u = (v - centre) / np.linalg.norm(v - centre, axis=1, keepdims=True)
    return v + d_m * u


def test_points_sum_the_times_and_pool_the_l2_per_group():
    kinds = {"optimised/gamma": 5.0, "stage1/gamma": 50.0, "kinematic/gamma": 80.0, "optimised/predicted": 4.0}
    results = {1.0: _npz("ab", kinds), 3.0: _npz("a", {k: 2 * v for k, v in kinds.items() if "predicted" not in k})}
    points = tradeoff_points(results, CIRCLES, {"both": ("a", "b"), "only_b": ("b",)})
    both, only_b = points["both"], points["only_b"]
    assert [p["a_max"] for p in both] == [1.0, 3.0] and [p["a_max"] for p in only_b] == [1.0]  # b not at 3
    assert both[0]["T_s"] == 2.0 and both[0]["T_kinematic_s"] == 4.0 and both[1]["T_s"] == 1.0
    assert both[0]["L2_optimised_um"] == pytest.approx(5.0, rel=1e-3)
    assert both[0]["L2_stage1_um"] == pytest.approx(50.0, rel=1e-3)
    assert both[0]["L2_predicted_um"] == pytest.approx(4.0, rel=1e-3)
    assert both[1]["L2_kinematic_um"] == pytest.approx(160.0, rel=1e-3) and "L2_predicted_um" not in both[1]


def test_comparisons_and_ranges_per_group():
    points = {
        "g": [{"T_s": 2.0, "L2_optimised_um": 0.25 * 300.0 * 2.0**-1.5}, {"T_s": 100.0, "L2_optimised_um": 1e-4}],
        "h": [{"T_s": 1.0, "L2_optimised_um": 1.0}],
    }
    add_comparisons(points, {"g": {"T_s": list(T), "L2_um": list(L2)}})
    first, beyond = points["g"]
    assert first["accuracy_gain_pct"] == pytest.approx(75.0) and "L2_baseline_same_T" not in first
    assert first["L2_baseline_same_T_um"] == pytest.approx(300.0 * 2.0**-1.5)
    assert beyond["accuracy_gain_pct"] is None and beyond["time_fraction_pct"] is None  # beyond the T grid
    assert points["h"] == [{"T_s": 1.0, "L2_optimised_um": 1.0}]  # no curve: left alone
    ranges = headline_ranges(points["g"])
    assert ranges["accuracy_gain_pct"] == (pytest.approx(75.0), pytest.approx(75.0))
    assert headline_ranges(points["h"]) == {"accuracy_gain_pct": None, "time_fraction_pct": None}


def test_baseline_curves_run_each_group_in_order_on_its_own_shapes():
    grid = baseline_grid([1.0, 8.0], 4)
    np.testing.assert_allclose(grid, [1.0, 2.0, 4.0, 8.0])
    seen = []

    def run(group, inputs, labels):
        seen.append((group, len(inputs)))
        return [r + 3e-6 for r in inputs]  # 3 µm off in x and y: the distance is 3 µm at most

    def make(c, t):
        return c.vertices[:: max(1, int(len(c.vertices) / (100 * t)))]

    curves = baseline_curves({"both": ["a", "b"], "one": ["a"]}, CIRCLES, grid, make, run)
    assert seen == [("both", 8), ("one", 4)]
    assert curves["both"]["T_s"] == [1.0, 2.0, 4.0, 8.0]
    assert all(0.0 < v <= 3.0 * np.sqrt(2) + 1e-9 for v in curves["both"]["L2_um"])


def test_the_whole_tradeoff_curves_only_groups_with_points_on_optimised_shapes():
    kinds = {"optimised/gamma": 1.0, "stage1/gamma": 2.0, "kinematic/gamma": 3.0}
    results = {1.0: _npz("ab", kinds)}
    seen = []

    def run(group, inputs, labels):
        seen.append(group)
        return [_off(CIRCLES["a" if len(r) == len(CIRCLES["a"].vertices) else "b"], 2e-6) for r in inputs]

    groups = {"both": ("a", "b"), "none": ("c",)}
    points, curves = tradeoff(results, CIRCLES, groups, ["a"], [1.0, 4.0], lambda c, t: c.vertices, run)
    assert seen == ["both"] and list(curves) == ["both"] and points["none"] == []  # b not optimised: a alone
    assert curves["both"]["L2_um"] == [pytest.approx(2.0, rel=1e-3)] * 2
    # a flat curve at 2 µm against the optimised point's 1 µm at T = 2 s: a gain of 50 %
    assert points["both"][0]["accuracy_gain_pct"] == pytest.approx(50.0, rel=1e-3)
    assert gain_metrics(points) == {"both_gain_pct_a_max_1": pytest.approx(50.0, rel=1e-3)}
    assert gain_metrics({"g": [{"a_max": 3.0, "accuracy_gain_pct": None}]}) == {}
