"""ddtp.optim.retrain: the next generation's inputs from the two-stage results."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from ddtp.errors import ArgumentError
from ddtp.geometry.contour import Contour
from ddtp.optim.retrain import retraining_inputs

LINE = Contour(np.array([[0.1, 0.1], [0.102, 0.1]]), closed=False, name="line")


def result(offset_m):
    r = np.column_stack([np.linspace(0.1, 0.102, 9), np.full(9, 0.1)])
    return SimpleNamespace(
        r_m=np.vstack([r, r[-1:]]),
        r_stage1_m=r + 1e-6,
        settle=2,
        wall_s=3.0,
        stage2=SimpleNamespace(gamma_m=r + [0.0, offset_m]),
        summary=lambda: {"success": True, "duration_s": 1.0},
    )


def test_each_case_gives_its_optimised_input_and_optionally_stage1s():
    meta = {"generation": 2, "seed": 7, "rate_hz": 400.0}
    cases = [("line", 1.0), ("line", 3.0)]
    trajs, summaries = retraining_inputs(cases, [result(2e-6), result(4e-6)], {"line": LINE}, True, meta)
    assert [t.meta["source"] for t in trajs] == ["optimised_optimised", "optimised_stage1"] * 2
    assert [t.meta["a_max_m_s2"] for t in trajs] == [1.0, 1.0, 3.0, 3.0]
    assert all(t.meta["generation"] == 2 and t.meta["seed"] == 7 and np.isnan(t.meta["speed_m_s"]) for t in trajs)
    assert len(trajs[1].r) == 9 + 2 and np.array_equal(trajs[1].r[-1], trajs[1].r[-3])  # stage 1's, held
    assert summaries[1]["predicted_um"]["L2_um"] == pytest.approx(4.0) and summaries[0]["wall_s"] == 3.0
    only, _ = retraining_inputs(cases[:1], [result(0.0)], {"line": LINE}, False, meta)
    assert [t.meta["source"] for t in only] == ["optimised_optimised"]
    with pytest.raises(ArgumentError):
        retraining_inputs(cases[:1], [SimpleNamespace(stage2=None)], {"line": LINE}, False, meta)
