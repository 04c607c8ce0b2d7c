"""The ablation's variants, its rows, summary and verdict (the stage itself runs in the smoke DAG)."""

from __future__ import annotations

from math import nan
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import smoke_config
from ddtp.errors import ArgumentError
from ddtp.geometry.contour import Contour
from ddtp.optim import ablation
from ddtp.optim.ablation import (
    OURS,
    case_rows,
    run_cases,
    settings_text,
    summarise,
    summary_metrics,
    variant_settings,
    verdict,
)


def variants_of(cfg):
    ab = cfg.optim.ablation
    return variant_settings(cfg.optim, ab.variants, ab.max_iterations)


def test_each_variant_changes_only_its_settings():
    cfg = smoke_config()
    v = variants_of(cfg)
    assert list(v) == [OURS, *cfg.optim.ablation.variants]
    assert v["tolerance_as_constraint"].stage1.tolerance_penalty is None
    assert v["tolerance_as_constraint"].stage1.end_condition == cfg.optim.stage1.end_condition
    assert v["no_held_tail"].stage1.end_condition == "free" and cfg.optim.stage1.end_condition == "hold"
    assert v["no_input_smoothness"].stage2.input_smoothness == 0.0 != cfg.optim.stage2.input_smoothness
    assert v["smoothness_weight_1"].stage1.smoothness_weight == 1.0
    assert v["constant_speed_start"].stage1.initial_guess == "constant_speed" != cfg.optim.stage1.initial_guess
    assert v[OURS] is cfg.optim
    budget = cfg.optim.ablation.max_iterations
    assert budget != cfg.optim.stage1.max_iterations
    assert all(v[name].stage1.max_iterations == budget for name in cfg.optim.ablation.variants)


def test_a_variant_may_set_its_own_budget():
    v = variants_of(smoke_config("+optim.ablation.variants.long={stage1:{max_iterations:7}}"))
    assert v["long"].stage1.max_iterations == 7


@pytest.mark.parametrize(
    "override, key",
    [
        ("+optim.ablation.variants.typo={stage1:{smothness_weight:1.0}}", "variants.typo"),
        ("+optim.ablation.variants.ours={stage2:{input_smoothness:0.0}}", "variants.ours"),
    ],
)
def test_a_bad_variant_names_its_argument(override, key):
    with pytest.raises(ArgumentError) as err:
        variants_of(smoke_config(override))
    assert err.value.argument == key


def row(variant, a, t_rel, l2, ours_l2, converged="5/5"):
    return {
        "variant": variant,
        "a_max": a,
        "T / ours": t_rel,
        "twin L2 µm": l2,
        "ours on those shapes µm": ours_l2,
        "stage 1 converged": converged,
    }


def test_the_verdict_asks_for_the_thesis_form_only_when_it_wins_at_every_a_max():
    ours = [row(OURS, 1.0, 1.0, 20.0, 20.0), row(OURS, 3.0, 1.0, 25.0, 25.0)]
    better = [row("a", 1.0, 0.99, 18.0, 20.0), row("a", 3.0, 1.0, 24.0, 25.0)]
    slower = [row("b", 1.0, 1.05, 10.0, 20.0), row("b", 3.0, 0.9, 20.0, 25.0)]  # more accurate but slower at a_max 1
    worse_once = [row("c", 1.0, 0.9, 19.0, 20.0), row("c", 3.0, 0.9, 26.0, 25.0)]
    # better where it converged, but one stage 1 failed: compared with ours on the other shapes only
    failed = [row("d", 1.0, 1.0, 10.0, 30.0, "4/5"), row("d", 3.0, 1.0, 12.0, 25.0)]
    never = [row("e", 1.0, nan, nan, nan, "0/5"), row("e", 3.0, 0.5, 5.0, 25.0, "1/5")]
    lines = verdict(ours + better + slower + worse_once + failed + never)
    assert "`a`: mean twin L2 20.0 → 18.0 µm, 25.0 → 24.0 µm" in lines[1] and "default should follow" in lines[1]
    assert lines[2].endswith("ours stays.") and "+5.0 %" in lines[2]
    assert lines[3].endswith("ours stays.")
    assert "30.0 → 10.0 µm" in lines[4] and "4/5 at a_max 1" in lines[4] and lines[4].endswith("ours stays.")
    assert "0/5 at a_max 1, 1/5 at a_max 3" in lines[5] and "(a_max 3)" in lines[5] and lines[5].endswith("ours stays.")


def test_settings_text_names_each_key_with_its_path():
    change = {"stage1": {"smoothness_weight": 1.0, "tolerance_penalty": None}, "stage2": {"horizon_samples": 11}}
    assert settings_text(change) == (
        "`optim.stage1.smoothness_weight = 1.0`, `optim.stage1.tolerance_penalty = None`, "
        "`optim.stage2.horizon_samples = 11`"
    )


LINE = Contour(np.array([[0.0, 0.0], [0.01, 0.0]]), closed=False, name="line")


def result(duration_s, offset_m, converged=True, wall_s=1.0):
    """A two-stage result along LINE at a distance ``offset_m`` from it (the fake twin returns its input)."""
    r = np.column_stack([np.linspace(0.0, 0.01, 11), np.full(11, offset_m)])
    return SimpleNamespace(
        duration_s=duration_s,
        wall_s=wall_s,
        r_m=r,
        stage1=SimpleNamespace(success=converged, status="converged" if converged else "max_iterations"),
        stage2=SimpleNamespace(status="converged") if converged else None,
    )


def test_rows_score_a_variant_against_ours_only_where_both_converged():
    keys = [(OURS, 1.0, "a"), (OURS, 1.0, "b"), ("v", 1.0, "a"), ("v", 1.0, "b")]
    results = [result(1.0, 2e-6), result(2.0, 4e-6), result(0.5, 1e-6, wall_s=3.0), result(3.0, 9e-6, False, 5.0)]
    calls = []

    def run(inputs):
        calls.append(len(inputs))
        return [r.copy() for r in inputs]

    rows = case_rows(keys, results, {"a": LINE, "b": LINE}, run)
    assert calls == [2, 1]  # one run per variant, its solved cases only
    by = {(r["variant"], r["shape"]): r for r in rows}
    assert by[("v", "a")]["twin_L2_um"] == pytest.approx(1.0) and by[("v", "a")]["T_over_ours"] == pytest.approx(0.5)
    failed = by[("v", "b")]
    assert np.isnan(failed["twin_L2_um"]) and np.isnan(failed["T_over_ours"]) and not failed["scored"]
    assert failed["stage2_status"] == "" and failed["stage1_status"] == "max_iterations"
    assert all(by[(OURS, s)]["T_over_ours"] == 1.0 for s in "ab")
    summary = summarise(rows, [OURS, "v"], [1.0])
    assert [s["stage 1 converged"] for s in summary] == ["2/2", "1/2"]
    ours, v = summary
    assert ours["twin L2 µm"] == pytest.approx(3.0) and ours["ours on those shapes µm"] == pytest.approx(3.0)
    # the variant against ours on shape a alone, the solve time over both cases
    assert v["twin L2 µm"] == pytest.approx(1.0) and v["ours on those shapes µm"] == pytest.approx(2.0)
    assert v["T / ours"] == pytest.approx(0.5) and v["solve s"] == pytest.approx(4.0)


def test_run_cases_solves_every_case_in_order_and_runs_each_variant_on_its_own_seeded_stream(monkeypatch):
    """The cases (variant, a_max, shape) in that order, each variant's settings at that a_max, stage 1
    failures not refined, and every variant's twin run drawing from a fresh generator of one seed."""
    solved, drawn = [], []

    def optimise_many(jobs, lti, models, plant, workers, refine_failed):
        solved.extend((c.name, dict(s)) for c, s in jobs)
        assert (lti, models, plant, workers, refine_failed) == ("lti", "models", "plant", 3, False)
        return [result(1.0 + k, 1e-6 * (k + 1), converged=k != 2) for k in range(len(jobs))]

    class Twin:
        def __init__(self, plant):
            assert plant == "plant"

        def run(self, inputs, rng):
            drawn.append(rng.random())
            return [r.copy() for r in inputs]

    monkeypatch.setattr(ablation, "optimise_many", optimise_many)
    monkeypatch.setattr(ablation, "StageTwin", Twin)
    a, b = (Contour(LINE.vertices, closed=False, name=n) for n in "ab")
    variants = {OURS: {"a_max_m_s2": 0.0, "w": 1}, "v": {"a_max_m_s2": 0.0, "w": 2}}
    rows = run_cases({"a": a, "b": b}, variants, [1, 3.0], "lti", "models", "plant", seed=7, workers=3)
    keys = [(r["variant"], r["a_max_m_s2"], r["shape"]) for r in rows]
    assert keys == [(v, a_, s) for v in (OURS, "v") for a_ in (1.0, 3.0) for s in "ab"]
    assert [(name, s["w"], s["a_max_m_s2"]) for name, s in solved] == [
        (s, w, a_) for w in (1, 2) for a_ in (1.0, 3.0) for s in "ab"
    ]
    assert drawn == [np.random.default_rng(7).random()] * 2  # one stream per variant, the same seed
    assert rows[2]["converged"] is False and np.isnan(rows[2]["twin_L2_um"])
    assert rows[1]["twin_L2_um"] == pytest.approx(2.0)  # the second case's input, 2 µm off the line


def test_summary_metrics_name_each_answered_row():
    summary = [row(OURS, 1.0, 1.0, 20.0, 20.0), row("v", 3.0, 0.9, 12.5, 25.0), row("w", 1.0, nan, nan, nan, "0/5")]
    assert summary_metrics(summary) == {"ours/a_max_1/L2_um": 20.0, "v/a_max_3/L2_um": 12.5}
