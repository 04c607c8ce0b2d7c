"""ddtp.ilc.analysis: Table 3.1's prediction errors and Fig. 3.10's staircase, on known answers."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from ddtp.errors import ArgumentError
from ddtp.ilc import analysis


def _traj(r, gamma, a_max=None):
    return SimpleNamespace(
        r=np.asarray(r, float), gamma=np.asarray(gamma, float), designed_acceleration=lambda _: a_max
    )


def test_errors_pool_every_trajectory_and_their_statistics_are_known():
    t1 = _traj(np.zeros((3, 2)), [[1e-6, 2e-6], [3e-6, 4e-6], [5e-6, 6e-6]])
    t2 = _traj(np.ones((1, 2)), [[1.0, 1.0 + 7e-6]])
    e = analysis.prediction_errors([t1, t2], {"zero": lambda r: r, "gamma": lambda r: np.zeros_like(r) + r})
    assert e["zero"].shape == (4, 2)
    np.testing.assert_allclose(e["zero"], [[1e-6, 2e-6], [3e-6, 4e-6], [5e-6, 6e-6], [0.0, 7e-6]], atol=1e-15)
    s = analysis.error_stats_um(e["zero"])
    assert s["mu_um"] == pytest.approx(28 / 8)
    assert s["sigma_um"] == pytest.approx(np.std([1, 2, 3, 4, 5, 6, 0, 7]))
    assert s["sigma_x_um"] == pytest.approx(np.std([1, 3, 5, 0])) and s["sigma_y_um"] == pytest.approx(
        np.std([2, 4, 6, 7])
    )


def test_the_trajectories_designed_within_the_limit():
    ts = [_traj(np.zeros((1, 2)), np.zeros((1, 2)), a) for a in (1.0, 3.0, 3.0 + 1e-12, 3.1)]
    assert analysis.designed_within(ts, 3.0, 400.0) == ts[:3]


def test_the_pair_predictor_runs_each_axis_on_its_own_input():
    class Net:
        def __init__(self, gain):
            self.gain = gain

        def predict(self, series):
            return [self.gain * np.asarray(s) for s in series]

    r = np.array([[1.0, 10.0], [2.0, 20.0]])
    np.testing.assert_array_equal(analysis.pair_predictor([Net(2.0), Net(-1.0)])(r), [[2.0, -10.0], [4.0, -20.0]])


def test_table_rows_and_cells():
    errors = {"LM": np.array([[1e-6, -1e-6]]), "NL1": np.array([[2e-6, 2e-6]])}
    thesis = {"LM": {"sigma_um": 236.4, "description": "linear"}, "NL1": {"sigma_um": "16.5", "description": "ANN"}}
    rows = analysis.table_3_1_rows(errors, {"LM": None, "NL1": 200.0}, thesis)
    assert [r["model"] for r in rows] == ["LM", "NL1"]
    assert rows[0]["sigma_um"] == pytest.approx(1.0) and rows[1]["mu_um"] == pytest.approx(2.0)
    assert rows[1]["thesis_sigma_um"] == 16.5 and list(rows[0])[:3] == ["model", "history_ms", "sigma_um"]
    assert [c["history"] for c in analysis.table_3_1_cells(rows)] == ["—", "200 ms"]


class Quantiser:
    """A stand-in network whose output is its last input rounded down to ``step``: a staircase of known steps."""

    def __init__(self, step_m: float, history: int = 80):
        self.step, self.spec = step_m, SimpleNamespace(history=history)

    def predict(self, series):
        return [np.floor(np.asarray(s) / self.step) * self.step for s in series]


def test_the_staircase_of_a_quantiser_has_its_steps():
    """Output floor(80 l / q) q along l in [l0, l0 (1 + rel)]: its residual jumps once per multiple of q
    crossed, by about q, and spans about q (the line drifts 0.07 um per point, below a jump's 0.1 um);
    inside the training data (l0 small) no multiple is crossed."""
    q, l0, rel, points = 1e-6, 1.0, 5e-7, 600
    st = analysis.staircase_families(Quantiser(q), l0, 1.25e-4, rel, points)
    labels = list(st.curves)
    assert labels == [
        "l0 = 1 m (thesis)",
        "l0 = 1 m, absolute inputs rounded to float32",
        "l0 = 0.000125 m (inside the training data)",
    ]
    x = 80 * l0 * (1 + rel * np.linspace(0, 1, points))
    crossed = int(np.count_nonzero(np.diff(np.floor(x / q))))
    assert crossed >= 39 and st.steps[labels[0]] == crossed
    jumps = np.abs(np.diff(st.curves[labels[0]]))
    assert jumps[jumps > analysis.JUMP_M] == pytest.approx(q, rel=0.1)
    assert st.spans_um[labels[0]] == pytest.approx(q * 1e6, rel=0.1)
    assert st.steps[labels[2]] == 0 and st.spans_um[labels[2]] < 1e-6
    np.testing.assert_array_equal(st.relative, rel * np.linspace(0, 1, points))
    assert st.cells()[0] == {"family": labels[0], "span_um": f"{st.spans_um[labels[0]]:.3g}", "jumps": crossed}


def test_rounding_the_inputs_to_float32_makes_a_staircase_of_their_spacing():
    """A linear network (the quantiser at a step far below float64's) has no staircase, but its float32
    inputs at 80 m are 7.6 um apart: the second family jumps at each float32 value crossed."""
    st = analysis.staircase_families(Quantiser(1e-12), 1.0, 1.25e-4, 5e-7, 600)
    thesis, rounded, _ = st.curves
    assert st.steps[thesis] == 0
    x32 = (80 * (1 + 5e-7 * np.linspace(0, 1, 600))).astype(np.float32)
    assert st.steps[rounded] == int(np.count_nonzero(np.diff(x32))) > 0


def test_table_3_1_pools_the_models_errors_and_counts_the_samples():
    class Net:
        def __init__(self, offset_m, history):
            self.offset, self.spec = offset_m, SimpleNamespace(history=history)

        def predict(self, series):
            return [np.asarray(s) + self.offset for s in series]

    trajs = [_traj(np.zeros((3, 2)), np.full((3, 2), 1e-6)), _traj(np.zeros((2, 2)), np.full((2, 2), 1e-6))]
    thesis = {m: {"sigma_um": 1.0, "description": m} for m in ("LM", "NL1", "NL2")}
    lm = lambda r: r  # noqa: E731  # error 1 um everywhere
    truncated = lambda r: r + np.array([0.0, 2e-6])  # noqa: E731  # errors 1 and -1 um: sigma 1 um
    nl1, nl2 = [Net(1e-6, 80)] * 2, [Net(0.0, 200)] * 2
    table = analysis.table_3_1(trajs, lm, truncated, nl1, nl2, 400.0, thesis)
    assert (table.trajectories, table.samples) == (2, 5) and table.truncated_sigma_um == pytest.approx(1.0)
    assert [r["model"] for r in table.rows] == ["LM", "NL1", "NL2"]
    assert [r["history_ms"] for r in table.rows] == [None, 200.0, 500.0]
    assert [r["mu_um"] for r in table.rows] == pytest.approx([1.0, 0.0, 1.0])
    assert [r["sigma_um"] for r in table.rows] == pytest.approx([0.0, 0.0, 0.0], abs=1e-9)


class _Set:
    def __init__(self, trajs):
        self.trajs = trajs

    def select(self, split):
        return [t for t in self.trajs if t.split == split]


def test_the_held_out_trajectories_within_the_limit_pooled_over_the_logs():
    def traj(split, a):
        t = _traj(np.zeros((1, 2)), np.zeros((1, 2)), a)
        t.split = split
        return t

    a, b, c, d = traj("validation", 1.0), traj("training", 1.0), traj("validation", 5.0), traj("validation", 2.0)
    assert analysis.held_out_within({"gen1": _Set([a, b, c]), "gen2": _Set([d])}, 3.0, 400.0) == [a, d]
    with pytest.raises(ArgumentError, match=r"'max_acceleration_m_s2'.*\['gen1'\].*up to 0.5 m/s\^2"):
        analysis.held_out_within({"gen1": _Set([a, b, c])}, 0.5, 400.0)


def test_the_tables_metrics_logged_values_and_report_context():
    rows = [
        {"model": "LM", "history_ms": None, "sigma_um": 2.0, "thesis_sigma_um": 236.4, "description": "linear"},
        {"model": "NL1", "history_ms": 200.0, "sigma_um": 1.5, "thesis_sigma_um": 16.5, "description": "ANN"},
    ]
    table = analysis.PredictionTable(rows, 3, 900, 4.5)
    assert table.metrics() == {"rows": rows, "lm_truncated_sigma_um": 4.5, "trajectories": 3, "samples": 900}
    logged = table.logged()
    assert logged["sigma_LM_um"] == 2.0 and logged["sigma_NL1_um"] == 1.5
    assert logged["table_3_1/NL1/sigma_um"] == 1.5 and logged["table_3_1/NL1/history_ms"] == 200.0
    assert "table_3_1/LM/history_ms" not in logged and "table_3_1/LM/description" not in logged
    ctx = table.context()
    assert (ctx["trajectories"], ctx["samples"], ctx["sigma_truncated_um"]) == (3, 900, 4.5)
    assert [r["history"] for r in ctx["rows"]] == ["—", "200 ms"]


def test_the_staircases_metrics_and_report_context():
    st = analysis.staircase_families(Quantiser(1e-6), 1.0, 1.25e-4, 5e-7, 50)
    assert st.metrics() == {"staircase_steps": st.steps, "staircase_span_um": st.spans_um}
    ctx = st.context()
    assert (ctx["relative_range"], ctx["points"], ctx["families"]) == (5e-7, 50, st.cells())
    # float32 at the thesis's ramp end, 80 x 1 m: 2^6 * 2^-23 m = 7.63 um apart
    assert ctx["spacing_um"] == st.float32_spacing_um == pytest.approx(2.0**-17 * 1e6)
    assert (ctx["history"], ctx["ramp_end_m"]) == (80, 80.0)  # the template's u = {l, ..., 80 l}, "at 80 m"
