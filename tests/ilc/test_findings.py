"""ddtp.ilc.findings: the thesis's two findings of Sec. 3.6 tested on seeded runs, the campaigns' table,
and its report (templates/ilc_campaigns.md.j2)."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import thesis_headlines
from ddtp.ilc import findings as f
from ddtp.ilc.campaign import TrialRun
from ddtp.ilc.seeds import FAILS, HOLDS, LOWER, TIE, compare
from ddtp.ilc.summary import summarise_run
from ddtp.reports import render

THESIS = thesis_headlines(3)  # the thesis's numbers, as the stages read them


def _run(gradient, init, c, curves):
    """A run's summary over its seeds; ``curves``: each seed's rms per trial."""
    return summarise_run(gradient, init, c, list(range(len(curves))), [TrialRun(list(map(float, r))) for r in curves])


def _campaign(process, *runs, samples=314):
    return {
        "process": process,
        "samples": samples,
        "seeds": runs[0]["seeds"],
        "runs": {str(i): r for i, r in enumerate(runs)},
    }


def _curves(start, end, trials, noise):
    """One curve per seed, from ``start`` to ``end`` geometrically, the seed's ``noise`` added."""
    return [list(np.geomspace(start, end, trials) + n) for n in noise]


def test_reached_and_the_stepsize_counts_follow_the_shortest_seed():
    long, short = (
        _run("LM", "stage1", 0.5, [[9.0] * 13, [9.0] * 13]),
        _run("NL1", "stage1", 0.5, [[9.0] * 13, [9.0] * 6]),
    )
    assert f.reached(long) == 12 and f.reached(long, short) == 5
    assert f.stepsize_counts([long]) == [10, 12] and f.stepsize_counts([long, short]) == [5]


def test_lm_lower_than_nl1_on_every_seed_holds():
    noise = [0.0, 0.3, -0.2]
    sim = _campaign(
        "nl2",
        _run("LM", "constant_speed", 0.5, _curves(300, 20, 6, noise)),
        _run("NL1", "constant_speed", 0.5, _curves(300, 30, 6, [0.1, 0.2, 0.0])),
        _run("NL1-smooth", "constant_speed", 0.5, _curves(300, 10, 6, noise)),  # not NL1: not compared
    )
    pairs = f.lm_beats_nl1({"sim": sim})
    assert [(p.campaign, p.init, p.c, p.iterations) for p in pairs] == [("sim", "constant_speed", 0.5, 5)]
    cmp = pairs[0].comparison
    assert cmp.verdict == LOWER and cmp.diff == pytest.approx(10.0 + np.mean([0.1, -0.1, 0.2]))
    found = f.assess_findings({"sim": sim}, THESIS["best_step_size_c"])
    assert found.models_verdict == HOLDS and found.rates is None
    m = found.metrics()
    assert list(m) == ["lm_beats_nl1"] and m["lm_beats_nl1"]["comparisons"][0]["lm"] == LOWER
    # one seed: nothing is known, the interval has no end (null in JSON)
    one = f.record(compare([1.0], [2.0]))
    assert one["half_width"] is None and one["diff"] == 1.0 and one["seeds"] == 1


def test_a_rate_outside_the_range_that_is_lower_fails_the_finding():
    noise = [0.0, 0.1, -0.1]
    runs = [_run("LM", "stage1", c, _curves(200, end, 12, noise)) for c, end in ((0.2, 40), (0.5, 30), (0.9, 20))]
    found = f.assess_findings({"sim_stepsize": _campaign("nl2", *runs)}, [0.3, 0.6])
    assert found.models is None and found.rates_verdict == FAILS
    tests = found.rates[("LM", "stage1")]
    assert list(tests) == [10, 11] and tests[11].inside_c == 0.5 and tests[11].outside_c == 0.9 == tests[11].best_c
    m = found.metrics()["best_c_in_range"]
    assert m["range"] == [0.3, 0.6] and m["groups"][0]["counts"]["11"]["range"] == "higher"
    # no c in the range: not tested; every c in it: nothing to compare with
    assert f.assess_findings({"sim_stepsize": _campaign("nl2", runs[0])}, [0.3, 0.6]).rates_verdict == f.NOT_TESTED
    inside = f.assess_findings({"sim_stepsize": _campaign("nl2", runs[1])}, [0.3, 0.6])
    assert inside.rates[("LM", "stage1")][10].comparison is None and inside.rates_verdict == "not shown"


def test_the_table_rows_beside_the_thesis():
    twin = _campaign(
        "twin",
        _run("LM", "constant_speed", 0.5, [[300.0] + [20.0] * 12, [310.0] + [22.0] * 12]),
        _run("LM", "stage2_nl1", 0.5, [[15.0] * 5, [17.0] * 5]),
    )
    twin["runs"]["0"]["jacobian_s_median"], twin["runs"]["0"]["qp_s_median"] = 0.002, 0.01
    sim = _campaign("nl2", _run("NL1", "stage1", 0.5, [[100.0, 50.0]]))
    rows = f.campaign_rows({"twin_inits": twin, "sim_inits": sim}, THESIS)
    assert [r["init"] for r in rows] == ["non-optimised", "stage 2 (NL1)", "stage 1"]
    r0, r1, r2 = rows
    assert (r0["rms_after_9_um"], r0["rms_after_9_sd_um"], r0["iterations"], r0["seeds"]) == (21.0, np.sqrt(2.0), 12, 2)
    assert (r0["thesis_before_um"], r0["thesis_after_9_um"]) == (305.6, 13.0)
    assert r0["jacobian_ms"] == pytest.approx(2.0) and r0["qp_ms"] == pytest.approx(10.0) and r1["qp_ms"] == 0
    assert r1["rms_after_9_um"] is None and (r1["thesis_before_um"], r1["thesis_after_9_um"]) == (11.2, 9.5)
    assert (r2["thesis_before_um"], r2["thesis_after_9_um"]) == (5250.0, None) and r2["reduction"] == 2.0
    assert f.twin_reduction_after_9(rows) == pytest.approx(305.0 / 21.0) and f.twin_reduction_after_9(rows[1:]) is None
    cells = f.campaign_cells(rows)
    assert (cells[0]["rms_before"], cells[0]["rms_after_9"], cells[0]["c"]) == ("305.0 ± 7.07", "21.0 ± 1.41", "0.5")
    assert cells[1]["rms_after_9"] == "–" and cells[2]["reduction"] == "2.0"
    assert f.seed_counts({"a": twin, "b": sim}) == ["1", "2"]


def _report(data, best_c=(0.3, 0.6)):
    rows = f.campaign_rows(data, THESIS)
    return render(
        "ilc_campaigns.md.j2",
        profile="smoke",
        eta0=1.0,
        disturbance_um=2.0,
        seed_counts=f.seed_counts(data),
        findings=f.assess_findings(data, best_c),
        label=f.init_label,
        rows=f.campaign_cells(rows),
    )


def test_the_report_states_each_finding_and_ends_with_the_table():
    runs = [_run("LM", "stage1", c, _curves(200, end, 3, [0.0, 0.1])) for c, end in ((0.2, 40), (0.5, 30))]
    text = _report({"sim_stepsize": _campaign("nl2", *runs)})
    assert "profile `smoke`; target letter r, η_k = η_0 k^-c with η_0 = 1. " in text
    assert "(2 here; seed s" in text and "LM beats NL1" not in text
    assert "- **c in 0.3–0.6 is best** (Fig. 3.9" in text and "**holds** here" in text
    assert (
        "  - LM, stage 1 start, after 2 iterations, 2 seeds: c = 0.5 30.1 ± 0.07, c = 0.2 40.0 ± 0.07 µm"
        " (best of all c = 0.5); outside − inside +10.0 ± 0.00 µm: the range's best is lower\n\n| campaign |" in text
    )
    last = "| sim_stepsize | nl2 | 314 | LM | stage 1 | 0.5 | 2 | 2 | 200.1 ± 0.07 | – | 30.1 ± 0.07 | 6.7 | 5250.0 | – | 0.0 | 0.0 | max_iterations |\n"
    assert text.endswith(last) and text.startswith("# Chapter 3: OB-ILC campaigns")


def test_the_report_without_findings_keeps_its_blank_lines():
    text = _report({"twin_models": _campaign("twin", _run("LM", "constant_speed", 0.5, [[5.0, 4.0]]))})
    assert "must exclude zero):\n\n\n| campaign | process |" in text and TIE not in text


def test_fig_3_9s_values_after_each_count():
    runs = [_run("LM", "stage1", c, [[100.0, 50.0, 40.0], [102.0, 52.0]]) for c in (0.2, 0.5)]
    at = f.stepsize_after({"sim_stepsize": _campaign("nl2", *runs)})
    assert list(at) == [1] and at[1] == ([51.0, 51.0], [np.sqrt(2.0), np.sqrt(2.0)])
    assert f.stepsize_after({"sim_models": _campaign("nl2", *runs)}) == {}


def test_the_campaigns_table_bundles_rows_findings_and_the_reports_context():
    twin = _campaign("twin", _run("LM", "constant_speed", 0.5, [[300.0] + [20.0] * 12, [310.0] + [22.0] * 12]))
    step = _campaign(
        "nl2", *[_run("LM", "stage1", c, _curves(200, e, 3, [0.0, 0.1])) for c, e in ((0.2, 40), (0.5, 30))]
    )
    data = {"sim_stepsize": step, "twin_inits": twin}
    table = f.campaigns_table(data, THESIS)
    assert table.rows == f.campaign_rows(data, THESIS) and table.seed_counts == ["2"]
    assert table.twin_reduction_after_9 == pytest.approx(305.0 / 21.0)
    assert table.findings.rates_verdict == HOLDS and table.findings.models is None
    m = table.metrics()
    assert list(m) == ["rows", "findings", "twin_non_optimised_reduction_after_9"]
    assert m["findings"]["best_c_in_range"]["range"] == list(THESIS["best_step_size_c"])
    assert table.logged() == {"runs": 3, "twin_non_optimised_reduction_after_9": pytest.approx(305.0 / 21.0)}
    text = render("ilc_campaigns.md.j2", profile="smoke", eta0=1.0, disturbance_um=2.0, **table.context())
    assert text == _report(data, tuple(THESIS["best_step_size_c"]))
    assert f.campaigns_table({"sim_stepsize": step}, THESIS).logged() == {"runs": 2}  # no twin: no reduction


def test_the_figures_marks():
    runs = [_run("LM", "stage1", c, [[100.0, 50.0, 40.0], [102.0, 52.0]]) for c in (0.2, 0.5)]
    data = {"sim_stepsize": _campaign("nl2", *runs)}
    marks = f.figure_marks(data, THESIS)
    assert marks["init_labels"] is f.INIT_LABELS and marks["mark_iteration"] == f.AFTER == 9
    assert marks["twin_marks"]["non-optimised"] == (305.6, 13.0)
    assert marks["stepsize_after"] == f.stepsize_after(data)
