"""ddtp.ilc.summary: a campaign's trial runs summarised over the seeds, written and read back."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

from ddtp.errors import DataError
from ddtp.ilc.campaign import TrialRun
from ddtp.ilc.obilc import IterationRecord
from ddtp.ilc.summary import (
    SUMMARY_KEY,
    campaign_metrics,
    read_campaign,
    read_campaigns,
    seed_runs,
    summarise_campaign,
    summarise_run,
    write_campaign,
)
from ddtp.status import SolverStatus


def _record(jac_s, qp_s, iters=10, message="solved"):
    return IterationRecord(1, 0.0, 0.0, 1.0, 0.0, jac_s, qp_s, iters, SolverStatus.CONVERGED, message)


def _trials(rms, records=(), status=SolverStatus.MAX_ITERATIONS, message="", wall_s=1.0, n=4):
    u, y = np.full((n, 2), rms[0]), np.full((n, 2), rms[-1])
    return TrialRun(list(rms), list(records), (u, u + 1), (y, y + 1), status, message, wall_s)


def test_a_run_over_its_seeds():
    seed0 = _trials([10.0, 4.0, 2.0], [_record(0.1, 1.0), _record(0.3, 2.0, message="solved inaccurate")], wall_s=2.0)
    seed1 = _trials([12.0, 6.0], [_record(0.2, 3.0)], SolverStatus.QP_FAILED, "the QP failed", wall_s=4.0)
    r = summarise_run("LM", "stage1", 0.5, [7, 8], [seed0, seed1])
    assert (r["gradient"], r["init"], r["c"], r["seeds"], r["trials"]) == ("LM", "stage1", 0.5, [7, 8], 3)
    np.testing.assert_allclose(r["rms_um"], [11.0, 5.0, 4.0])  # the failed seed counts with its last trial
    np.testing.assert_allclose(r["rms_sd_um"], [np.sqrt(2.0), np.sqrt(2.0), np.sqrt(8.0)])
    assert (r["rms_before_um"], r["rms_after_um"], r["reduction"]) == (11.0, 4.0, 11.0 / 4.0)
    assert r["rms_after_sd_um"] == pytest.approx(np.sqrt(8.0))
    assert r["status"] == SolverStatus.QP_FAILED and r["message"] == "seed 8: the QP failed"
    assert r["wall_s"] == 3.0 and r["jacobian_s_median"] == pytest.approx(0.2) and r["qp_s_median"] == 2.0
    assert r["step_s_median"] == pytest.approx(2.3) and r["qp_iterations_median"] == 10.0 and r["qp_inaccurate"] == 1
    assert [p["seed"] for p in r["per_seed"]] == [7, 8] and r["per_seed"][1]["rms_um"] == [12.0, 6.0]


def test_a_run_without_a_step_has_no_timings():
    r = summarise_run("NL1", "constant_speed", 0.5, [0], [_trials([5.0])])
    assert r["jacobian_s_median"] is None and r["qp_s_median"] is None and r["step_s_median"] is None
    assert r["rms_sd_um"] == [0.0] and r["reduction"] == 1.0 and r["qp_inaccurate"] == 0


def test_a_campaign_is_seed_major_and_round_trips(tmp_path):
    plan = [("lm", "stage1", 0.2), ("lm", "stage1", 0.5), ("nl1", "constant_speed", 0.5)]
    seeds = [0, 1]
    # results[k * len(plan) + j]: run j on seed k; rms 100 j + 10 k + (3, 1)
    results = [_trials([100.0 * j + 10 * k + 3, 100.0 * j + 10 * k + 1]) for k in range(2) for j in range(3)]
    starts = {"stage1": (np.full((4, 2), 1.0), None), "constant_speed": (np.full((4, 2), 2.0), None)}
    models = {"lm": SimpleNamespace(name="LM"), "nl1": SimpleNamespace(name="NL1")}
    summary, arrays = summarise_campaign("sim", "nl2", "main", seeds, plan, models, starts, results)
    assert list(summary["runs"]) == ["lm/stage1/c0.2", "lm/stage1/c0.5", "nl1/constant_speed/c0.5"]
    assert summary["samples"] == 4 and summary["seeds"] == seeds and summary["process"] == "nl2"
    np.testing.assert_array_equal(arrays["lm/stage1/c0.5/rms_um"], [[103.0, 101.0], [113.0, 111.0]])
    assert summary["runs"]["nl1/constant_speed/c0.5"]["gradient"] == "NL1"
    assert summary["runs"]["lm/stage1/c0.5"]["rms_um"] == [108.0, 106.0]
    # one target per start, where its first run puts it
    np.testing.assert_array_equal(arrays["stage1/target"], starts["stage1"][0])
    np.testing.assert_array_equal(arrays["constant_speed/target"], starts["constant_speed"][0])
    np.testing.assert_array_equal(arrays["nl1/constant_speed/c0.5/u_last"], np.full((4, 2), 201.0))  # seed 0's
    assert list(arrays)[:6] == [
        "stage1/target",
        "lm/stage1/c0.2/rms_um",
        "lm/stage1/c0.2/u_first",
        "lm/stage1/c0.2/y_first",
        "lm/stage1/c0.2/u_last",
        "lm/stage1/c0.2/y_last",
    ]
    write_campaign(tmp_path / "sim.npz", summary, arrays)
    with np.load(tmp_path / "sim.npz") as z:
        assert z.files[-1] == SUMMARY_KEY and z.files[:-1] == list(arrays)
    back, back_arrays = read_campaign(tmp_path / "sim.npz")
    assert back == json.loads(json.dumps(summary)) and list(back_arrays) == list(arrays)
    assert all(np.array_equal(back_arrays[k], v) for k, v in arrays.items())


def test_each_seed_run_is_named_and_tagged_run_major():
    """results are seed-major (run j on seed k at k * len(plan) + j); the seed runs come run-major."""
    plan = [("lm", "stage1", 0.2), ("nl1", "constant_speed", 0.5)]
    results = ["j0 k0", "j1 k0", "j0 k1", "j1 k1"]
    runs = seed_runs(plan, [7, 8], results)
    assert [(label, res) for label, _, res in runs] == [
        ("lm/stage1/c0.2/seed7", "j0 k0"),
        ("lm/stage1/c0.2/seed8", "j0 k1"),
        ("nl1/constant_speed/c0.5/seed7", "j1 k0"),
        ("nl1/constant_speed/c0.5/seed8", "j1 k1"),
    ]
    assert runs[3][1] == {"gradient": "nl1", "init": "constant_speed", "c": 0.5, "seed": 8}


def test_a_campaigns_headline_numbers():
    summary = {"runs": {"a": {"rms_after_um": 3.0}, "b": {"rms_after_um": 1.5}, "c": {"rms_after_um": 9.0}}}
    assert campaign_metrics(summary) == {"runs": 3, "best_rms_after_um": 1.5, "worst_rms_after_um": 9.0}


def test_campaigns_read_by_name_and_a_missing_one_names_its_writer(tmp_path):
    write_campaign(tmp_path / "a.npz", {"campaign": "a"}, {"x": np.arange(3.0)})
    data = read_campaigns(tmp_path, ["a"], writer="ilc_campaign")
    assert list(data) == ["a"] and data["a"][0] == {"campaign": "a"} and list(data["a"][1]["x"]) == [0.0, 1.0, 2.0]
    with pytest.raises(DataError, match=r"b\.npz.*expected campaign 'b' written by ilc_campaign"):
        read_campaigns(tmp_path, ["a", "b"], writer="ilc_campaign")
