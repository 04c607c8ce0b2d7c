"""ddtp.report.claims: the thesis's claims against our numbers (queries, spans, verdicts)."""

from __future__ import annotations

import math

import pytest

from ddtp.errors import ArgumentError
from ddtp.report.claims import Span, Verdict, as_value, check, verdict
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
    assert "thesis 30.0–60.0, here 89.5–94.0 (better than the thesis)" in r.line()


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
