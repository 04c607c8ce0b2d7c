"""The thesis's figure captions (``thesis_figures.yaml``: ``figures``, number -> kind, caption), which
the results page puts under our figures of the same number."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from ddtp.errors import DataError


def load_captions(path: str | Path) -> dict[str, dict[str, Any]]:
    """Figure number (as text) -> ``{kind, caption, ...}``; a :class:`DataError` names the file and
    the figure when the file is missing, has no ``figures`` mapping, or an entry lacks its kind or caption."""
    p = Path(path)
    if not p.is_file():
        raise DataError(p, "missing (the thesis's figure captions)")
    captions = (yaml.safe_load(p.read_text()) or {}).get("figures")
    if not isinstance(captions, dict):
        raise DataError(p, "has no 'figures' mapping (number -> kind, caption)")
    for number, entry in captions.items():
        if not isinstance(entry, dict) or not isinstance(entry.get("caption"), str) or "kind" not in entry:
            raise DataError(p, f"figure {number!r}: needs a 'kind' and a 'caption'")
    return {str(k): v for k, v in captions.items()}
