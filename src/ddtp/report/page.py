"""The results page, ``reports/index.md``: the thesis's claims checked, its tables beside ours with
the difference, every figure under its thesis number and caption, and where the run came from.

:func:`build_page` only reads what the stages wrote (tables, figures, metrics) and the thesis's
transcribed numbers and captions; it computes no result.  :mod:`ddtp.report.html` turns the page
into one self-contained HTML file.
"""

from __future__ import annotations

import csv
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ddtp.errors import ArgumentError, DataError
from ddtp.report.claims import ClaimResult, Verdict, check, query, significant, split_source
from ddtp.report.settings import Comparison, ReportSettings
from ddtp.reports import cell_number, markdown_table

_FIGURE = re.compile(r"^fig_(\d+)_(\d+)([a-z]?)_")
TIMING = "pipeline_timing"  # the metrics stem of the whole DAG's timing, written by `make timing`


@dataclass(frozen=True)
class Provenance:
    """Where the results came from: the profile and commit of this run, and the last stage-by-stage
    timing of the whole DAG (``pipeline_timing.json``, written by ``make timing``), if any."""

    profile: str
    git_commit: str
    timing: Mapping[str, Any] | None = None

    def lines(self) -> list[str]:
        out = [f"Profile `{self.profile}`, commit `{self.git_commit}`."]
        t = self.timing
        if t and isinstance(t.get("total_s"), (int, float)):
            minutes, seconds = divmod(float(t["total_s"]), 60.0)
            stages = len(t.get("stages", {}))
            out.append(
                f"The whole DAG, timed stage by stage (`make timing`, profile `{t.get('profile', '?')}`, commit "
                f"`{str(t.get('git_commit', '?'))[:12]}`, {t.get('date', '?')}, {t.get('machine', '?')}): "
                f"{stages} stages in {int(minutes)} min {seconds:.0f} s."
            )
        else:
            out.append(
                "The DAG has not been timed on this tree (`make timing` writes `reports/metrics/pipeline_timing.json`)."
            )
        return out


def figure_number(name: str) -> str | None:
    """The thesis figure a file redraws, from its name: ``fig_2_10_letter_r.png`` -> ``"2.10"``."""
    m = _FIGURE.match(name)
    return f"{m.group(1)}.{m.group(2)}" if m else None


def _cell(value: Any) -> Any:
    """A table cell's text with ``|`` escaped (it would end the cell)."""
    return value.replace("|", "\\|") if isinstance(value, str) else value


def _g(value: float | None) -> str:
    return "–" if value is None else significant(value)


def demote(markdown: str, levels: int) -> str:
    """Headings moved ``levels`` down (a table file's ``#`` title under the page's chapter heading)."""
    out, fenced = [], False
    for line in markdown.splitlines():
        if line.startswith("```"):
            fenced = not fenced
        if not fenced and re.match(r"^#{1,6} ", line):
            line = "#" * levels + line
        out.append(line)
    return "\n".join(out)


def comparison_rows(comp: Comparison, reports_dir: Path, metrics: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    """A comparison's rows: a CSV under ``reports_dir`` or a query into a metrics file."""
    if comp.source.endswith(".csv"):
        path = reports_dir / comp.source
        if not path.is_file():
            raise DataError(path, "missing (a table the report compares with the thesis)")
        with open(path, newline="") as fh:
            return list(csv.DictReader(fh))
    stem, expression = split_source(comp.source, "source")
    if stem not in metrics:
        raise DataError(reports_dir / "metrics" / f"{stem}.json", "missing (the report compares its rows)")
    rows = query(expression, metrics[stem], "source")
    if not isinstance(rows, list) or not all(isinstance(r, Mapping) for r in rows):
        raise ArgumentError("source", f"{comp.source!r} does not give a list of rows")
    return rows


def comparison_table(comp: Comparison, rows: Sequence[Mapping[str, Any]]) -> str:
    """``comp``'s rows as ours | thesis | Δ per pair of columns (Δ = ours − thesis)."""
    pairs = []
    for pair in comp.pairs:
        ours, sep, theirs = pair.partition("=")
        if not sep or not ours or not theirs:
            raise ArgumentError("pairs", f"{pair!r} is not '<our column>=<thesis column>'")
        pairs.append((ours.strip(), theirs.strip()))
    columns: dict[str, str] = {k: k for k in comp.keys}
    table = []
    for row in rows:
        missing = [c for c in [*comp.keys, *(c for p in pairs for c in p)] if c not in row]
        if missing:
            raise ArgumentError("pairs", f"{comp.title}: no column {missing[0]!r} in its rows (columns: {sorted(row)})")
        out: dict[str, Any] = {k: _cell(row[k]) for k in comp.keys}
        for i, (ours, theirs) in enumerate(pairs):
            a, b = cell_number(row[ours]), cell_number(row[theirs])
            out[f"o{i}"], out[f"t{i}"] = _g(a), _g(b)
            out[f"d{i}"] = "–" if a is None or b is None else f"{a - b:+.4g}"
        table.append(out)
    for i, (ours, _) in enumerate(pairs):
        columns |= {f"o{i}": ours, f"t{i}": "thesis", f"d{i}": "Δ"}
    return markdown_table(table, columns)


def _claims_table(results: Sequence[ClaimResult]) -> str:
    rows = [
        {"claim": _cell(r.claim.text), "thesis": r.cell(r.thesis), "here": r.cell(r.ours), "verdict": r.verdict.value}
        for r in results
    ]
    return markdown_table(rows, ["claim", "thesis", "here", "verdict"])


def _figure_block(path: str, number: str | None, captions: Mapping[str, Mapping[str, str]]) -> list[str]:
    name = Path(path).name
    if number and number in captions:
        head = f"**Fig. {number}** (thesis): {captions[number]['caption']}"
    else:
        head = f"**{Path(path).stem.replace('_', ' ')}**"
    return [f"![{name}]({path})", "", f"{head} *Here: `{name}`.*", ""]


def build_page(
    settings: ReportSettings,
    *,
    reports_dir: Path,
    thesis: Mapping[str, Any],
    captions: Mapping[str, Mapping[str, str]],
    metrics: Mapping[str, Any],
    figures: Sequence[str],
    provenance: Provenance,
) -> tuple[str, list[ClaimResult]]:
    """The page (Markdown, links relative to ``reports_dir``) and the claims' results.

    ``figures``: the figure files, relative to ``reports_dir`` (``figures/fig_2_8_letter_r.png``);
    ``captions``: thesis figure number -> ``{kind, caption}``; ``metrics``: stem -> parsed JSON."""
    results = [_in(f"claims[{i}]", check, c, thesis, metrics) for i, c in enumerate(settings.claims)]
    embedded = _embedded(settings, reports_dir)
    linked = {m for text in embedded.values() for m in re.findall(r"\]\(([^)\s]+)\)", text)}
    by_chapter: dict[int, list[str]] = {}
    for fig in sorted((f for f in figures if f not in linked), key=_figure_key):
        n = figure_number(Path(fig).name)
        chapter = int(n.split(".")[0]) if n else 0
        by_chapter.setdefault(chapter if chapter in _chapters(settings) else 0, []).append(fig)
    shown = {figure_number(Path(f).name) for f in figures}
    lines = [f"# {settings.title}", "", *provenance.lines(), ""]
    reproduced = sum(r.verdict.reproduced for r in results)
    lines += [
        "## The thesis's claims, checked",
        "",
        f"{reproduced} of {len(results)} claims stand here (matched, beaten, or the finding holds). A range is the",
        "spread over the cases a claim covers; *matches*: the ranges overlap (the thesis's widened by the claim's tolerance).",
        "",
    ]
    for ch, title in sorted(settings.chapters.items(), key=lambda kv: int(kv[0])):
        rs = [r for r in results if r.claim.chapter == int(ch)]
        if rs:
            lines += [f"**{title}**", "", _claims_table(rs)]
    differ = [r for r in results if r.verdict not in (Verdict.MATCHES, Verdict.HOLDS)]
    if differ:
        lines += ["## Where ours differs from the thesis, and why", ""]
        causes: dict[str, list[ClaimResult]] = {}
        for r in differ:
            causes.setdefault(r.claim.why.strip(), []).append(r)
        for why, group in sorted(causes.items(), key=lambda kv: kv[0] == ""):
            lines.append(f"- {why or 'No cause established yet:'}")
            lines += [f"  - {r.line()}" for r in group]
        lines.append("")
    missing = [
        n
        for n, c in captions.items()
        if c.get("kind") == "result" and n not in shown and n.split(".")[0] in settings.chapters
    ]
    if missing:
        lines += [
            "Thesis result figures with no counterpart here: "
            + ", ".join(f"Fig. {n} ({_first_sentence(captions[n]['caption'])})" for n in missing)
            + ".",
            "",
        ]
    for ch, title in sorted(settings.chapters.items(), key=lambda kv: int(kv[0])):
        lines += [f"## {title}", ""]
        for i, comp in enumerate(settings.comparisons):
            if comp.chapter != int(ch):
                continue
            rows = _in(f"comparisons[{i}]", comparison_rows, comp, reports_dir, metrics)
            lines += [f"### {comp.title}: ours, the thesis's, and the difference", ""]
            lines += [_in(f"comparisons[{i}]", comparison_table, comp, rows), ""]
        for (chapter, _), text in embedded.items():
            if chapter == int(ch):
                lines += [demote(text, 2), ""]
        figs = by_chapter.get(int(ch), [])
        if figs:
            lines += ["### Figures", ""]
            for fig in figs:
                lines += _figure_block(fig, figure_number(Path(fig).name), captions)
    others = by_chapter.get(0, [])
    if others:
        lines += ["## Figures beyond the thesis", ""]
        for fig in others:
            lines += _figure_block(fig, None, captions)
    return "\n".join(lines).rstrip() + "\n", results


def _in(where: str, fn: Any, *args: Any) -> Any:
    """``fn(*args)``, an :class:`ArgumentError` about a field of one entry named by its place
    (``claims[3].ours``)."""
    try:
        return fn(*args)
    except ArgumentError as exc:
        raise ArgumentError(f"{where}.{exc.argument}", exc.message) from exc


def _embedded(settings: ReportSettings, reports_dir: Path) -> dict[tuple[int, str], str]:
    """(chapter, file) -> the text of each Markdown file ``settings.tables`` shows."""
    out = {}
    for entry in settings.tables:
        chapter, sep, file = entry.partition(":")
        if not sep or not chapter.isdigit():
            raise ArgumentError("tables", f"{entry!r} is not '<chapter>:<file under reports/>'")
        path = reports_dir / file
        if not path.is_file():
            raise DataError(path, "missing (a table the report shows)")
        out[(int(chapter), file)] = path.read_text()
    return out


def _chapters(settings: ReportSettings) -> set[int]:
    return {int(k) for k in settings.chapters}


def _first_sentence(text: str, limit: int = 80) -> str:
    """The caption's start: its first sentence, and the next when the first is only a label."""
    sentences = text.split(". ")
    start = sentences[0] if len(sentences[0]) > 25 or len(sentences) == 1 else ". ".join(sentences[:2])
    start = start.rstrip(".")
    return start if len(start) <= limit else start[: limit - 1].rstrip() + "…"


def _figure_key(path: str) -> tuple[int, int, str]:
    m = _FIGURE.match(Path(path).name)
    return (int(m.group(1)), int(m.group(2)), Path(path).name) if m else (99, 0, Path(path).name)
