"""ddtp.ilc.seeds: runs over seeds, the paired comparison and the step-size verdict."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from ddtp.ilc.seeds import (
    FAILS,
    HIGHER,
    HOLDS,
    LOWER,
    NOT_SHOWN,
    TIE,
    best_rate,
    combined_status,
    compare,
    finding,
    summarise,
)
from ddtp.status import SolverStatus


def test_summary_of_seeds_of_different_lengths():
    s = summarise([[10.0, 4.0, 2.0], [12.0, 6.0], [8.0, 5.0, 3.0]])  # the second seed stopped after one iteration
    assert s.seeds == 3 and s.rms.shape == (3, 3) and s.trials.tolist() == [3, 2, 3]
    np.testing.assert_allclose(s.mean, [10.0, 5.0, 11.0 / 3.0])  # it counts with its last rms from then on
    np.testing.assert_allclose(s.sd, [2.0, 1.0, np.std([2.0, 6.0, 3.0], ddof=1)])
    np.testing.assert_allclose(s.at(1), [4.0, 6.0, 5.0])
    np.testing.assert_allclose(s.at(None), [2.0, 6.0, 3.0])
    np.testing.assert_allclose(s.at(9), [2.0, 6.0, 3.0])
    assert s.mean[-1] == pytest.approx(s.at(None).mean())  # the curve's end is the value after the last
    assert summarise([[3.0, 1.0]]).sd.tolist() == [0.0, 0.0]
    with pytest.raises(ValueError):
        summarise([[1.0], []])
    with pytest.raises(ValueError):
        summarise([[1.0, float("nan"), 2.0]])


def test_paired_comparison_against_students_t():
    rng = np.random.default_rng(0)
    common = rng.normal(30.0, 5.0, 6)  # the seeds' shared noise: large, cancels in the pairs
    a = common + rng.normal(0.0, 0.1, 6)
    b = common + 1.0 + rng.normal(0.0, 0.1, 6)
    c = compare(a, b)
    d = b - a
    assert c.seeds == 6 and c.diff == pytest.approx(d.mean())
    assert c.half_width == pytest.approx(stats.t.ppf(0.975, 5) * d.std(ddof=1) / np.sqrt(6))
    assert c.verdict == LOWER  # a 1 µm gap under a 5 µm spread of the seeds, found by the pairing
    assert compare(b, a).verdict == HIGHER
    # the interval agrees with scipy's paired t-test at 5 %
    assert (stats.ttest_rel(b, a).pvalue < 0.05) == (c.verdict != TIE)
    for _ in range(20):  # the interval and the t-test agree on every draw, near and far from a tie
        e = a + rng.normal(0.3, 1.0, 6)
        assert (stats.ttest_rel(e, a).pvalue < 0.05) == (compare(a, e).verdict != TIE)
    assert compare([1.0], [2.0]).verdict == TIE  # one seed says nothing
    with pytest.raises(ValueError):
        compare([1.0, 2.0], [1.0])


def test_indistinguishable_when_the_interval_holds_zero():
    c = compare([1.0, 2.0, 3.0, 4.0], [1.5, 1.5, 3.5, 3.5])  # d = +-0.5, mean 0
    assert c.diff == pytest.approx(0.0) and c.verdict == TIE


def test_best_rate_inside_and_outside_the_range():
    cs = [0.1, 0.3, 0.5, 0.7, 1.0]
    seeds = np.random.default_rng(1).normal(0.0, 0.05, 4)
    bowl = [[10.0 + 20 * (cv - 0.45) ** 2 + s for s in seeds] for cv in cs]  # best near 0.45
    v = best_rate(cs, bowl, 0.3, 0.6)
    assert v.inside_c == 0.5 and v.best_c == 0.5 and v.outside_c == 0.7 and v.verdict == LOWER
    ramp = [[20.0 - 5 * cv + s for s in seeds] for cv in cs]  # larger c always better
    v = best_rate(cs, ramp, 0.3, 0.6)
    assert v.best_c == 1.0 and v.inside_c == 0.5 and v.outside_c == 1.0 and v.verdict == HIGHER
    flat = [[10.0 + s + 0.01 * i * (-1) ** j for j, s in enumerate(seeds)] for i, _ in enumerate(cs)]
    assert best_rate(cs, flat, 0.3, 0.6).verdict == TIE
    only_inside = best_rate([0.3, 0.5], [[2.0, 2.1], [1.0, 1.1]], 0.3, 0.6)
    assert only_inside.outside_c is None and only_inside.verdict == TIE  # nothing to compare the range with
    with pytest.raises(ValueError):
        best_rate([0.1, 0.9], [[1.0], [2.0]], 0.3, 0.6)


def test_combined_status():
    assert combined_status(["converged", "converged"]) == SolverStatus.CONVERGED
    assert combined_status(["converged", "max_iterations"]) == SolverStatus.MAX_ITERATIONS
    assert combined_status(["max_iterations", "qp_failed", "converged"]) == SolverStatus.QP_FAILED


def test_a_finding_over_several_comparisons():
    assert finding([LOWER, LOWER]) == HOLDS
    assert finding([LOWER, TIE]) == NOT_SHOWN
    assert finding([LOWER, HIGHER, LOWER]) == FAILS
    assert finding([TIE]) == NOT_SHOWN
    with pytest.raises(ValueError):
        finding([])
