"""The ablation's variants and its verdict (the stage itself runs in the smoke DAG)."""

from __future__ import annotations

from math import nan

import pytest

from conftest import smoke_config
from ddtp.errors import ConfigError
from ddtp.pipeline.ablation import OURS, _verdict, variant_settings


def test_each_variant_changes_only_its_settings():
    cfg = smoke_config()
    v = variant_settings(cfg)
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
    v = variant_settings(smoke_config("+optim.ablation.variants.long={stage1:{max_iterations:7}}"))
    assert v["long"].stage1.max_iterations == 7


@pytest.mark.parametrize(
    "override, key",
    [
        ("+optim.ablation.variants.typo={stage1:{smothness_weight:1.0}}", "optim.ablation.variants.typo"),
        ("+optim.ablation.variants.ours={stage2:{input_smoothness:0.0}}", "optim.ablation.variants.ours"),
    ],
)
def test_a_bad_variant_names_its_key(override, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        variant_settings(smoke_config(override))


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
    lines = _verdict(ours + better + slower + worse_once + failed + never)
    assert "`a`: mean twin L2 20.0 → 18.0 µm, 25.0 → 24.0 µm" in lines[1] and "default should follow" in lines[1]
    assert lines[2].endswith("ours stays.") and "+5.0 %" in lines[2]
    assert lines[3].endswith("ours stays.")
    assert "30.0 → 10.0 µm" in lines[4] and "4/5 at a_max 1" in lines[4] and lines[4].endswith("ours stays.")
    assert "0/5 at a_max 1, 1/5 at a_max 3" in lines[5] and "(a_max 3)" in lines[5] and lines[5].endswith("ours stays.")
