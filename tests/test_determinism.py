"""ddtp.determinism: which metrics two runs must share, and the differences it reports."""

from __future__ import annotations

import json

from ddtp.determinism import differences, is_timing, main


def test_timings_are_left_out_and_results_are_not():
    for file, key in [
        ("ch2_results_a_max_1.json", "cases.letter_r.solve_s"),
        ("ch2_results_a_max_1.json", "cases.letter_r.stage2_solve_s"),
        ("ilc_sim_models.json", "runs.lm/constant_speed/c0.3.jacobian_s_median"),
        ("train_nl2_gen1.json", "x.samples_per_s"),
        ("experiments_gen1.json", "twin_speed_traj_s_per_s"),
        ("drone_flight_dem_greedy.json", "per_seed.0.timings_s.gp"),
        ("ilc_figures.json", "rows.2.qp_ms"),
        ("table_2_2.json", "rows.0.solve s"),
        ("horizon_study.json", "groups.letters.0.solve_rel"),
        ("pipeline_timing.json", "stages.sysid"),
        ("benchmarks_stage2_long.json", "instances.letter_r.x.best_objective"),
    ]:
        assert is_timing(file, key), (file, key)
    for file, key in [
        ("ch2_results_a_max_1.json", "cases.letter_r.duration_s"),
        ("ch2_tradeoff.json", "points.letters.0.T_s"),
        ("ilc_sim_models.json", "runs.lm/constant_speed/c0.3.rms_um.4"),
        ("train_nl2_gen1.json", "x.val_sigma_um"),
        ("table_2_2.json", "letter_r.a_max_1.L2_pct"),
        ("ilc_inits.json", "durations.main.stage1_T_s"),
        ("table_2_2.json", "rows.0.T s"),
        ("table_2_2.json", "rows.0.T kinematic s"),
        ("horizon_study.json", "groups.letters.0.T_rel"),
    ]:
        assert not is_timing(file, key), (file, key)


def test_differences_name_each_changed_or_missing_value(tmp_path, capsys):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    run = {"x": {"val_sigma_um": 3.673, "epoch_s": 1.0, "curve": [1.0, float("nan")]}, "status": "ok"}
    (a / "train.json").write_text(json.dumps(run))
    (b / "train.json").write_text(json.dumps({**run, "x": {**run["x"], "epoch_s": 2.0}}))
    assert differences(a, b) == []  # only a timing moved; NaN equals NaN
    (b / "train.json").write_text(json.dumps({**run, "x": {**run["x"], "val_sigma_um": 3.699}}))
    (b / "extra.json").write_text(json.dumps({"k": 1}))
    diff = differences(a, b)
    assert diff == ["extra.json: k: '<missing>' != 1", "train.json: x.val_sigma_um: 3.673 != 3.699"]
    assert main([str(a), str(b)]) == 1
    assert "2 of 4 values differ" in capsys.readouterr().out
    assert main([str(a), str(tmp_path / "nowhere")]) == 2  # a wrong folder is no pass
