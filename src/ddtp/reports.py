"""Small helpers for the Markdown/CSV reports under ``reports/``: table cells, tables, the thesis's
numbers, MLflow metrics from tables, and :func:`render`, which fills a report's Markdown template
(``src/ddtp/templates/<name>.j2``, Jinja2) so that a stage computes its numbers and the prose lives
in one file a reader can edit without touching code."""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import jinja2
import yaml

from ddtp.errors import DataError


def fmt(value: Any, digits: int = 1) -> str:
    """A table cell: floats rounded, NaN/None as an en dash."""
    if value is None:
        return "–"
    if isinstance(value, float):
        if math.isnan(value):
            return "–"
        return f"{value:.{digits}f}"
    return str(value)


def markdown_table(
    rows: Sequence[Mapping[str, Any]], columns: Sequence[str] | Mapping[str, str], digits: int = 1
) -> str:
    """A GitHub Markdown table of ``rows`` restricted to ``columns``: the keys themselves as the
    headers, or a mapping key -> header (headers may then repeat, e.g. "σ" under two groups)."""
    keys = list(columns)
    heads = [columns[k] for k in keys] if isinstance(columns, Mapping) else keys
    head = "| " + " | ".join(heads) + " |"
    sep = "|" + "|".join("---" for _ in keys) + "|"
    body = ["| " + " | ".join(fmt(r.get(c), digits) for c in keys) + " |" for r in rows]
    return "\n".join([head, sep, *body]) + "\n"


TEMPLATES = Path(__file__).parent / "templates"


def span(values: Sequence[float], spec: str = ".2f") -> str:
    """``min–max`` of ``values`` in the format ``spec`` (one value: just it)."""
    lo, hi = min(values), max(values)
    return f"{lo:{spec}}" if f"{lo:{spec}}" == f"{hi:{spec}}" else f"{lo:{spec}}–{hi:{spec}}"


@functools.cache
def environment(folder: Path = TEMPLATES) -> jinja2.Environment:
    """The Jinja2 environment :func:`render` uses, loading from ``folder``."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(folder),
        undefined=jinja2.StrictUndefined,  # a misspelt field fails the stage, never prints as ""
        keep_trailing_newline=True,
        trim_blocks=True,  # a line holding only {% ... %} leaves no blank line behind
        lstrip_blocks=True,
        autoescape=False,  # Markdown, not HTML
    )
    env.filters.update(fmt=fmt, table=markdown_table, span=span)
    return env


def render(template: str, /, **context: Any) -> str:
    """The report ``template`` (a file under ``src/ddtp/templates/``) filled with ``context``.

    Filters beside Jinja2's own: ``fmt`` (:func:`fmt`), ``table`` (:func:`markdown_table`: ``{{ rows |
    table(columns, 2) }}``) and ``span`` (:func:`span`).  An undefined name raises
    ``jinja2.UndefinedError``: a template and its stage are checked against each other on every run."""
    return environment().get_template(template).render(**context)


def load_thesis_results(path: str | Path) -> dict[str, Any]:
    """The thesis's reported numbers (``thesis_results.yaml``)."""
    p = Path(path)
    if not p.is_file():
        raise DataError(p, "missing (expected the thesis's transcribed results, thesis_results.yaml)")
    with open(p) as fh:
        data = yaml.safe_load(fh)
    if not isinstance(data, dict):
        raise DataError(p, "not a YAML mapping")
    return data


_NUMBER = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)")
_FRACTION = re.compile(r"^\s*(\d+)\s*/\s*(\d+)\s*$")
_SYMBOLS = {"%": "pct", "∞": "inf", "µ": "u", "μ": "mu", "σ": "sigma", "Δ": "delta", "±": "pm", "÷": "ratio"}


def cell_number(cell: Any) -> float | None:
    """A table cell's (leading) number: ``0.91`` or ``"0.910"`` -> 0.91, ``"+0.27 ± 0.28"`` -> 0.27,
    a count of a total ``"1/5"`` -> 0.2; None for text, booleans, NaN/Inf and empty cells."""
    if isinstance(cell, bool) or cell is None:
        return None
    if isinstance(cell, (int, float)):
        return float(cell) if math.isfinite(cell) else None
    frac = _FRACTION.match(str(cell))
    if frac:
        return int(frac.group(1)) / int(frac.group(2)) if int(frac.group(2)) else None
    m = _NUMBER.match(str(cell))
    return float(m.group(1)) if m else None


def metric_key(*parts: Any) -> str:
    """An MLflow metric name from ``parts`` joined by ``/``: symbols spelled out (``L∞ %`` ->
    ``L_inf_pct``), anything else MLflow refuses (it takes letters, digits and ``_-. :/``) as ``_``."""
    out = []
    for part in parts:
        text = str(part)
        for sym, word in _SYMBOLS.items():
            text = text.replace(sym, f" {word} ")
        text = re.sub(r"[^A-Za-z0-9_.\-]+", "_", text.strip()).strip("_")
        out.append(text or "_")
    return "/".join(out)


def table_metrics(table: str, rows: Sequence[Mapping[str, Any]], keys: Sequence[str]) -> dict[str, float]:
    """Every numeric cell of a table as a metric ``<table>/<row's key cells>/<column>``, so that a
    table's cells can be compared across runs in MLflow (``table_2_2/letter_r/a_max_1/L2_pct``).
    A numeric key cell is named with its column (``a_max_1``)."""
    out: dict[str, float] = {}
    for row in rows:
        ids = [f"{k}_{row[k]}" if cell_number(row[k]) is not None else row[k] for k in keys]
        for column, cell in row.items():
            value = cell_number(cell) if column not in keys else None
            if value is not None:
                out[metric_key(table, *ids, column)] = value
    return out
