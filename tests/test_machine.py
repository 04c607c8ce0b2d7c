"""Your own machine's files: the exported inputs (read as a controller would, with pandas only) and
the logs read back, with every check a log must pass."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from conftest import smoke_config
from ddtp.errors import DataError, PlantLimitError
from ddtp.experiments.dataset import Trajectory, TrajectorySet
from ddtp.machine import MachineLogs, export_inputs, find_log, log_frame, read_logs
from ddtp.plant.limits import InputGuard

RATE = 400.0


@pytest.fixture(scope="module")
def guard():
    plant = smoke_config().plant
    return InputGuard(plant.workspace, plant.limits)


def inputs(n=3, seed=0):
    """Smooth made-up moves inside the workspace, of different lengths."""
    rng = np.random.default_rng(seed)
    out = []
    for k in range(n):
        m = 120 + 37 * k
        s = 0.5 - 0.5 * np.cos(np.linspace(0, np.pi, m))
        a, b = 0.1 + 0.05 * rng.random(2), 0.1 + 0.05 * rng.random(2)
        r = a + s[:, None] * (b - a)
        meta = {
            "source": "random",
            "shape": f"move{k}",
            "speed_m_s": np.nan,
            "a_max_m_s2": 1.0,
            "generation": 2,
            "seed": k,
            "rate_hz": RATE,
        }
        out.append(Trajectory(r, meta))
    return TrajectorySet(out)


def machine(r):
    """A made-up machine: a lag of 3 samples and a small gain error."""
    return np.vstack([np.repeat(r[:1], 3, axis=0), r[:-3]]) * (1 + 2e-4)


def test_export_is_a_plain_csv_with_its_limits(tmp_path, guard):
    s = inputs()
    summary = export_inputs(s, tmp_path / "gen2.csv", guard, RATE)
    csv = pd.read_csv(tmp_path / "gen2.csv")
    assert list(csv.columns) == ["traj_id", "sample", "t_s", "r_x_m", "r_y_m"]
    for k, t in enumerate(s):
        part = csv[csv.traj_id == k]
        np.testing.assert_allclose(part[["r_x_m", "r_y_m"]].to_numpy(), t.r, rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.diff(part.t_s), 1 / RATE, rtol=1e-9)
    side = json.loads((tmp_path / "gen2.json").read_text())
    assert side == json.loads(json.dumps(summary))
    assert side["rate_hz"] == RATE and side["trajectories"] == 3 and side["samples"] == len(csv)
    assert side["checked_against"]["a_abs_max_m_s2"] == guard.limits.a_abs_max_m_s2
    a_peak = max(np.abs(np.diff(np.vstack([t.r[:1], t.r, t.r[-1:]]), 2, axis=0)).max() * RATE**2 for t in s)
    assert side["a_peak_m_s2"] == pytest.approx(a_peak, rel=1e-9)
    assert [row["shape"] for row in side["per_trajectory"]] == ["move0", "move1", "move2"]


def test_export_refuses_an_input_the_machine_refuses(tmp_path, guard):
    s = inputs()
    s.trajectories[1].r[50, 0] = guard.workspace.x_max_m + 0.01
    with pytest.raises(PlantLimitError, match="trajectory 1 .*outside the workspace"):
        export_inputs(s, tmp_path / "bad.csv", guard, RATE)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("unit,suffix", [("mm", ".csv"), ("um", ".parquet"), ("m", ".csv")])
def test_a_log_reads_back_in_any_unit_with_its_inputs_metadata(tmp_path, unit, suffix):
    s = inputs()
    gammas = [machine(t.r) for t in s]
    frame = log_frame(s, gammas, RATE, unit)
    frame["t_s"] += 1234.5  # the controller's clock
    frame["following_error"] = 0.0  # other columns are ignored
    frame = pd.concat([frame[frame.traj_id == k] for k in (2, 0, 1)])  # the trajectories in any order
    path = tmp_path / f"log{suffix}"
    frame.to_csv(path, index=False) if suffix == ".csv" else frame.to_parquet(path, index=False)
    logs = read_logs(path, RATE, inputs=s)
    assert len(logs) == 3 and logs.has_outputs
    for t, t_in, g in zip(logs, s, gammas):
        np.testing.assert_allclose(t.gamma, g, rtol=0, atol=1e-12)
        assert t.r is not t_in.r and np.array_equal(t.r, t_in.r)
        assert t.meta["shape"] == t_in.meta["shape"] and t.meta["generation"] == 2


def test_a_log_without_inputs_is_one_machine_set(tmp_path):
    r = inputs(1).trajectories[0].r
    frame = log_frame([r], [machine(r)], RATE).drop(columns="traj_id")
    frame.to_csv(tmp_path / "one.csv", index=False)
    logs = read_logs(tmp_path / "one.csv", RATE, generation=1)
    assert len(logs) == 1 and logs.trajectories[0].meta["source"] == "machine"
    np.testing.assert_allclose(logs.trajectories[0].gamma, machine(r), atol=1e-15)


def spoil(name, frame):
    """The good log ``frame`` spoilt in the way ``name`` says (BAD: the message each must give)."""
    f = frame.copy()
    if name == "no gamma":
        f = f.drop(columns=["gamma_y_mm"])
    elif name == "mixed units":
        f = f.rename(columns={"gamma_y_mm": "gamma_y_m"})
    elif name == "nan":
        f.loc[f.index[200], "gamma_x_mm"] = np.nan
    elif name == "text":
        f["gamma_x_mm"] = f["gamma_x_mm"].astype(object)
        f.loc[f.index[7], "gamma_x_mm"] = "overflow"
    elif name == "backwards clock":
        f.loc[f.index[10], "t_s"] = f.loc[f.index[8], "t_s"]
    elif name == "wrong rate":
        f["t_s"] *= 2
    elif name == "dropped sample":
        f = f.drop(index=f.index[60])
    elif name == "missing trajectory":
        f = f[f.traj_id != 1]
    elif name == "unknown trajectory":
        f.loc[f.traj_id == 2, "traj_id"] = 5
    elif name == "shifted log":
        for k in range(3):
            rows = f.index[f.traj_id == k]
            f.loc[rows, ["r_x_mm", "r_y_mm"]] = np.roll(f.loc[rows, ["r_x_mm", "r_y_mm"]].to_numpy(), 1, axis=0)
    elif name == "logged twice":  # an aborted run of trajectory 1, then the whole set again after it
        f = pd.concat([f, f[f.traj_id == 1].iloc[:60]], ignore_index=True)
    elif name == "no traj_id":
        f = f.drop(columns="traj_id")
    elif name == "short":
        f = f[~((f.traj_id == 0) & (f.index > f.index[f.traj_id == 0][10]))]
    return f


BAD = {
    "no gamma": r"lacks \['gamma_y_<unit>'\]",
    "mixed units": r"mixes units \['m', 'mm'\]",
    "nan": r"'gamma_x_mm' holds 1 NaN.*line 202",
    "text": r"'gamma_x_mm' holds 1 NaN/inf/non-numeric.*line 9",
    "backwards clock": r"trajectory 0: t_s does not increase at line 12",
    "wrong rate": r"logged at 200 Hz; the inputs are at 400 Hz",
    "dropped sample": r"trajectory 0: a gap of 1 samples after t = 0.1475 s",
    "missing trajectory": r"lacks \[1\]",
    "unknown trajectory": r"lacks \[2\] and has unknown \[5\]",
    "shifted log": r"trajectory 0: the logged reference differs",
    "short": r"trajectory 0: 11 samples logged, at least 40 needed",
    "no traj_id": r"has no traj_id column, and the exported set has 3 trajectories",
    "logged twice": r"trajectory 1: its rows are not one block \(line 278 is followed by line 473\): logged twice",
}


@pytest.mark.parametrize("name", BAD)
def test_a_bad_log_is_refused_naming_what_and_where(tmp_path, name):
    s = inputs()
    frame = log_frame(s, [machine(t.r) for t in s], RATE, "mm")
    spoil(name, frame).to_csv(tmp_path / "log.csv", index=False)
    with pytest.raises(DataError, match=BAD[name]):
        read_logs(tmp_path / "log.csv", RATE, inputs=s)


def test_a_log_of_other_length_or_file_type_is_refused(tmp_path):
    s = inputs()
    two = TrajectorySet(s.trajectories[:2] + [Trajectory(s.trajectories[2].r[:-5], s.trajectories[2].meta)])
    frame2 = log_frame(s, [machine(t.r) for t in s], RATE, "mm")
    frame2.to_csv(tmp_path / "long.csv", index=False)
    with pytest.raises(DataError, match="trajectory 2: 194 samples logged, its input has 189"):
        read_logs(tmp_path / "long.csv", RATE, inputs=two)
    (tmp_path / "log.xlsx").write_text("x")
    with pytest.raises(DataError, match="a log is a .csv or .parquet file"):
        read_logs(tmp_path / "log.xlsx", RATE)
    (tmp_path / "empty.csv").write_text("")
    with pytest.raises(DataError, match="empty"):
        read_logs(tmp_path / "empty.csv", RATE)
    with pytest.raises(DataError, match="missing"):
        read_logs(tmp_path / "none.csv", RATE)


def test_a_row_is_named_as_the_file_numbers_it(tmp_path):
    """Comment and blank lines in a CSV count as an editor counts them; Parquet gives the row index."""
    s = inputs()
    frame = log_frame(s, [machine(t.r) for t in s], RATE, "mm")
    frame.loc[frame.index[200], "gamma_x_mm"] = np.nan
    body = frame.to_csv(index=False).splitlines()
    (tmp_path / "log.csv").write_text(
        "\n".join(["# logged by our controller", "", *body[:50], "# pause", *body[50:]]) + "\n"
    )
    with pytest.raises(DataError, match="first at line 205"):  # 2 lines before the header, 1 comment before the row
        read_logs(tmp_path / "log.csv", RATE, inputs=s)
    frame.to_parquet(tmp_path / "log.parquet", index=False)
    with pytest.raises(DataError, match=r"first at row index 200 \(0-based\)"):
        read_logs(tmp_path / "log.parquet", RATE, inputs=s)


def test_the_tolerances_are_settings(tmp_path):
    s = inputs()
    frame = log_frame(s, [machine(t.r) for t in s], RATE, "mm")
    frame["r_x_mm"] += 0.002  # the controller logged its reference 2 um off
    frame.to_csv(tmp_path / "log.csv", index=False)
    with pytest.raises(DataError, match="differs from the exported input by 2 um"):
        read_logs(tmp_path / "log.csv", RATE, inputs=s)
    logs = read_logs(tmp_path / "log.csv", RATE, MachineLogs(reference_tolerance_m=5e-6), inputs=s)
    assert len(logs) == 3


def test_the_log_of_a_set_is_its_csv_or_its_parquet_never_both(tmp_path):
    with pytest.raises(DataError, match=r"gen2\.csv.*missing: the machine's log of the input set 'gen2'\. Log it\.$"):
        find_log(tmp_path, "gen2", "Log it.")
    (tmp_path / "gen2.parquet").write_bytes(b"")
    assert find_log(tmp_path, "gen2") == tmp_path / "gen2.parquet"
    (tmp_path / "gen2.csv").write_text("")
    with pytest.raises(DataError, match=r"gen2\.parquet.*gen2\.csv is there too"):
        find_log(tmp_path, "gen2")
