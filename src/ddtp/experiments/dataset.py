"""Logged experiments as a tabular dataset (Parquet, one row per sample, long format).

Columns
-------
traj_id : int32      trajectory identifier, unique within a file
sample : int32       sample index i, t_i = i / rate_hz
t_s : float64        time in seconds
r_x_m, r_y_m         the input (reference) trajectory, metres
gamma_x_m, gamma_y_m the measured output, metres (absent in an input-only set)
source : str         how the input was made: ``random``, ``regular``, ``optimized``, ...
shape : str          geometry name (``random`` for random motion)
speed_m_s : float    constant path speed of a regular traversal (NaN otherwise)
a_max_m_s2 : float   acceleration limit the input was designed for
generation : int     retraining generation whose data this is (Sec. 2.3)
seed : int           seed of the generator that made the input
rate_hz : float      sample rate of r and gamma
split : str          ``train`` or ``validation`` (80/20 by trajectory, assigned when logged)
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from ddtp.errors import ArgumentError, DataError
from ddtp.io import read_parquet, write_parquet

INPUT_COLUMNS = ("r_x_m", "r_y_m")
OUTPUT_COLUMNS = ("gamma_x_m", "gamma_y_m")
META_COLUMNS = ("source", "shape", "speed_m_s", "a_max_m_s2", "generation", "seed", "rate_hz", "split")


@dataclass
class Trajectory:
    """One trajectory: input r (n, 2), optional output gamma (n, 2), and its metadata."""

    r: NDArray[np.float64]
    meta: dict[str, Any]
    gamma: NDArray[np.float64] | None = None

    def designed_acceleration(self, rate_hz: float) -> float:
        """The acceleration limit the input was designed with (``meta["a_max_m_s2"]``), else the
        input's peak second difference times rate^2, m/s^2."""
        a = self.meta.get("a_max_m_s2")
        if a is not None and np.isfinite(a):
            return float(a)
        return float(np.abs(np.diff(self.r, 2, axis=0)).max() * rate_hz**2)


class TrajectorySet:
    """A set of trajectories with a Parquet representation."""

    def __init__(self, trajectories: Sequence[Trajectory]) -> None:
        self.trajectories = list(trajectories)

    def __len__(self) -> int:
        return len(self.trajectories)

    def __iter__(self) -> Iterator[Trajectory]:
        return iter(self.trajectories)

    @property
    def has_outputs(self) -> bool:
        return all(t.gamma is not None for t in self.trajectories)

    @property
    def total_samples(self) -> int:
        return sum(len(t.r) for t in self.trajectories)

    def select(self, **criteria: Any) -> TrajectorySet:
        """Trajectories whose metadata equal the given values (a list/tuple means 'one of')."""

        def ok(t: Trajectory) -> bool:
            for k, v in criteria.items():
                allowed = v if isinstance(v, list | tuple | set) else [v]
                if t.meta.get(k) not in allowed:
                    return False
            return True

        return TrajectorySet([t for t in self.trajectories if ok(t)])

    def assign_split(self, validation_fraction: float, seed: int) -> TrajectorySet:
        """Mark each trajectory ``train`` or ``validation``: a seeded split by trajectory, done
        per ``source`` so both random and regular motion appear in each part."""
        rng = np.random.default_rng(seed)
        split = ["train"] * len(self.trajectories)
        for source in sorted({str(t.meta["source"]) for t in self.trajectories}):
            idx = [k for k, t in enumerate(self.trajectories) if str(t.meta["source"]) == source]
            if len(idx) < 2:
                continue
            n_val = int(np.clip(round(validation_fraction * len(idx)), 1, len(idx) - 1))
            for k in rng.permutation(idx)[:n_val]:
                split[int(k)] = "validation"
        return TrajectorySet(
            [Trajectory(t.r, {**t.meta, "split": s}, t.gamma) for t, s in zip(self.trajectories, split)]
        )

    def with_outputs(self, outputs: Sequence[NDArray[np.float64]]) -> TrajectorySet:
        if len(outputs) != len(self.trajectories):
            raise ValueError(f"{len(outputs)} outputs for {len(self.trajectories)} trajectories")
        return TrajectorySet(
            [Trajectory(t.r, dict(t.meta), np.asarray(g, dtype=float)) for t, g in zip(self.trajectories, outputs)]
        )

    def concat(self, other: TrajectorySet) -> TrajectorySet:
        return TrajectorySet(self.trajectories + other.trajectories)

    def first_samples(self, max_samples: int) -> TrajectorySet:
        """Whole trajectories, in order, until ``max_samples`` samples are reached (the last one
        taken may pass it)."""
        out, total = [], 0
        for t in self.trajectories:
            if total >= max_samples:
                break
            out.append(t)
            total += len(t.r)
        return TrajectorySet(out)

    def offset_free(self) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
        """(r - r_0, gamma - r_0) per trajectory: each relative to its first input, where the stage
        rests (the data an offset-free model such as (2.3) is identified on)."""
        return [(t.r - t.r[0], t.gamma - t.r[0]) for t in self.trajectories]  # type: ignore[operator]

    # ----------------------------------------------------------------------------------------
    def to_frame(self) -> pd.DataFrame:
        frames = []
        for k, t in enumerate(self.trajectories):
            n = len(t.r)
            rate = float(t.meta["rate_hz"])
            cols: dict[str, Any] = {
                "traj_id": np.full(n, k, dtype=np.int32),
                "sample": np.arange(n, dtype=np.int32),
                "t_s": np.arange(n) / rate,
                "r_x_m": t.r[:, 0],
                "r_y_m": t.r[:, 1],
            }
            if t.gamma is not None:
                if len(t.gamma) != n:
                    raise ValueError(f"trajectory {k}: output has {len(t.gamma)} samples, input {n}")
                cols["gamma_x_m"] = t.gamma[:, 0]
                cols["gamma_y_m"] = t.gamma[:, 1]
            for key in META_COLUMNS:
                cols[key] = np.repeat(t.meta.get(key, "unassigned" if key == "split" else np.nan), n)
            frames.append(pd.DataFrame(cols))
        frame = pd.concat(frames, ignore_index=True)
        for key in ("source", "shape", "split"):
            frame[key] = frame[key].astype(str).astype("category")
        frame["generation"] = frame["generation"].astype(np.int16)
        frame["seed"] = frame["seed"].astype(np.int64)
        return frame

    @classmethod
    def from_frame(cls, frame: pd.DataFrame) -> TrajectorySet:
        out = []
        has_gamma = all(c in frame.columns for c in OUTPUT_COLUMNS)
        for _, g in frame.groupby("traj_id", sort=True, observed=True):
            g = g.sort_values("sample")
            first = g.iloc[0]
            meta = {k: (first[k].item() if hasattr(first[k], "item") else first[k]) for k in META_COLUMNS}
            meta["source"], meta["shape"], meta["split"] = str(meta["source"]), str(meta["shape"]), str(meta["split"])
            r = g[list(INPUT_COLUMNS)].to_numpy(dtype=float)
            gamma = g[list(OUTPUT_COLUMNS)].to_numpy(dtype=float) if has_gamma else None
            out.append(Trajectory(r, meta, gamma))
        return cls(out)

    def write(self, path: str | Path) -> None:
        """Write atomically to Parquet."""
        write_parquet(path, self.to_frame())

    @classmethod
    def read(cls, path: str | Path, require_outputs: bool = False) -> TrajectorySet:
        """Read and validate a Parquet set; NaN/inf in a signal column is a :class:`DataError`."""
        need = ["traj_id", "sample", *INPUT_COLUMNS, *META_COLUMNS]
        finite = list(INPUT_COLUMNS)
        if require_outputs:
            need += list(OUTPUT_COLUMNS)
            finite += list(OUTPUT_COLUMNS)
        frame = read_parquet(path, required_columns=need, finite_columns=finite)
        counts = frame.groupby("traj_id", observed=True)["sample"].agg(["min", "max", "count"])
        broken = counts[(counts["min"] != 0) | (counts["max"] != counts["count"] - 1)]
        if len(broken):
            raise DataError(path, f"trajectory {int(broken.index[0])} has missing or repeated samples")
        return cls.from_frame(frame)


def read_log_sets(folder: str | Path, names: Sequence[str], rate_hz: float) -> TrajectorySet:
    """The logged sets ``<folder>/<name>.parquet`` of ``names``, outputs required, one after the other.

    Every trajectory must be logged at ``rate_hz`` (the rate a model of them samples at): another
    rate in a file is a :class:`DataError` naming it.
    """
    logs = TrajectorySet([])
    for name in names:
        path = Path(folder) / f"{name}.parquet"
        part = TrajectorySet.read(path, require_outputs=True)
        rates = {float(t.meta["rate_hz"]) for t in part}
        if rates != {float(rate_hz)}:
            raise DataError(path, f"logged at {sorted(rates)} Hz, the model's rate_hz is {rate_hz}")
        logs = logs.concat(part)
    return logs


def training_splits(
    folder: str | Path, names: Sequence[str], rate_hz: float, repeat: Mapping[str, int] | None = None
) -> tuple[TrajectorySet, TrajectorySet]:
    """The train and validation splits of the log sets ``names`` (:func:`read_log_sets`).

    ``repeat[name] = n`` makes each train trajectory of that set count ``n`` times (appended after
    the others, in ``repeat``'s order; n <= 1: once).  Both splits must hold a trajectory.
    """
    repeat = dict(repeat or {})
    unknown = sorted(set(repeat) - set(names))
    if unknown:
        raise ArgumentError("repeat", f"names log sets not among those read ({list(names)}): {unknown}")
    logs = read_log_sets(folder, names, rate_hz)
    train, val = logs.select(split="train"), logs.select(split="validation")
    for name, times in repeat.items():
        extra = read_log_sets(folder, [name], rate_hz).select(split="train")
        for _ in range(max(times, 1) - 1):
            train = train.concat(extra)
    if len(train) == 0 or len(val) == 0:
        raise DataError(folder, "the training data need trajectories in both the train and validation splits")
    return train, val
