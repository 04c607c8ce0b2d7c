"""ddtp.report.claims: the thesis's claims against our numbers (queries, spans, verdicts)."""

from __future__ import annotations

import math

import pytest

from ddtp.errors import ArgumentError
from ddtp.report.claims import Span, Verdict, as_value, check, claims_summary, verdict
from ddtp.report.settings import Claim

THESIS = {"ch2": {"gain_pct": [30, 60], "time_s": 8.1, "finding": "LM beats NL1"}}
METRICS = {
    "tradeoff": {"points": {"letters": [{"gain": 91.0}, {"gain": 94.0}], "airfoil": [{"gain": 89.5}]}},
    "ilc": {"runs": {"a": {"gradient": "LM", "rms": 12.0}, "b": {"gradient": "NL1", "rms": 11.0}}},
}


def claim(**kw) -> Claim:
    return Claim(**{"chapter": 2, "text": "t", "thesis": "ch2.gain_pct", "ours": "tradeoff:points.*[].gain", **kw})


def test_span_of_a_query_over_every_case():
    r = check(claim(better="higher"), THESIS, METRICS)
    assert (r.thesis, r.ours) == (Span(30, 60), Span(89.5, 94.0))
    assert r.verdict is Verdict.BETTER and r.verdict.reproduced
    assert "thesis 30–60, here 89.5–94 (better than the thesis)" in r.line()


@pytest.mark.parametrize(
    "ours, better, tolerance, expect",
    [
        (Span(40, 70), "higher", 0.0, Verdict.MATCHES),  # overlapping ranges
        (Span(80, 90), "higher", 0.0, Verdict.BETTER),
        (Span(80, 90), "lower", 0.0, Verdict.WORSE),
        (Span(10, 20), "lower", 0.0, Verdict.BETTER),
        (Span(10, 20), "none", 0.0, Verdict.DIFFERS),
        (Span(64, 64), "none", 0.1, Verdict.MATCHES),  # within 60 (1 + 0.1)
        (Span(67, 67), "none", 0.1, Verdict.DIFFERS),
        (True, "none", 0.0, Verdict.HOLDS),
        (False, "none", 0.0, Verdict.FAILS),
        (None, "higher", 0.0, Verdict.NOT_MEASURED),
    ],
)
def test_verdict(ours, better, tolerance, expect):
    assert verdict(claim(better=better, tolerance=tolerance), Span(30, 60), ours) is expect


def test_lists_of_one_length_are_compared_pair_by_pair():
    # per axis: x 17 % above the thesis, y below it; the ranges overlap, the pairs do not match
    data = {"t": {"sigma": [3.2, 6.0]}}
    mixed = {"m": {"s": [3.75, 5.16]}, "w": {"s": [4.0, 7.0]}, "ok": {"s": [3.3, 5.8]}}
    c = claim(thesis="t.sigma", ours="m:s", better="lower", tolerance=0.1, pairwise=True)
    assert check(c, data, mixed).verdict is Verdict.DIFFERS
    assert check(claim(thesis="t.sigma", ours="m:s", better="lower"), data, mixed).verdict is Verdict.MATCHES  # ranges
    assert (
        check(claim(thesis="t.sigma", ours="w:s", better="lower", pairwise=True), data, mixed).verdict is Verdict.WORSE
    )
    ok = claim(thesis="t.sigma", ours="ok:s", better="lower", pairwise=True)
    assert check(ok, data, mixed).verdict is Verdict.MATCHES


def test_a_thesis_query_that_finds_nothing_is_an_error():
    with pytest.raises(ArgumentError) as err:
        check(claim(thesis="ch2.no_such_number"), THESIS, METRICS)
    assert err.value.argument == "thesis" and "finds nothing" in err.value.message


def test_a_finding_is_a_comparison_that_holds_or_not():
    expr = "ilc:min_by(values(runs)[?gradient=='LM'], &rms).rms < min_by(values(runs)[?gradient=='NL1'], &rms).rms"
    r = check(claim(thesis="ch2.finding", ours=expr), THESIS, METRICS)
    assert r.ours is False and r.verdict is Verdict.FAILS and r.thesis == "LM beats NL1"
    assert not r.verdict.reproduced


def test_nothing_measured_is_said_so():
    # a metrics file this run did not write, and a query that finds nothing (a profile without the case)
    assert check(claim(ours="absent:x"), THESIS, METRICS).verdict is Verdict.NOT_MEASURED
    assert check(claim(ours="tradeoff:points.other[].gain"), THESIS, METRICS).verdict is Verdict.NOT_MEASURED


def test_values_flatten_nested_lists_and_skip_what_is_not_a_finite_number():
    assert as_value([[1.0, 5.0], [3.0], math.nan, None, "x"]) == Span(1.0, 5.0)
    assert as_value(2) == Span(2.0, 2.0)
    assert as_value([]) is None and as_value([math.inf]) is None
    assert as_value(True) is True


@pytest.mark.parametrize(
    "field, value",
    [("ours", "tradeoff:points.[[["), ("ours", "no colon here"), ("ours", ":x"), ("thesis", "ch2.gain_pct[")],
)
def test_a_bad_query_names_its_field(field, value):
    with pytest.raises(ArgumentError) as err:
        check(claim(**{field: value}), THESIS, METRICS)
    assert err.value.argument == field


def test_the_summary_counts_the_claims_that_stand():
    gain = check(claim(text="gain", better="higher"), THESIS, METRICS)  # 89.5-94 % against 30-60 %
    expr = "ilc:min_by(values(runs)[?gradient=='LM'], &rms).rms < min_by(values(runs)[?gradient=='NL1'], &rms).rms"
    finding = check(claim(text="LM beats NL1", thesis="ch2.finding", ours=expr), THESIS, METRICS)
    absent = check(claim(text="absent", ours="absent:x"), THESIS, METRICS)
    assert claims_summary([gain, finding, absent]) == {
        "claims": 3,
        "reproduced": 1,
        "verdicts": {"gain": "better than the thesis", "LM beats NL1": "does not hold", "absent": "not measured"},
    }
    assert claims_summary([]) == {"claims": 0, "reproduced": 0, "verdicts": {}}
