"""ddtp.ilc.inits: the a_max search, the ILC's input limits, the targets and initial inputs of a duration."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import smoke_config
from ddtp.errors import ArgumentError
from ddtp.geometry.contour import Contour
from ddtp.geometry.references import constant_speed
from ddtp.ilc import inits
from ddtp.ilc.settings import grid_duration, samples_of
from ddtp.optim.stage1 import DurationUnreachable, Stage1Result
from ddtp.optim.two_stage import stage1_handover
from ddtp.status import SolverStatus


def _law(duration_s: float, success: bool = True, length_m: float = 0.02) -> Stage1Result:
    """A stage-1 result along a straight line of ``length_m``: constant speed, T = ``duration_s``."""
    t = np.linspace(0.0, duration_s, 21)
    s = t / duration_s * length_m
    r = np.column_stack([s, np.zeros_like(s)])
    status = SolverStatus.CONVERGED if success else SolverStatus.INFEASIBLE
    return Stage1Result(s, t, r, r, np.zeros_like(t), duration_s, status)


def test_the_sample_grid():
    assert samples_of(0.7825, 400.0) == 314 and samples_of(0.5475, 400.0) == 220
    assert grid_duration(0.7826, 400.0) == pytest.approx(313 / 400)


def test_the_search_finds_the_smallest_fast_enough_a_max_to_its_tolerance():
    """T_1 = 1 / sqrt(a_max), falling in a_max: T = 0.5 s is reached from a_max* = 4 on; 10 steps in
    log a_max over (0.1, 100) pin a_max* from above to a factor 1000^(2^-10)."""
    lines = []
    a, res, trace = inits.search_a_max(lambda a: _law(1.0 / math.sqrt(a)), 0.5, (0.1, 100.0), 10, lines.append)
    assert res.duration_s <= 0.5 and 4.0 <= a < 4.0 * 1000.0 ** (0.5**10) * (1 + 1e-12)
    assert len(trace) == 11 == len(lines) and trace[0] == {"a_max": 100.0, "T_s": 0.1, "success": 1.0}
    assert [t["a_max"] for t in trace if t["T_s"] <= 0.5][-1] == a
    assert lines[0] == "  stage 1 at a_max 100.0000: T 0.1000 s (converged)"


def test_the_search_takes_a_failed_solve_as_too_slow_and_refuses_an_unreachable_duration():
    a, _, trace = inits.search_a_max(lambda a: _law(1.0 / math.sqrt(a), success=a > 9.0), 0.5, (0.1, 100.0), 10)
    assert a > 9.0 and all(t["success"] == 0.0 for t in trace if t["a_max"] <= 9.0)
    with pytest.raises(DurationUnreachable):
        inits.search_a_max(lambda a: _law(1.0 / math.sqrt(a)), 0.05, (0.1, 100.0), 3)


def test_needed_inits_each_once_in_first_use_order():
    camps = [
        SimpleNamespace(duration="main", inits=["constant_speed"]),
        SimpleNamespace(duration="main", inits=["stage1", "constant_speed", "stage2_nl1"]),
        SimpleNamespace(duration="short", inits=["constant_speed"]),
    ]
    assert inits.needed_inits(camps) == {
        "main": ["constant_speed", "stage1", "stage2_nl1"],
        "short": ["constant_speed"],
    }
    assert inits.stage2_networks(["stage1", "stage2_nl2", "stage2_nl1", "stage2_nl2"]) == ["nl2", "nl1"]


@pytest.fixture(scope="module")
def cfg():
    return smoke_config()


def test_the_ilc_limits_the_input_acceleration_to_its_own_a_max(cfg):
    oc = inits.optim_for_ilc(cfg.optim, cfg.plant, cfg.ilc.settings, 0.7)
    assert oc.a_max_m_s2 == 0.7
    assert oc.input_limit_margin * cfg.plant.limits.a_abs_max_m_s2 == pytest.approx(cfg.ilc.settings.a_max_m_s2)
    assert oc.stage1 == cfg.optim.stage1 and oc.tolerance_m == cfg.optim.tolerance_m


LINE = Contour(np.array([[0.0, 0.0], [0.01, 0.0], [0.02, 0.0]]), closed=False, name="line")


def test_the_constant_speed_start(cfg):
    rate = float(cfg.plant.input_rate_hz)
    arrays, info = inits.initial_inputs(
        LINE, None, 0.1, ["constant_speed"], cfg.optim, cfg.plant, cfg.ilc.settings, (0.1, 3.0), 2, {}
    )
    assert list(arrays) == ["constant_speed/target", "constant_speed/u0"] and info == {
        "duration_s": 0.1,
        "samples": 41,
        "inits": {},
    }
    np.testing.assert_array_equal(arrays["constant_speed/target"], constant_speed(LINE, 0.1, rate))
    u = arrays["constant_speed/u0"]
    a_in = cfg.optim.input_limit_margin * cfg.plant.limits.a_abs_max_m_s2 / rate**2
    assert u.shape == (41, 2) and np.abs(np.diff(u, 2, axis=0)).max() <= a_in * (1 + 1e-6)


def test_the_stage1_start_stretches_the_time_law_to_the_duration(cfg, monkeypatch):
    """Stage 1 (a stand-in: a line at constant speed in T_1 = 0.09 / sqrt(a_max) s) at the a_max found;
    its time law stretched from T_1 <= T to T, so the surrogate target ends at the line's end at T."""
    seen = []

    def stage1_at(contour, lti, optim, plant, settings, a):
        seen.append(a)
        return _law(0.09 / math.sqrt(a))

    monkeypatch.setattr(inits, "stage1_at", stage1_at)
    rate = float(cfg.plant.input_rate_hz)
    arrays, info = inits.initial_inputs(
        LINE, None, 0.1, ["stage1"], cfg.optim, cfg.plant, cfg.ilc.settings, (0.1, 3.0), 6, {}
    )
    a = info["a_max_m_s2"]
    assert 0.81 <= a < 0.81 * (3.0 / 0.1) ** (0.5**6) * (1 + 1e-12) and a in seen
    assert info["stage1_T_s"] <= 0.1 and info["stretch"] == pytest.approx(0.1 / info["stage1_T_s"])
    assert info["stretch"] >= 1.0 and [s["a_max"] for s in info["search"]] == seen
    xi = arrays["stage1/target"]
    n = samples_of(0.1, rate)
    assert xi.shape == (n, 2) and xi[-1] == pytest.approx([0.02, 0.0]) and xi[0] == pytest.approx([0.0, 0.0])
    # the stretched law is at constant speed: the target advances the same every sample
    np.testing.assert_allclose(np.diff(xi[:, 0]), 0.02 / (n - 1), rtol=1e-9)
    assert arrays["stage1/u0"].shape == (n, 2) and list(arrays) == ["stage1/target", "stage1/u0"]


def test_an_unknown_start_or_a_missing_network_names_the_argument(cfg):
    args = (cfg.optim, cfg.plant, cfg.ilc.settings, (0.1, 3.0), 2)
    with pytest.raises(ArgumentError, match=r"'inits'.*stage3"):
        inits.initial_inputs(LINE, None, 0.1, ["constant_speed", "stage3"], *args, {})
    with pytest.raises(ArgumentError, match=r"'stage2_models'.*stage2_nl2"):
        inits.initial_inputs(LINE, None, 0.1, ["stage2_nl2"], *args, {"nl1": None})


def test_the_stage1_start_is_what_chapter_2_hands_to_stage_2(cfg, monkeypatch):
    """u_0 and Xi of ``stage1``: :func:`ddtp.optim.two_stage.stage1_handover` of the stretched law, with
    the input limited as the ILC's (its input resampled and projected, the surrogate target on N samples)."""
    monkeypatch.setattr(inits, "stage1_at", lambda *args: _law(0.09 / math.sqrt(args[-1])))
    arrays, info = inits.initial_inputs(
        LINE, None, 0.1, ["stage1"], cfg.optim, cfg.plant, cfg.ilc.settings, (0.1, 3.0), 6, {}
    )
    oc = inits.optim_for_ilc(cfg.optim, cfg.plant, cfg.ilc.settings, info["a_max_m_s2"])
    law = _law(info["stage1_T_s"]).stretched(0.1)
    xi, u0 = stage1_handover(LINE, law, oc, cfg.plant, samples=41)
    np.testing.assert_array_equal(arrays["stage1/target"], xi)
    np.testing.assert_array_equal(arrays["stage1/u0"], u0)
    a_in = cfg.ilc.settings.a_max_m_s2 / float(cfg.plant.input_rate_hz) ** 2  # the ILC's a_max (3.12e)
    assert np.abs(np.diff(u0, 2, axis=0)).max() <= a_in * (1 + 1e-6)


def test_every_duration_on_the_grid_and_the_logged_numbers(cfg, monkeypatch):
    monkeypatch.setattr(inits, "stage1_at", lambda *args: _law(0.09 / math.sqrt(args[-1])))
    lines = []
    args = (cfg.optim, cfg.plant, cfg.ilc.settings, (0.1, 3.0), 4, {})
    durations = {"main": 0.1001, "short": 0.05, "unused": 9.0}
    needs = {"main": ["constant_speed", "stage1"], "short": ["constant_speed"]}
    arrays, info = inits.campaign_inits(LINE, None, durations, needs, *args, log=lines.append)
    assert list(arrays) == [
        "main/constant_speed/target",
        "main/constant_speed/u0",
        "main/stage1/target",
        "main/stage1/u0",
        "short/constant_speed/target",
        "short/constant_speed/u0",
    ]
    assert list(info) == ["main", "short"] and info["main"]["duration_s"] == pytest.approx(0.1)  # on the grid
    assert arrays["short/constant_speed/u0"].shape == (21, 2) and info["short"]["samples"] == 21
    assert lines[-1] == "short: T 0.0500 s, N 21, inits ['constant_speed']"
    assert inits.search_metrics(info) == {
        "main_a_max": info["main"]["a_max_m_s2"],
        "main_stretch": info["main"]["stretch"],
    }
    with pytest.raises(ArgumentError, match=r"'durations_s'.*\['short'\]"):
        inits.campaign_inits(LINE, None, {"main": 0.1}, needs, *args)
