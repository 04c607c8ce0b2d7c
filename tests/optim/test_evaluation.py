"""ddtp.optim.evaluation: a two-stage result scored against its baselines (Table 2.2's rows), and a
user's part against the raw constant-speed input, on hand-made results and fake twins."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from ddtp.errors import ArgumentError, PlantLimitError
from ddtp.geometry.contour import Contour
from ddtp.geometry.kinematics import time_optimal_profile
from ddtp.geometry.references import constant_speed
from ddtp.optim.evaluation import (
    all_improve,
    case_metrics,
    evaluate_case,
    evaluate_on_twin,
    evaluation_inputs,
    part_metrics,
    part_summary,
    tradeoff_on_twin,
    twin_against_baseline,
)
from ddtp.optim.stage1 import Stage1Result
from ddtp.optim.two_stage import TwoStageResult, constant_speed_input, hold
from ddtp.status import SolverStatus

LINE = Contour(np.array([[0.1, 0.1], [0.102, 0.1]]), closed=False, name="line")


def two_stage(cfg, stage2=None):
    """Stage 1 along LINE in 1 s at the input rate (no solve), with the held tail of conf/optim."""
    rate = float(cfg.plant.input_rate_hz)
    m = int(rate) + 1
    xi = np.column_stack([np.linspace(0.1, 0.102, m), np.full(m, 0.1)])
    s = np.linspace(0.0, 2e-3, 3)
    pts = np.column_stack([0.1 + s, np.full(3, 0.1)])
    res1 = Stage1Result(s, np.array([0.0, 0.5, 1.0]), pts, pts, np.zeros(3), 1.0, SolverStatus.CONVERGED)
    settle = round(cfg.optim.settle_s * rate)
    return TwoStageResult(LINE, rate, settle, res1, xi, xi.copy(), stage2)


def test_the_four_inputs_share_the_held_tail(cfg):
    res = two_stage(cfg)
    inputs, prof = evaluation_inputs(res, cfg.optim, cfg.plant)
    assert list(inputs) == ["optimised", "stage1", "baseline", "kinematic"]
    np.testing.assert_array_equal(inputs["optimised"], res.r_m)
    np.testing.assert_array_equal(inputs["stage1"], hold(res.r_stage1_m, res.settle))
    np.testing.assert_array_equal(inputs["baseline"], constant_speed_input(LINE, res.duration_s, cfg.optim, cfg.plant))
    assert prof.duration == pytest.approx(
        time_optimal_profile(LINE, cfg.optim.a_max_m_s2, cfg.optim.v_max_m_s, ds=2e-5).duration
    )
    assert all(np.array_equal(r[-res.settle :], np.repeat(r[-1:], res.settle, axis=0)) for r in inputs.values())


def test_a_case_scores_each_input_and_the_improvement(cfg):
    res = two_stage(cfg)
    inputs, prof = evaluation_inputs(res, cfg.optim, cfg.plant)
    offsets = {"optimised": 1e-6, "stage1": 8e-6, "baseline": 4e-6, "kinematic": 3e-6}
    outs = [r + [0.0, offsets[k]] for k, r in inputs.items()]  # each at a known distance from the line
    with pytest.raises(ArgumentError):
        evaluate_case(res, inputs, outs, prof, (None, None))
    predicted = SimpleNamespace(gamma_m=res.xi_bar_m + [0.0, 2e-6])
    res = SimpleNamespace(**{**vars(res), "stage2": predicted, "wall_s": 1.5}, duration_s=res.duration_s)
    res.summary = lambda: {"success": True}
    models = [SimpleNamespace(predict=lambda rs: [np.asarray(r) for r in rs])] * 2
    case, traces = evaluate_case(res, inputs, outs, prof, models)
    assert case["twin_um"]["baseline"]["L2_um"] == pytest.approx(4.0)
    assert case["twin_um"]["stage1"]["Linf_um"] == pytest.approx(8.0)
    assert case["predicted_um"]["optimised"]["L1_um"] == pytest.approx(2.0)
    assert case["improvement_pct"] == {k: pytest.approx(75.0) for k in ("L1_um", "L2_um", "Linf_um")}
    assert case["ann_sigma_um"] == {"x": pytest.approx(0.0), "y": pytest.approx(0.0)}  # a constant error
    assert case["solve_s"] == 1.5 and case["success"] and case["kinematic_duration_s"] == prof.duration
    assert list(traces)[:2] == ["optimised/r", "optimised/gamma"] and traces["duration_s"] == res.duration_s
    assert all_improve({"r": case}) and not all_improve({"r": case, "c": {"improvement_pct": {"L2_um": -1.0}}})


class FakeTwin:
    """Returns each input 1 µm off the line (y) per input's position; refuses what ``refuse`` names."""

    input_dt = 1 / 400

    def __init__(self, refuse=False):
        self.refuse, self.names = refuse, None
        self.guard = SimpleNamespace(check=self.check)

    def check(self, r, dt, name):
        if self.refuse:
            raise PlantLimitError(f"{name}: too fast")

    def run(self, inputs, rng, names):
        self.names = names
        return [r + [0.0, 1e-6 * (k + 1)] for k, r in enumerate(inputs)]


def test_a_part_on_the_twin_beside_the_raw_baseline(cfg):
    res = two_stage(cfg)
    out = twin_against_baseline(res, FakeTwin(), np.random.default_rng(0))
    assert out["twin_um"]["optimised"]["L2_um"] == pytest.approx(1.0)
    assert out["twin_um"]["baseline"]["L2_um"] == pytest.approx(2.0)
    twin = FakeTwin(refuse=True)
    out = twin_against_baseline(res, twin, np.random.default_rng(0))
    assert twin.names == ["optimised"] and out["twin_um"]["baseline"] is None and "too fast" in out["baseline_refused"]
    assert len(constant_speed(LINE, res.duration_s, res.rate_hz)) == len(res.xi_bar_m)


def solved(cfg, offset_m=2e-6):
    """``two_stage`` with a stage-2 stand-in whose prediction is ``offset_m`` off the line (y)."""
    res = two_stage(cfg)
    res.stage2 = SimpleNamespace(
        r_m=res.xi_bar_m, gamma_m=res.xi_bar_m + [0.0, offset_m], status="converged", message="ok", success=True
    )
    res.stage2.stats, res.stage2.objective, res.stage2.axes = {"solve_s": 0.1}, 1.0, []
    res.stage1.stats.update(iterations=3, solve_s=0.2, n_points=3)
    return res


def test_shapes_run_on_the_twin_in_order_and_their_headline_numbers(cfg):
    twin = SimpleNamespace(calls=[])

    def run(inputs, rng, names):  # the k-th input of a call 1 µm off the line per position
        twin.calls.append(names)
        return [r + [0.0, 1e-6 * (k + 1)] for k, r in enumerate(inputs)]

    twin.run = run
    models = [SimpleNamespace(predict=lambda rs: [np.asarray(r) for r in rs])] * 2
    res = solved(cfg)
    cases, traces = evaluate_on_twin(["p", "q"], [res, res], cfg.optim, cfg.plant, twin, None, models)
    assert twin.calls == [[f"{n} {k}" for k in ("optimised", "stage1", "baseline", "kinematic")] for n in "pq"]
    assert list(cases) == ["p", "q"] and "q/optimised/gamma" in traces and "p/xi_bar" in traces
    # optimised 1 µm off, baseline (third) 3 µm off
    assert cases["p"]["improvement_pct"]["L2_um"] == pytest.approx(100.0 * (1 - 1 / 3))
    m = case_metrics(cases)
    assert list(m) == [
        "p_T_s",
        "p_L2_optimised_um",
        "p_L2_baseline_um",
        "q_T_s",
        "q_L2_optimised_um",
        "q_L2_baseline_um",
    ]
    assert m["p_T_s"] == pytest.approx(1.0) and m["q_L2_baseline_um"] == pytest.approx(3.0)


def test_a_parts_summary_and_its_tracked_numbers(cfg):
    res = solved(cfg)
    summary = part_summary(res, res.xi_bar_m + [0.0, 5e-6], cfg.optim, "lin")
    assert summary["contour"] == "line" and summary["length_m"] == pytest.approx(2e-3)
    assert summary["predicted_um"]["Linf_um"] == pytest.approx(5.0) and summary["model"] == "lin"
    assert summary["settle_s"] == pytest.approx(cfg.optim.settle_s) and summary["stage2_status"] == "converged"
    assert part_metrics(summary) == {
        "duration_s": pytest.approx(1.0),
        **{f"predicted_{k}": pytest.approx(5.0) for k in ("L1_um", "L2_um", "Linf_um")},
    }
    summary.update(twin_against_baseline(res, FakeTwin(), np.random.default_rng(0)))
    assert part_metrics(summary)["twin_L2_um"] == pytest.approx(1.0)


def test_the_tradeoff_runs_the_projected_baselines_on_the_twin(cfg):
    twin = FakeTwin()
    results = {1.0: {"line/duration_s": np.array(1.0), "line/kinematic_duration_s": np.array(0.5)}}
    for kind, off in (("optimised", 1e-6), ("stage1", 2e-6), ("kinematic", 3e-6)):
        results[1.0][f"line/{kind}/gamma"] = LINE.vertices + [0.0, off]
    points, curves = tradeoff_on_twin(
        results, {"line": LINE}, {"g": ("line",)}, ["line"], [0.5, 2.0], cfg.optim, cfg.plant, twin, None
    )
    assert twin.names == ["g baseline T 0.50 s (line)", "g baseline T 2.00 s (line)"]
    assert curves["g"]["L2_um"] == [pytest.approx(1.0), pytest.approx(2.0)]  # FakeTwin: k µm off
    assert points["g"][0]["L2_optimised_um"] == pytest.approx(1.0)
