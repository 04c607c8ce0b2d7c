"""Small helpers for the Markdown/CSV reports under ``reports/``."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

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
