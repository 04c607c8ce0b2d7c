"""Logged experiments in Parquet: round trip, split, and bad files (bad input)."""

from __future__ import annotations

import numpy as np
import pytest

from ddtp.errors import DataError
from ddtp.experiments.dataset import Trajectory, TrajectorySet


def make_set(n=10, outputs=True):
    rng = np.random.default_rng(0)
    trajs = []
    for k in range(n):
        r = 0.1 + 0.001 * rng.standard_normal((50 + k, 2))
        meta = {
            "source": "random" if k % 2 else "regular",
            "shape": "random" if k % 2 else "circle_r2mm",
            "speed_m_s": np.nan,
            "a_max_m_s2": 1.0,
            "generation": 1,
            "seed": k,
            "rate_hz": 400.0,
        }
        trajs.append(Trajectory(r, meta, r + 1e-6 if outputs else None))
    return TrajectorySet(trajs)


def test_round_trip_and_split(tmp_path):
    s = make_set().assign_split(0.2, seed=3)
    s.write(tmp_path / "a.parquet")
    back = TrajectorySet.read(tmp_path / "a.parquet", require_outputs=True)
    assert len(back) == 10
    np.testing.assert_array_equal(back.trajectories[3].gamma, s.trajectories[3].gamma)
    splits = [t.meta["split"] for t in back]
    assert splits.count("validation") == 2  # one per source
    assert {t.meta["source"] for t in back.select(split="validation")} == {"random", "regular"}


def test_nan_in_a_log_is_refused(tmp_path):
    s = make_set()
    s.trajectories[2].gamma[5, 1] = np.nan
    s.write(tmp_path / "nan.parquet")
    with pytest.raises(DataError, match="gamma_y_m.*NaN"):
        TrajectorySet.read(tmp_path / "nan.parquet", require_outputs=True)


def test_empty_truncated_and_missing_files_are_refused(tmp_path):
    (tmp_path / "empty.parquet").write_bytes(b"")
    with pytest.raises(DataError, match="empty"):
        TrajectorySet.read(tmp_path / "empty.parquet")
    make_set().write(tmp_path / "full.parquet")
    data = (tmp_path / "full.parquet").read_bytes()
    (tmp_path / "cut.parquet").write_bytes(data[: len(data) // 2])
    with pytest.raises(DataError, match="truncated"):
        TrajectorySet.read(tmp_path / "cut.parquet")
    with pytest.raises(DataError, match="missing"):
        TrajectorySet.read(tmp_path / "none.parquet")


def test_inputs_without_outputs_are_refused_where_outputs_are_needed(tmp_path):
    make_set(outputs=False).write(tmp_path / "in.parquet")
    assert len(TrajectorySet.read(tmp_path / "in.parquet")) == 10
    with pytest.raises(DataError, match="gamma_x_m"):
        TrajectorySet.read(tmp_path / "in.parquet", require_outputs=True)


def test_designed_acceleration_is_the_recorded_limit_else_the_input_peak():
    t = np.arange(100) / 400.0
    r = np.column_stack([0.1 + 0.5 * t**2, 0.1 + 0.25 * t**2])  # 1 and 0.5 m/s^2
    assert Trajectory(r, {"a_max_m_s2": 3.0}).designed_acceleration(400.0) == 3.0
    for meta in ({"a_max_m_s2": np.nan}, {}):
        assert Trajectory(r, meta).designed_acceleration(400.0) == pytest.approx(1.0)


def _logged(folder, name, n=5, rate=400.0):
    """A logged set ``<name>.parquet`` of ``n`` trajectories, every second one in the validation split."""
    s = make_set(n)
    for k, t in enumerate(s):
        t.meta["rate_hz"], t.meta["split"], t.meta["shape"] = rate, "validation" if k % 2 else "train", f"{name}_{k}"
    s.write(folder / f"{name}.parquet")
    return s


def test_log_sets_are_read_in_order_and_a_set_at_another_rate_is_refused(tmp_path):
    from ddtp.experiments.dataset import read_log_sets

    _logged(tmp_path, "gen1", 3)
    _logged(tmp_path, "gen2", 2)
    logs = read_log_sets(tmp_path, ["gen2", "gen1"], 400)
    assert [t.meta["shape"] for t in logs] == ["gen2_0", "gen2_1", "gen1_0", "gen1_1", "gen1_2"]
    _logged(tmp_path, "fast", 2, rate=1000.0)
    with pytest.raises(DataError, match=r"fast\.parquet.*logged at \[1000\.0\] Hz, the model's rate_hz is 400"):
        read_log_sets(tmp_path, ["gen1", "fast"], 400)


def test_training_splits_repeat_a_sets_train_trajectories(tmp_path):
    from ddtp.errors import ArgumentError
    from ddtp.experiments.dataset import training_splits

    _logged(tmp_path, "gen1", 4)  # train 0, 2; validation 1, 3
    _logged(tmp_path, "gen2", 3)  # train 0, 2; validation 1
    train, val = training_splits(tmp_path, ["gen1", "gen2"], 400, {"gen2": 3})
    assert [t.meta["shape"] for t in train] == ["gen1_0", "gen1_2", "gen2_0", "gen2_2"] + ["gen2_0", "gen2_2"] * 2
    assert [t.meta["shape"] for t in val] == ["gen1_1", "gen1_3", "gen2_1"]
    once, _ = training_splits(tmp_path, ["gen1", "gen2"], 400, {"gen2": 0})
    assert len(once) == 4
    with pytest.raises(ArgumentError, match=r"repeat.*\['gen3'\]"):
        training_splits(tmp_path, ["gen1"], 400, {"gen3": 2})
    _logged(tmp_path, "tiny", 1)  # one trajectory: no validation split
    with pytest.raises(DataError, match="both the train and validation splits"):
        training_splits(tmp_path, ["tiny"], 400)
