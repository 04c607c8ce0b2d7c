"""The measurements of reports/benchmarks.md (ddtp.benchmarks): each timing returns positive rates and
the sizes it was given; the rows tabulated from the other stages' metrics hold known answers."""

from __future__ import annotations

import pytest

from conftest import known_system, ramp
from ddtp import benchmarks as bench
from ddtp.drone.fusion import MapSettings
from ddtp.errors import ArgumentError
from ddtp.geometry.shapes import circle


def test_twin_rate_is_positive_and_its_rows_are_the_batch_sizes_given(cfg):
    rate = cfg.plant.input_rate_hz
    pool = [ramp([0.1, 0.1], [0.11, 0.1], 0.5, rate), ramp([0.1, 0.1], [0.1, 0.11], 1.0, rate)]
    rows = bench.time_twin(cfg.plant, pool, [1, 3], seed=0)
    assert [r["batch size"] for r in rows] == [1, 3]
    # batch 1 is the first input; batch 3 reuses the pool cyclically: 0.5 + 1.0 + 0.5 s
    n = [len(p) for p in pool]
    assert rows[0]["trajectory-s simulated"] == pytest.approx(n[0] / rate)
    assert rows[1]["trajectory-s simulated"] == pytest.approx((2 * n[0] + n[1]) / rate)
    for r in rows:
        assert r["wall s"] > 0 and r["µs per control step"] > 0
        assert r["trajectory-s per s"] == pytest.approx(r["trajectory-s simulated"] / r["wall s"])
    with pytest.raises(ArgumentError, match="pool"):
        bench.time_twin(cfg.plant, [], [1], seed=0)


def test_stage1_is_timed_once_per_n_given(cfg):
    c = circle(0.005, n=400).transformed(offset=(0.1, 0.1))
    rows = bench.time_stage1(c, known_system(), cfg.optim, cfg.plant, a_max_m_s2=1.0, points=[30, 40])
    assert [r["N"] for r in rows] == [30, 40]
    for r in rows:
        assert r["T s"] > 0 and r["IPOPT iterations"] >= 1 and r["total s"] > 0
        assert str(r["status"]) == "converged"


def test_fusion_rate_is_the_measurements_over_the_best_time():
    out = bench.time_fusion(MapSettings(), chunk=2000, repeats=2)
    assert out["measurements"] == 2000 and out["grid_points"] > 0
    assert out["s"] > 0 and out["measurements_per_s"] == pytest.approx(2000 / out["s"])
    assert out["pairs_per_measurement"] > 0


def test_training_roofline_is_the_better_axis():
    axis = dict(train_windows=10, epochs=2, epoch_s=1.0, best_val_sigma_um=2.0)
    train = {
        "device": "cpu",
        "x": {**axis, "samples_per_s": 50.0, "roofline_samples_per_s": 100.0},
        "y": {**axis, "samples_per_s": 60.0, "roofline_samples_per_s": 80.0},
    }
    rows = bench.training_rows(train)
    assert [r["axis"] for r in rows] == ["x", "y"]
    assert [r["% of the roofline (best of both)"] for r in rows] == [50.0, 60.0]


def test_optimisation_rows_per_a_max_and_shape():
    case = dict(stage1_points=10, stage1_iterations=3, stage1_solve_s=0.5, samples=8, success=True)
    results = {
        1.0: {"cases": {"letter_u": {**case, "stage2_iterations": {"x": 4, "y": 5}, "stage2_solve_s": 0.2}}},
        0.3: {"cases": {"letter_r": {**case, "success": False}}},  # stage 2 never ran
    }
    rows = bench.optimisation_rows(results)
    assert [(r["shape"], r["a_max"]) for r in rows] == [("letter_u", "1"), ("letter_r", "0.3")]
    assert rows[0]["stage 2 iterations x / y"] == "4 / 5" and rows[0]["converged"] == "yes"
    assert rows[1]["stage 2 iterations x / y"] == "None / None" and rows[1]["stage 2 s"] is None
    assert rows[1]["converged"] == "no"


def test_stage2_rows_name_the_tolerance():
    r = dict(shape="s", axis="x", solver="ours", objective=1.0, gap_pct=0.0, status="converged", wall_s=0.1)
    rows = bench.stage2_rows({"rows": [{**r, "time_to_best_s": 0.05, "time_vs_reference": 1.0}]}, 1.0)
    assert rows[0]["time to within 1 % of best, s"] == 0.05 and rows[0]["vs ours"] == 1.0


def run(grad, step_s, wall_s=1.0, trials=5):
    return dict(
        gradient=grad,
        step_s_median=step_s,
        jacobian_s_median=None if step_s is None else step_s / 4,
        qp_s_median=None if step_s is None else 3 * step_s / 4,
        qp_iterations_median=100,
        wall_s=wall_s,
        trials=trials,
    )


def test_ilc_rows_take_medians_over_runs_and_leave_untimed_runs_out():
    runs = {"a": run("LM", 0.010), "b": run("LM", 0.030), "c": run("LM", 0.020), "d": run("NL1", None)}
    rows = bench.ilc_rows({"sim_models": {"process": "nl2", "samples": 314, "runs": runs}})
    assert len(rows) == 1  # NL1 had no timed step
    (r,) = rows
    assert (
        r["runs"] == 3 and r["Jacobian + QP ms"] == pytest.approx(20.0) and r["slowest run ms"] == pytest.approx(30.0)
    )
    assert r["Jacobian ms"] == pytest.approx(5.0) and r["QP ms"] == pytest.approx(15.0)
    # trial: the wall time less the (trials - 1) timed steps, per trial: (1 - 4 * 0.02) / 5 s
    assert r["trial (process) ms"] == pytest.approx((1.0 - 4 * 0.020) / 5 * 1e3)


def test_ilc_misses_are_the_rows_over_the_target():
    rows = [
        {"Jacobian + QP ms": 50.0, "slowest run ms": 90.0},
        {"Jacobian + QP ms": 50.0, "slowest run ms": 120.0},
        {"Jacobian + QP ms": 101.0, "slowest run ms": 101.0},
    ]
    assert bench.ilc_misses(rows) == rows[1:]
    assert bench.ilc_misses(rows, target_ms=200.0) == []


def test_flight_rows_leave_the_calibrated_estimate_out_of_the_whole_flight():
    seeds = [
        {"timings_s": {"wall": 10.0, "plan": 1.0, "calibrated": 2.0}, "flight_s": 100.0, "samples": 5},
        {"timings_s": {"wall": 12.0, "plan": 3.0, "calibrated": 2.0}, "flight_s": 120.0, "samples": 7},
    ]
    rows = bench.flight_rows({("dem", "greedy"): {"per_seed": seeds, "steps": 4, "fusion_measurements_per_s": 9.0}})
    (r,) = rows
    assert (r["scene"], r["planner"], r["flights"]) == ("dem", "greedy", 2)
    assert r["whole flight s"] == 9.0 and r["plan s"] == 2.0 and r["fusion s"] == 0.0  # a missing timing is 0
    assert r["flown s"] == 110.0 and r["LiDAR returns"] == 6.0


def test_tabulated_reads_what_the_other_stages_wrote_and_leaves_out_what_they_did_not(tmp_path):
    from ddtp.io import write_json

    case = dict(stage1_points=10, stage1_iterations=3, stage1_solve_s=0.5, samples=8, success=True)
    write_json(tmp_path / "ch2_results_a_max_1.json", {"cases": {"letter_u": case}})
    write_json(tmp_path / "ch2_results_a_max_0.3.json", {"cases": {"letter_r": case}})
    r = dict(shape="s", axis="x", solver="ours", objective=1.0, gap_pct=0.0, status="converged", wall_s=0.1)
    write_json(tmp_path / "bench.json", {"rows": [{**r, "time_to_best_s": 0.05, "time_vs_reference": 1.0}]})
    runs = {"a": run("LM", 0.2), "b": run("LM", 0.01)}
    write_json(tmp_path / "ilc_sim_inits.json", {"process": "nl2", "samples": 314, "runs": runs})
    write_json(tmp_path / "ilc_other.json", {"process": "nl2", "samples": 314, "runs": runs})  # not timed
    seeds = [{"timings_s": {"wall": 10.0}, "flight_s": 100.0, "samples": 5}]
    flight = {"per_seed": seeds, "steps": 4, "fusion_measurements_per_s": 9.0}
    write_json(tmp_path / "drone_flight_dem_greedy.json", flight)
    write_json(tmp_path / "drone_flight_sand_greedy.json", flight)  # a scene not asked for
    out = bench.tabulated(tmp_path, [0.3, 1.0], "bench", 0.02, ["dem"])
    assert [(r["shape"], r["a_max"]) for r in out["optimisation_rows"]] == [("letter_r", "0.3"), ("letter_u", "1")]
    assert out["stage2"]["rows"][0]["objective"] == 1.0 and out["tolerance_pct"] == 2.0
    assert "time to within 2 % of best, s" in out["stage2_rows"][0]
    assert [r["campaign"] for r in out["ilc_rows"]] == ["sim_inits"] and out["ilc_misses"] == out["ilc_rows"]
    assert out["ilc_target_ms"] == bench.ILC_TARGET_MS == 100.0  # the slowest run, 200 ms, misses it
    assert [(r["scene"], r["planner"]) for r in out["flight_rows"]] == [("dem", "greedy")]
    assert out["timing_sections"] == []  # the DAG never timed here


def test_the_metrics_and_what_the_run_logs_of_them():
    axis = dict(train_windows=10, epochs=2, epoch_s=1.5, best_val_sigma_um=2.0)
    train = {
        "device": "cpu",
        "x": {**axis, "samples_per_s": 50.0, "roofline_samples_per_s": 100.0},
        "y": {**axis, "samples_per_s": 60.0, "roofline_samples_per_s": 80.0},
    }
    twin = [{"batch size": 1, "trajectory-s per s": 40.0}, {"batch size": 8, "trajectory-s per s": 200.0}]
    stage1 = [{"N": 30, "T s": 1.0}]
    m = bench.summary(twin, stage1, {"twin_speed_traj_s_per_s": 150.0}, {"n4sid_s": 0.25}, train)
    assert list(m) == [
        "twin",
        "twin_speed_experiments",
        "n4sid_s",
        "train_samples_per_s",
        "train_epoch_s",
        "train_roofline_pct",
        "stage1",
    ]
    assert m["twin"] == twin and m["stage1"] == stage1 and m["twin_speed_experiments"] == 150.0
    assert m["train_samples_per_s"] == {"x": 50.0, "y": 60.0} and m["train_epoch_s"] == {"x": 1.5, "y": 1.5}
    assert m["train_roofline_pct"] == {"x": 50.0, "y": 60.0}
    assert bench.run_metrics(m) == {
        "twin_traj_s_per_s_batch1": 40.0,
        "twin_traj_s_per_s_batch8": 200.0,
        "n4sid_s": 0.25,
        "train_samples_per_s_x": 50.0,
    }
