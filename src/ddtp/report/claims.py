"""The thesis's headline claims against our numbers: each a value, a range or a finding, and a verdict.

A claim's numbers come from JMESPath queries (:mod:`ddtp.report.settings`): its thesis side from
``thesis_results.yaml``, its side here from the metrics the stages wrote.  A list of numbers is shown
as its range [lo, hi]; two ranges *match* when they overlap once the thesis's is widened by the
claim's relative tolerance.  When they do not, ours is *better* or *worse* than the thesis in the
claim's direction (``better: lower | higher``), or just *differs*.  A ``pairwise`` claim compares two
lists of the same length and order (per axis, per shape) pair by pair: they match when every pair
matches, are better (worse) when every pair is matched or better (worse), and differ when the pairs
disagree (lists of other lengths, as when a profile runs fewer cases, are compared as ranges).
A boolean is a finding that *holds* or *fails*; a query of ours that finds nothing is *not
measured* (a profile may not run every case); a thesis query that finds nothing is an error.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import jmespath
from jmespath.exceptions import JMESPathError

from ddtp.errors import ArgumentError
from ddtp.report.settings import Claim


class Verdict(StrEnum):
    MATCHES = "matches"
    BETTER = "better than the thesis"
    WORSE = "worse than the thesis"
    DIFFERS = "differs"
    HOLDS = "holds"
    FAILS = "does not hold"
    NOT_MEASURED = "not measured"

    @property
    def reproduced(self) -> bool:
        """The thesis's claim stands here (matched, beaten, or the finding holds)."""
        return self in (Verdict.MATCHES, Verdict.BETTER, Verdict.HOLDS)


@dataclass(frozen=True)
class Span:
    """A value (lo == hi) or the range of several."""

    lo: float
    hi: float

    @classmethod
    def of(cls, values: Sequence[float]) -> Span:
        return cls(min(values), max(values))

    def widened(self, tolerance: float) -> Span:
        return Span(self.lo - abs(self.lo) * tolerance, self.hi + abs(self.hi) * tolerance)

    def overlaps(self, other: Span) -> bool:
        return self.lo <= other.hi and other.lo <= self.hi

    def text(self, digits: int = 4) -> str:
        """``digits`` significant digits (0.05405, 13.77, 305.6; 5250 without an exponent); a range whose
        ends read the same is one number."""
        lo, hi = significant(self.lo, digits), significant(self.hi, digits)
        return lo if lo == hi else f"{lo}–{hi}"


def significant(value: float, digits: int = 4) -> str:
    """``value`` to ``digits`` significant digits, never in exponent form above 1 (5250, not 5.25e+03)."""
    return f"{value:.0f}" if abs(value) >= 10 ** (digits - 1) else f"{value:.{digits}g}"


Value = Span | bool | str | None


def query(expression: str, data: Any, what: str = "query") -> Any:
    """``expression`` (JMESPath) applied to ``data``; an invalid expression raises :class:`ArgumentError`."""
    try:
        return jmespath.search(expression, data)
    except JMESPathError as exc:
        raise ArgumentError(what, f"invalid JMESPath {expression!r}: {str(exc).splitlines()[0]}") from exc


def split_source(source: str, what: str = "source") -> tuple[str, str]:
    """``"<metrics stem>:<query>"`` -> (stem, query)."""
    stem, sep, expression = source.partition(":")
    if not sep or not stem or not expression:
        raise ArgumentError(what, f"{source!r} is not '<metrics file stem>:<JMESPath query>'")
    return stem, expression


def as_value(found: Any) -> Value:
    """A query's result as a claim's value: numbers (or a list of them, nested lists flattened) as a
    :class:`Span`, a boolean or a string as it is, nothing (or no finite number) as ``None``."""
    if found is None or isinstance(found, (bool, str)):
        return found
    if isinstance(found, (int, float)):
        found = [found]
    if isinstance(found, Sequence):
        flat: list[float] = []
        for item in found:
            if isinstance(item, Sequence) and not isinstance(item, str):
                inner = as_value(item)
                if isinstance(inner, Span):
                    flat += [inner.lo, inner.hi]
            elif isinstance(item, (int, float)) and not isinstance(item, bool) and math.isfinite(item):
                flat.append(float(item))
        return Span.of(flat) if flat else None
    return None


def numbers(found: Any) -> list[float] | None:
    """A query's result as a flat list of finite numbers, or None when it is not one."""
    if not isinstance(found, list) or not found:
        return None
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in found):
        return [float(v) for v in found]
    return None


def pairwise(claim: Claim, thesis: Sequence[float], ours: Sequence[float]) -> Verdict:
    """Element by element (x with x, y with y): one verdict for the lists."""
    each = {verdict(claim, Span(t, t), Span(o, o)) for t, o in zip(thesis, ours, strict=True)}
    if each == {Verdict.MATCHES}:
        return Verdict.MATCHES
    for side in (Verdict.BETTER, Verdict.WORSE):
        if each <= {Verdict.MATCHES, side}:
            return side
    return Verdict.DIFFERS


def verdict(claim: Claim, thesis: Value, ours: Value) -> Verdict:
    """How ``ours`` stands against ``thesis`` for ``claim`` (see the module's docstring)."""
    if ours is None:
        return Verdict.NOT_MEASURED
    if isinstance(ours, bool):
        return Verdict.HOLDS if ours else Verdict.FAILS
    if not isinstance(ours, Span) or not isinstance(thesis, Span):
        return Verdict.NOT_MEASURED
    if thesis.widened(claim.tolerance).overlaps(ours):
        return Verdict.MATCHES
    below = ours.hi < thesis.lo
    if claim.better == "none":
        return Verdict.DIFFERS
    return Verdict.BETTER if below == (claim.better == "lower") else Verdict.WORSE


@dataclass(frozen=True)
class ClaimResult:
    claim: Claim
    thesis: Value
    ours: Value
    verdict: Verdict

    def cell(self, value: Value, digits: int = 4) -> str:
        if value is None:
            return "–"
        if isinstance(value, bool):
            return "yes" if value else "no"
        if isinstance(value, str):
            return value
        unit = f"\u00a0{self.claim.unit}" if self.claim.unit else ""  # no break before the unit
        return value.text(digits) + unit

    def line(self) -> str:
        """One line: the claim, the thesis, ours, the verdict."""
        return f"{self.claim.text}: thesis {self.cell(self.thesis)}, here {self.cell(self.ours)} ({self.verdict.value})"


def check(claim: Claim, thesis: Mapping[str, Any], metrics: Mapping[str, Any]) -> ClaimResult:
    """Evaluate ``claim`` on the thesis's numbers and our metrics (stem -> parsed JSON).

    A metrics file the claim names but the run did not write gives *not measured*, as does a query
    that finds nothing; an invalid query raises :class:`ArgumentError` naming the claim's field."""
    stem, expression = split_source(claim.ours, "ours")
    found = query(expression, metrics[stem], "ours") if stem in metrics else None
    found_thesis = query(claim.thesis, thesis, "thesis")
    if found_thesis is None or found_thesis == []:
        raise ArgumentError("thesis", f"{claim.thesis!r} finds nothing in the thesis's results")
    ours, theirs = as_value(found), as_value(found_thesis)
    a, b = numbers(found_thesis), numbers(found)
    if claim.pairwise and a is not None and b is not None and len(a) == len(b) > 1:
        return ClaimResult(claim, theirs, ours, pairwise(claim, a, b))
    return ClaimResult(claim, theirs, ours, verdict(claim, theirs, ours))


def claims_summary(results: Sequence[ClaimResult]) -> dict[str, Any]:
    """``reports/index.json``: how many claims were checked, how many stand (their verdict
    :attr:`Verdict.reproduced`), and each claim's verdict by its text."""
    return {
        "claims": len(results),
        "reproduced": sum(r.verdict.reproduced for r in results),
        "verdicts": {r.claim.text: r.verdict.value for r in results},
    }
