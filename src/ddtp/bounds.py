"""Settings fields with their valid range.

The library's settings dataclasses (``Stage1Settings``, ``Stage2Settings``, ``ILCSettings``,
``Lidar``, ``Camera``, ``FlightSettings``, ``MapSettings``) are also the schema of their config
groups (:mod:`ddtp.config.schema`): each default is written once, in the dataclass, and the range
declared here is what :func:`ddtp.config.load.validate` checks a YAML value against, naming its key.

- ``gt`` / ``ge`` / ``lt`` / ``le``: numeric bounds (applied to every element of a list);
- ``choices``: allowed values;
- ``increasing``: a two-element ``[lo, hi]`` range with lo <= hi.
"""

from __future__ import annotations

from dataclasses import MISSING, field
from typing import Any

__all__ = ["MISSING", "bounded"]  # MISSING: a required field (no default) that still has a range


def bounded(default: Any, **bounds: Any) -> Any:
    """A dataclass field with ``default`` and the range it must lie in."""
    return field(default=default, metadata=bounds)
