"""The trade-off of Sec. 2.5 (Fig. 2.11): log-log interpolation on the non-optimised curve, the two
headline numbers, and the curve itself from a group of shapes, against closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from ddtp.geometry.contour import pooled_l2
from ddtp.geometry.shapes import circle
from ddtp.optim.tradeoff import compare_to_baseline, constant_speed_curve, interp_loglog, time_at_accuracy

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
