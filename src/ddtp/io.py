"""File input/output with atomic writes and validation.

Every stage writes its outputs through :func:`atomic_path`, so a killed stage never leaves a
half-written file that DVC would take as done.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from ddtp.errors import DataError


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; move it onto ``path`` only if the block succeeds."""
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        if tmp.is_file():  # mkstemp makes files 0600; give the output the usual umask permissions
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_json(path: str | os.PathLike[str], obj: Any) -> None:
    """Write ``obj`` as indented JSON atomically (numpy scalars are converted)."""

    def default(o: Any) -> Any:
        if isinstance(o, np.generic):
            return o.item()
        if isinstance(o, np.ndarray):
            return o.tolist()
        raise TypeError(f"not JSON serialisable: {type(o)}")

    write_text(path, json.dumps(obj, indent=2, default=default) + "\n")


def read_json(path: str | os.PathLike[str]) -> Any:
    """Read a JSON file, failing with a :class:`DataError` naming the file."""
    p = Path(path)
    if not p.is_file():
        raise DataError(p, "missing (expected a JSON file written by an earlier stage)")
    try:
        return json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise DataError(p, f"not valid JSON ({exc.msg} at line {exc.lineno})") from exc


def write_npz(path: str | os.PathLike[str], **arrays: Any) -> None:
    """Write arrays to a compressed ``.npz`` atomically."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)


def read_npz(path: str | os.PathLike[str], missing: str = "missing") -> dict[str, np.ndarray]:
    """All arrays of an ``.npz`` (no pickles), failing with a :class:`DataError` naming the file."""
    p = Path(path)
    if not p.is_file():
        raise DataError(p, missing)
    with np.load(p, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def write_csv(path: str | os.PathLike[str], rows: Sequence[Mapping[str, Any]], float_format: str | None = None) -> None:
    """Write rows (one mapping each, the keys as the header) as CSV atomically."""
    with atomic_path(path) as tmp:
        pd.DataFrame(list(rows)).to_csv(tmp, index=False, float_format=float_format)


def write_parquet(path: str | os.PathLike[str], frame: pd.DataFrame) -> None:
    """Write a data frame to Parquet atomically."""
    with atomic_path(path) as tmp:
        frame.to_parquet(tmp, index=False)


def read_parquet(
    path: str | os.PathLike[str],
    required_columns: Sequence[str] = (),
    finite_columns: Sequence[str] = (),
) -> pd.DataFrame:
    """Read and validate a Parquet file.

    Parameters
    ----------
    path
        The file.
    required_columns
        Columns that must be present.
    finite_columns
        Numeric columns that must hold no NaN or inf.

    Raises
    ------
    DataError
        If the file is missing, empty, truncated/corrupt, lacks a column or holds non-finite values.
    """
    p = Path(path)
    if not p.is_file():
        raise DataError(p, "missing (expected a Parquet file written by an earlier stage)")
    if p.stat().st_size == 0:
        raise DataError(p, "empty (0 bytes); expected a Parquet file")
    try:
        frame = pd.read_parquet(p)
    except Exception as exc:  # pyarrow raises several types for truncated files
        raise DataError(p, f"not a readable Parquet file (truncated or corrupt: {exc})") from exc
    if len(frame) == 0:
        raise DataError(p, "holds no rows")
    missing = [c for c in required_columns if c not in frame.columns]
    if missing:
        raise DataError(p, f"lacks column(s) {missing}; has {list(frame.columns)}")
    for col in finite_columns:
        values = frame[col].to_numpy(dtype=float)
        bad = ~np.isfinite(values)
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            raise DataError(p, f"column '{col}' holds {int(bad.sum())} NaN/inf value(s), first at row {row}")
    return frame
