"""Contours on disk: one Parquet table of vertices, one row per vertex.

Columns: ``name``, ``kind`` (``letter``, ``airfoil``, ``training``, ``user``), ``closed``,
``vertex``, ``x_m``, ``y_m``.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ddtp.errors import DataError
from ddtp.geometry.contour import Contour
from ddtp.io import read_parquet, write_parquet


def save_contours(path: str | Path, contours: Sequence[tuple[Contour, str]]) -> None:
    """Write (contour, kind) pairs atomically."""
    frames = []
    for c, kind in contours:
        n = len(c.vertices)
        frames.append(
            pd.DataFrame(
                {
                    "name": [c.name] * n,
                    "kind": [kind] * n,
                    "closed": [c.closed] * n,
                    "vertex": np.arange(n, dtype=np.int32),
                    "x_m": c.vertices[:, 0],
                    "y_m": c.vertices[:, 1],
                }
            )
        )
    write_parquet(path, pd.concat(frames, ignore_index=True))


def load_contours(path: str | Path, kind: str | None = None) -> dict[str, Contour]:
    """Contours by name, optionally only those of one ``kind``; in file order."""
    frame = read_parquet(path, ["name", "kind", "closed", "vertex", "x_m", "y_m"], ["x_m", "y_m"])
    if kind is not None:
        frame = frame[frame["kind"] == kind]
        if frame.empty:
            raise DataError(path, f"holds no contour of kind '{kind}'")
    out: dict[str, Contour] = {}
    for name in dict.fromkeys(frame["name"]):
        g = frame[frame["name"] == name].sort_values("vertex")
        out[str(name)] = Contour(g[["x_m", "y_m"]].to_numpy(), bool(g["closed"].iloc[0]), str(name))
    return out


def contour_kinds(path: str | Path) -> dict[str, str]:
    """Kind of each stored contour, by name."""
    frame = read_parquet(path, ["name", "kind"])
    return {str(n): str(k) for n, k in frame.groupby("name", sort=False)["kind"].first().items()}
