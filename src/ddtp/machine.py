"""Your own machine: its inputs out as CSV, its logs back in as a logged-experiment set.

The chain of Chapter 2 (n4sid, the ANN, the two-stage optimisation) and the ILC of Chapter 3 learn
only from logs, so a real stage can take the twin's place.  Two files cross the boundary:

**Inputs out** (:func:`export_inputs`): ``<name>.csv`` with one row per input sample,

=========  =====  =========================================================
column     unit   meaning
=========  =====  =========================================================
traj_id    –      trajectory number, 0, 1, ... (run them in any order)
sample     –      sample index i = 0 .. n-1 within the trajectory
t_s        s      i / rate_hz
r_x_m      m      the reference of the X axis, to be played at rate_hz
r_y_m      m      the reference of the Y axis
=========  =====  =========================================================

and ``<name>.json`` beside it: the rate, the workspace and the limits every trajectory was checked
against (:class:`~ddtp.plant.limits.InputGuard`), each trajectory's peak |v| and |a| (finite
differences of r at the input rate), its length and where it came from.  The stage starts each
trajectory at rest at r_0 and holds r_{n-1} after it; the twin interpolates r linearly at its
control rate with one sample of delay, which is what the models assume of the machine (2.4).

**Logs in** (:func:`read_logs`): a CSV or Parquet file with one row per logged sample,

=============  ======================  ==================================================
column         unit                    meaning
=============  ======================  ==================================================
traj_id        –                       the exported trajectory's number (optional: one
                                       trajectory when absent)
t_s            s                       the log's clock (any offset; step 1 / rate_hz)
r_x_<u>        <u> = m, mm or um       the reference played, X (the exported r_x_m)
r_y_<u>        <u>                     the reference played, Y
gamma_x_<u>    <u>                     the measured position (encoder), X
gamma_y_<u>    <u>                     the measured position, Y
=============  ======================  ==================================================

one unit for all four signals, named in the columns.  Each trajectory's log holds the samples of
its input, one per input sample, the first when r_0 is applied (the twin's convention: gamma_i is
measured at t_i and depends on r_0 .. r_{i-1}).  The checks, each a :class:`~ddtp.errors.DataError`
naming the file, the trajectory and the row: the columns; NaN or inf; a clock that is not strictly
increasing; a rate other than ``rate_hz`` (median step); a gap or a doubled sample (a step off
1 / rate_hz by more than ``rate_tolerance``); too few samples; and against the exported inputs, the
same trajectories, the same lengths, and the logged reference equal to the exported one within
``reference_tolerance_m`` (a log of another file, or a shifted one, is refused).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from ddtp.bounds import bounded
from ddtp.errors import DataError
from ddtp.experiments.dataset import Trajectory, TrajectorySet
from ddtp.io import atomic_path, write_json

if TYPE_CHECKING:  # ddtp.plant imports the config schema, which imports this module's settings
    from ddtp.plant.limits import InputGuard

UNITS = {"m": 1.0, "mm": 1e-3, "um": 1e-6}
SIGNALS = ("r_x", "r_y", "gamma_x", "gamma_y")
EXPORT_COLUMNS = ("traj_id", "sample", "t_s", "r_x_m", "r_y_m")


@dataclass
class MachineLogs:
    """How a machine's logs are checked when read (config group ``experiments.machine``)."""

    rate_tolerance: float = bounded(0.01, gt=0.0, lt=0.5)  # each clock step within this fraction of 1 / rate_hz
    reference_tolerance_m: float = bounded(1e-6, gt=0.0)  # logged r against the exported input, m
    min_samples: int = bounded(40, ge=2)  # fewer logged samples in a trajectory are refused


def export_inputs(
    inputs: TrajectorySet, path: str | Path, guard: InputGuard, rate_hz: float, name: str | None = None
) -> dict[str, Any]:
    """Write ``inputs`` as ``path`` (CSV, the columns of the module docstring) and its limits as
    ``path`` with suffix ``.json``; every trajectory is checked by ``guard`` first, so nothing is
    written for an input the machine would refuse (:class:`~ddtp.errors.PlantLimitError`).

    Returns the JSON's content.
    """
    path = Path(path)
    if path.suffix != ".csv":
        raise ValueError(f"export to a .csv file, got {path}")
    dt = 1.0 / rate_hz
    rows, frames = [], []
    for k, t in enumerate(inputs):
        v_peak, a_peak = guard.check(t.r, dt, f"trajectory {k} ({t.meta.get('shape', '?')})")
        n = len(t.r)
        frames.append(
            pd.DataFrame(
                {
                    "traj_id": np.full(n, k, dtype=np.int64),
                    "sample": np.arange(n, dtype=np.int64),
                    "t_s": np.arange(n) * dt,
                    "r_x_m": t.r[:, 0],
                    "r_y_m": t.r[:, 1],
                }
            )
        )
        rows.append(
            {
                "traj_id": k,
                "samples": n,
                "duration_s": n * dt,
                "v_peak_m_s": v_peak,
                "a_peak_m_s2": a_peak,
                **{key: t.meta[key] for key in ("source", "shape", "generation") if key in t.meta},
            }
        )
    if not frames:
        raise ValueError("no trajectories to export")
    w, lim = guard.workspace, guard.limits
    summary = {
        "name": name or path.stem,
        "file": path.name,
        "columns": {"traj_id": "-", "sample": "-", "t_s": "s", "r_x_m": "m", "r_y_m": "m"},
        "rate_hz": rate_hz,
        "trajectories": len(rows),
        "samples": int(sum(r["samples"] for r in rows)),
        "duration_s": float(sum(r["duration_s"] for r in rows)),
        "checked_against": {
            "workspace_m": {"x": [w.x_min_m, w.x_max_m], "y": [w.y_min_m, w.y_max_m]},
            "a_abs_max_m_s2": lim.a_abs_max_m_s2,
            "a_recommended_m_s2": lim.a_recommended_m_s2,
            "v_recommended_m_s": lim.v_recommended_m_s,
        },
        "v_peak_m_s": max(r["v_peak_m_s"] for r in rows),
        "a_peak_m_s2": max(r["a_peak_m_s2"] for r in rows),
        "playback": "start at rest at r_0, one sample per 1/rate_hz, hold r_{n-1} after the end",
        "log": "one row per sample: traj_id, t_s, r_x_<u>, r_y_<u>, gamma_x_<u>, gamma_y_<u>, u in m, mm, um",
        "per_trajectory": rows,
    }
    with atomic_path(path) as tmp:
        pd.concat(frames, ignore_index=True).to_csv(tmp, index=False, float_format="%.12g")
    write_json(path.with_suffix(".json"), summary)
    return summary


def _read_frame(path: Path) -> pd.DataFrame:
    if not path.is_file():
        raise DataError(path, "missing (the machine's log: CSV or Parquet, columns in ddtp.machine)")
    if path.stat().st_size == 0:
        raise DataError(path, "empty (0 bytes)")
    try:
        if path.suffix == ".csv":
            frame = pd.read_csv(path, comment="#")
        elif path.suffix == ".parquet":
            frame = pd.read_parquet(path)
        else:
            raise DataError(path, f"a log is a .csv or .parquet file, not '{path.suffix}'")
    except DataError:
        raise
    except Exception as exc:  # pandas / pyarrow raise several types for a broken file
        raise DataError(path, f"not a readable {path.suffix[1:]} file ({exc})") from exc
    if len(frame) == 0:
        raise DataError(path, "holds no rows")
    return frame


def _row_label(path: Path, index: int) -> str:
    """Where data row ``index`` is in the file: a CSV's line (the header's line counted, comment and
    blank lines skipped as pandas skips them), a Parquet file's row index."""
    if path.suffix != ".csv":
        return f"row index {index} (0-based)"
    seen = -1  # the header is the first line that is neither blank nor a comment
    with open(path, encoding="utf-8", errors="replace") as fh:
        for number, line in enumerate(fh, start=1):
            if line.split("#", 1)[0].strip():
                if seen == index:
                    return f"line {number}"
                seen += 1
    return f"data row {index}"


def _signal_columns(path: Path, frame: pd.DataFrame) -> tuple[list[str], float]:
    """The four signal columns and their unit's factor to metres."""
    found = {}
    for col in frame.columns:
        m = re.fullmatch(r"(r_x|r_y|gamma_x|gamma_y)_(m|mm|um)", str(col))
        if m:
            found.setdefault(m.group(2), set()).add(m.group(1))
    complete = [u for u, sig in found.items() if sig == set(SIGNALS)]
    if len(complete) != 1 or len(found) != 1:
        if len(found) > 1:
            why = f"mixes units {sorted(found)}: name all four signals in one unit"
        else:
            missing = sorted(set(SIGNALS) - next(iter(found.values()), set()))
            why = f"lacks {[s + '_<unit>' for s in missing] if found else list(SIGNALS)}"
        raise DataError(
            path,
            f"{why}; a log has t_s and r_x_<u>, r_y_<u>, gamma_x_<u>, gamma_y_<u> with u one of "
            f"{list(UNITS)} (has {list(frame.columns)})",
        )
    unit = complete[0]
    return [f"{s}_{unit}" for s in SIGNALS], UNITS[unit]


def find_log(folder: str | Path, name: str, how: str = "") -> Path:
    """``<folder>/<name>.csv`` or ``.parquet``, whichever is there: the machine's log of the input set
    ``name``.  Both there, or neither, is a :class:`DataError`; the missing one's ends with ``how``
    (the caller's words on how to make the log)."""
    folder = Path(folder)
    found = [folder / f"{name}{suffix}" for suffix in (".csv", ".parquet") if (folder / f"{name}{suffix}").is_file()]
    if len(found) > 1:
        raise DataError(found[1], f"{found[0].name} is there too: keep one log of the set '{name}'")
    if not found:
        raise DataError(folder / f"{name}.csv", f"missing: the machine's log of the input set '{name}'. {how}".strip())
    return found[0]


def read_logs(
    path: str | Path,
    rate_hz: float,
    settings: MachineLogs | None = None,
    inputs: TrajectorySet | None = None,
    generation: int = 1,
) -> TrajectorySet:
    """A machine's log file as a :class:`TrajectorySet` with outputs, after the checks of the
    module docstring.

    Parameters
    ----------
    path
        The log (``.csv`` or ``.parquet``).
    rate_hz
        The input rate the log must have been sampled at.
    settings
        The tolerances (their defaults when ``None``).
    inputs
        The set that was exported and played: each log is checked against its input, and takes its
        metadata (source, shape, a_max, generation, seed).  Without it, the trajectories are
        ``source: machine`` of ``generation``.
    """
    settings = settings or MachineLogs()
    path = Path(path)
    frame = _read_frame(path)
    if "t_s" not in frame.columns:
        raise DataError(path, f"lacks column 't_s' (the log's clock, s); has {list(frame.columns)}")
    signals, to_m = _signal_columns(path, frame)
    for col in ["t_s", *signals, *(["traj_id"] if "traj_id" in frame.columns else [])]:
        values = pd.to_numeric(frame[col], errors="coerce").to_numpy(dtype=float)
        bad = ~np.isfinite(values)
        if bad.any():
            raise DataError(
                path,
                f"column '{col}' holds {int(bad.sum())} NaN/inf/non-numeric value(s), first at {_row_label(path, int(np.flatnonzero(bad)[0]))}",
            )
    if "traj_id" in frame.columns:
        ids = pd.to_numeric(frame["traj_id"], errors="coerce").to_numpy(dtype=float)
    else:
        ids = np.zeros(len(frame))
    if np.any(ids != np.round(ids)) or np.any(ids < 0):
        raise DataError(path, "traj_id must hold non-negative whole numbers")
    ids = ids.astype(np.int64)
    if "traj_id" not in frame.columns and inputs is not None and len(inputs) > 1:
        raise DataError(path, f"has no traj_id column, and the exported set has {len(inputs)} trajectories")
    expected = list(range(len(inputs))) if inputs is not None else None
    present = sorted(set(ids.tolist()))
    if expected is not None and present != expected:
        missing = sorted(set(expected) - set(present))
        extra = sorted(set(present) - set(expected))
        raise DataError(
            path,
            f"the exported set has trajectories 0..{len(expected) - 1}; the log "
            + (f"lacks {missing[:5]}{' ...' if len(missing) > 5 else ''}" if missing else "")
            + (" and " if missing and extra else "")
            + (f"has unknown {extra[:5]}" if extra else ""),
        )
    t_all = frame["t_s"].to_numpy(dtype=float)
    sig_all = frame[signals].to_numpy(dtype=float) * to_m
    dt = 1.0 / rate_hz
    out = []
    order = np.argsort(ids, kind="stable")  # the rows of each trajectory, in file order
    starts = np.searchsorted(ids[order], present + [ids.max() + 1])
    for k, lo, hi in zip(present, starts[:-1], starts[1:]):
        rows = order[lo:hi]
        t, sig = t_all[rows], sig_all[rows]
        where = f"trajectory {k}"
        if rows[-1] - rows[0] + 1 != len(rows):  # its rows are not one block: logged twice, or interleaved
            cut = int(np.flatnonzero(np.diff(rows) > 1)[0])
            raise DataError(
                path,
                f"{where}: its rows are not one block ({_row_label(path, int(rows[cut]))} is followed by "
                f"{_row_label(path, int(rows[cut + 1]))}): logged twice? keep one run of each trajectory",
            )
        if len(rows) < settings.min_samples:
            raise DataError(path, f"{where}: {len(rows)} samples logged, at least {settings.min_samples} needed")
        step = np.diff(t)
        if np.any(step <= 0):
            i = int(np.flatnonzero(step <= 0)[0])
            raise DataError(
                path,
                f"{where}: t_s does not increase at {_row_label(path, int(rows[i + 1]))} ({t[i]:.6f} -> {t[i + 1]:.6f} s)",
            )
        median = float(np.median(step))
        if abs(median * rate_hz - 1.0) > settings.rate_tolerance:
            raise DataError(
                path,
                f"{where}: logged at {1.0 / median:.6g} Hz; the inputs are at {rate_hz:g} Hz (log one sample per input sample)",
            )
        off = np.abs(step / dt - 1.0) > settings.rate_tolerance
        if off.any():
            i = int(np.flatnonzero(off)[0])
            kind = f"a gap of {step[i] / dt - 1:.3g} samples" if step[i] > dt else "a step shorter than one sample"
            raise DataError(
                path,
                f"{where}: {kind} after t = {t[i] - t[0]:.6g} s ({_row_label(path, int(rows[i + 1]))}); {int(off.sum())} step(s) off 1/{rate_hz:g} s",
            )
        r, gamma = sig[:, :2], sig[:, 2:]
        if inputs is not None:
            t_in = inputs.trajectories[k]
            if len(t_in.r) != len(r):
                raise DataError(path, f"{where}: {len(r)} samples logged, its input has {len(t_in.r)}")
            dev = np.abs(r - t_in.r).max()
            if dev > settings.reference_tolerance_m:
                i = int(np.argmax(np.abs(r - t_in.r).max(axis=1)))
                raise DataError(
                    path,
                    f"{where}: the logged reference differs from the exported input by {dev * 1e6:.3g} um "
                    f"(worst at {_row_label(path, int(rows[i]))}; tolerance {settings.reference_tolerance_m * 1e6:g} um): "
                    "another file, another order or a shifted log?",
                )
            meta = {**t_in.meta, "rate_hz": rate_hz}
            r = t_in.r
        else:
            meta = {
                "source": "machine",
                "shape": "machine",
                "speed_m_s": np.nan,
                "a_max_m_s2": np.nan,
                "generation": generation,
                "seed": 0,
                "rate_hz": rate_hz,
            }
        out.append(Trajectory(np.array(r, dtype=float), meta, np.array(gamma, dtype=float)))
    return TrajectorySet(out)


def log_frame(
    inputs: TrajectorySet | Sequence[np.ndarray], outputs: Sequence[np.ndarray], rate_hz: float, unit: str = "m"
) -> pd.DataFrame:
    """A log in the format :func:`read_logs` reads, from inputs and measured outputs (for a driver
    that logs from Python, and for tests)."""
    rs = [t.r for t in inputs] if isinstance(inputs, TrajectorySet) else [np.asarray(r) for r in inputs]
    scale = 1.0 / UNITS[unit]
    frames = []
    for k, (r, g) in enumerate(zip(rs, outputs, strict=True)):
        n = len(r)
        frames.append(
            pd.DataFrame(
                {
                    "traj_id": np.full(n, k),
                    "t_s": np.arange(n) / rate_hz,
                    f"r_x_{unit}": r[:, 0] * scale,
                    f"r_y_{unit}": r[:, 1] * scale,
                    f"gamma_x_{unit}": np.asarray(g)[:, 0] * scale,
                    f"gamma_y_{unit}": np.asarray(g)[:, 1] * scale,
                }
            )
        )
    return pd.concat(frames, ignore_index=True)
