"""ddtp.drone.mission's checks and scores of a flight: true cell means, the error against V, coverage."""

from __future__ import annotations

import numpy as np
import pytest

from ddtp.drone.fusion import MapSettings
from ddtp.drone.mission import MissionResult, cell_means, check_against_truth, score, summarise
from ddtp.drone.terrain import Terrain


def _plane() -> Terrain:
    x, y = np.arange(0.0, 10.01, 0.1), np.arange(0.0, 8.01, 0.1)
    xx, yy = np.meshgrid(x, y)
    return Terrain(0.5 + 0.1 * xx - 0.05 * yy, 0.1, 0.1, 0.0, 0.0)


def _result(volumes, sds, sd_full=1.0, final=None) -> MissionResult:
    n = len(volumes)
    return MissionResult(
        "test",
        np.zeros((n, 2)),
        np.zeros((1, 2)),
        np.asarray(volumes, float),
        np.asarray(sds, float),
        np.arange(n, dtype=float) * 100,
        final_mean_m=final,
        volume_sd_full_m3=sd_full,
    )


def test_cell_means_of_a_plane_are_the_plane_at_the_cell_centres():
    terrain = _plane()
    grid = MapSettings(spacing_m=1.0).grid(terrain.extent_m, 0.01)
    truth = 0.5 + 0.1 * grid.points[:, 0] - 0.05 * grid.points[:, 1]
    np.testing.assert_allclose(cell_means(terrain, grid), truth, atol=1e-12)
    # a map equal to the truth has no error; the prior (nothing fused) has seen no cell
    res = _result([1.0], [1.0], final=truth.reshape(grid.shape))
    check_against_truth(res, terrain, grid, prior_sigma_m=1.0)
    assert res.checks["cell_rms_error_m"] == pytest.approx(0.0, abs=1e-12) and res.checks["cells_seen"] == 0.0


def test_score_and_summary_against_the_true_volume():
    a = score(_result([90.0, 101.0], [5.0, 0.4], sd_full=0.8), true_volume_m3=100.0)
    assert a["rel_error_pct"] == pytest.approx(1.0) and a["sigma_over_mu_pct"] == pytest.approx(100 * 0.4 / 101)
    assert not a["within_2sigma"] and a["within_2sigma_full"]  # 1 m^3 off: outside 2 x 0.4, inside 2 x 0.8
    b = score(_result([99.0], [1.0]), true_volume_m3=100.0)
    s = summarise([a, b])
    assert s["rel_error_pct_mean"] == pytest.approx(0.0) and s["abs_rel_error_pct_max"] == pytest.approx(1.0)
    assert s["coverage_2sigma"] == 0.5 and s["coverage_2sigma_full"] == 1.0


def test_compare_gives_the_standard_error_of_the_difference_paired_or_not():
    from ddtp.drone.mission import compare
    from ddtp.errors import ArgumentError

    rng = np.random.default_rng(0)
    terrain = rng.normal(0.0, 1.0, 400)  # what each terrain adds to both planners' score
    a = [{"e": t + 0.1 + rng.normal(0.0, 0.05)} for t in terrain]
    b = [{"e": t + rng.normal(0.0, 0.05)} for t in terrain]
    ma, mb, se = compare(a, b, "e")
    _, _, se_p = compare(a, b, "e", paired=True)
    assert ma - mb == pytest.approx(0.1, abs=0.02)
    assert se == pytest.approx(np.sqrt(2 / 400), rel=0.15)  # the terrains' scatter, in quadrature
    assert se_p == pytest.approx(np.sqrt(2 * 0.05**2 / 400), rel=0.15)  # only the flights' own noise
    assert ma - mb > 3 * se_p and ma - mb < 3 * se  # the paired test sees the 0.1, the unpaired does not
    with pytest.raises(ArgumentError, match="paired"):
        compare(a, b[:-1], "e", paired=True)
    assert compare(a[:1], b, "e")[2] == float("inf")
