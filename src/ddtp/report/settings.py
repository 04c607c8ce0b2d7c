"""What the results page (``reports/index.md``, ``reports/index.html``) checks and shows.

:class:`ReportSettings` is also the schema of ``conf/report`` (:mod:`ddtp.config.schema`).  A claim
and a comparison name their numbers by `JMESPath <https://jmespath.org>`_ queries, so adding one is
a line of YAML, not code:

- into the thesis's transcribed numbers (``thesis_results.yaml``): ``chapter_2_headlines.time_fraction_same_accuracy_pct``;
- into a metrics file the stages wrote, ``<file stem>:<query>``:
  ``ch2_tradeoff:points.letters[*].time_fraction_pct`` (``reports/metrics/ch2_tradeoff.json``).

A query may give a number, a list of numbers (shown as their range), a boolean (a finding that holds
or not) or a string.  This module imports nothing heavy.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ddtp.bounds import bounded


@dataclass(kw_only=True)
class Claim:
    """One headline claim of the thesis, checked against our numbers.

    Attributes
    ----------
    chapter
        The thesis chapter it belongs to.
    text
        The claim in words, as the thesis makes it.
    thesis
        Query into ``thesis_results.yaml``: the thesis's value, range ``[lo, hi]`` or finding (text).
    ours
        ``<metrics stem>:<query>``: our value(s), or a boolean for a finding.
    unit
        Shown after the numbers.
    better
        Which way beats the thesis: ``lower``, ``higher``, or ``none`` (a value to match, not beat).
    tolerance
        Relative: ours matches a thesis value v within ``v (1 ± tolerance)``.
    pairwise
        The thesis's and our values are lists in the same order (per axis, per shape): compare them
        pair by pair, not as two ranges.
    why
        Why ours differs from the thesis, said on the page when it does.
    """

    chapter: int = bounded(2, ge=1, le=4)
    text: str = ""
    thesis: str = ""
    ours: str = ""
    unit: str = ""
    better: str = bounded("none", choices=("lower", "higher", "none"))
    tolerance: float = bounded(0.1, ge=0.0)
    pairwise: bool = False
    why: str = ""


@dataclass(kw_only=True)
class Comparison:
    """A thesis table beside ours, cell by cell with the difference.

    Attributes
    ----------
    title
        Heading, e.g. "Table 2.2".
    chapter
        The thesis chapter.
    source
        The rows: ``<file under reports/>`` (a CSV) or ``<metrics stem>:<query>`` (a list of mappings).
    keys
        Columns that name a row (shown as they are).
    pairs
        ``"<our column>=<thesis column>"``: each shown as ours, thesis and ours - thesis.
    """

    title: str = ""
    chapter: int = bounded(2, ge=1, le=4)
    source: str = ""
    keys: list[str] = field(default_factory=list)
    pairs: list[str] = field(default_factory=list)


@dataclass(kw_only=True)
class ReportSettings:
    """The results page: its title, the claims it checks, the tables it compares, what it embeds.

    Attributes
    ----------
    title
        The page's heading.
    chapters
        Chapter number -> heading (a figure ``fig_<chapter>_<n>…`` goes under its chapter).
    tables
        Markdown files under ``reports/`` shown per chapter, ``<chapter>:<file>``.
    claims, comparisons
        See :class:`Claim`, :class:`Comparison`.
    """

    title: str = "Data-driven trajectory planning: the thesis's results, reproduced"
    chapters: dict[str, str] = field(default_factory=dict)
    tables: list[str] = field(default_factory=list)
    claims: list[Claim] = field(default_factory=list)
    comparisons: list[Comparison] = field(default_factory=list)
