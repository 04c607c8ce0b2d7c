"""The independent survey (ddtp.drone.survey): its error model and Fig. 4.12's comparison."""

from __future__ import annotations

import numpy as np
import pytest

from ddtp.drone.survey import (
    SurveySettings,
    cell_centres,
    gridded,
    height_differences,
    survey,
    survey_differences,
    survey_surfaces,
)
from ddtp.drone.terrain import Terrain
from ddtp.errors import ArgumentError


def plane(a: float = 1.0, b: float = 0.1, c: float = -0.05) -> Terrain:
    x, y = np.linspace(0, 20, 201), np.linspace(0, 16, 161)
    xx, yy = np.meshgrid(x, y)
    return Terrain(a + b * xx + c * yy, 0.1, 0.1)


def test_points_are_dense_noisy_by_their_sigma_and_repeatable():
    t = Terrain(np.full((161, 201), 2.0), 0.1, 0.1)
    s = SurveySettings(spacing_m=0.25, height_sigma_m=0.04, scale_sigma=0.0, seed=3)
    pts, eps = survey(t, s)
    assert eps == 0.0 and len(pts) == 80 * 64  # one point per 0.25 m cell of a 20 x 16 m floor
    assert pts[:, 0].min() >= 0 and pts[:, 0].max() <= 20 and pts[:, 1].min() >= 0 and pts[:, 1].max() <= 16
    assert np.mean(pts[:, 2]) == pytest.approx(2.0, abs=3 * 0.04 / np.sqrt(len(pts)))
    assert np.std(pts[:, 2]) == pytest.approx(0.04, rel=0.05)
    np.testing.assert_array_equal(survey(t, s)[0], pts)  # the seed fixes the draw
    assert not np.array_equal(survey(t, SurveySettings(spacing_m=0.25, height_sigma_m=0.04, seed=4))[0], pts)
    assert not np.array_equal(survey(t, s, stream=1)[0], pts)  # another scene's survey: another draw


def test_the_scale_error_scales_the_whole_cloud_about_the_floor_centre():
    a, b, c = 1.0, 0.1, -0.05
    s = SurveySettings(spacing_m=0.5, height_sigma_m=0.0, scale_sigma=0.05, seed=1)
    pts, eps = survey(plane(a, b, c), s)
    assert abs(eps) > 1e-3
    xc, yc = 10.0, 8.0
    u, v = xc + (pts[:, 0] - xc) / (1 + eps), yc + (pts[:, 1] - yc) / (1 + eps)  # back to the true positions
    np.testing.assert_allclose(pts[:, 2], (1 + eps) * (a + b * u + c * v), atol=1e-9)


def test_height_differences_recover_an_offset_in_the_band_only():
    t = plane()
    pts, _ = survey(t, SurveySettings(spacing_m=0.2, height_sigma_m=0.02, scale_sigma=0.0))
    gx, gy = np.arange(0.5, 20, 1.0), np.arange(0.5, 16, 1.0)
    xx, yy = np.meshgrid(gx, gy)
    surface = 1.0 + 0.1 * xx - 0.05 * yy + 0.3  # a plane's bilinear interpolation is exact: only the offset is left
    d = height_differences(gx, gy, surface, pts, (4.0, 12.0))
    band = (pts[:, 1] >= 4) & (pts[:, 1] <= 12) & (pts[:, 0] >= 0.5) & (pts[:, 0] <= 19.5)
    assert len(d) == int(band.sum()) < len(pts)
    assert np.median(d) == pytest.approx(0.3, abs=0.005) and np.std(d) == pytest.approx(0.02, rel=0.1)
    with pytest.raises(ArgumentError, match="surface"):
        height_differences(gx, gy, surface.T, pts, (4.0, 12.0))


def test_gridded_means_each_cell_and_leaves_empty_cells_nan():
    pts = np.array([[0.5, 0.5, 1.0], [0.6, 0.4, 3.0], [1.5, 0.5, 5.0]])
    g = gridded(pts, np.array([0.0, 1.0, 2.0]), np.array([0.0, 1.0, 2.0]))
    assert g[0, 0] == 2.0 and g[0, 1] == 5.0 and np.isnan(g[1]).all()


def test_a_spacing_wider_than_the_domain_is_refused():
    with pytest.raises(ArgumentError, match="spacing_m"):
        survey(plane(), SurveySettings(spacing_m=50.0))


def test_a_maps_cells_and_the_survey_against_a_map_of_the_truth():
    ex, ey, gx, gy = cell_centres((0.0, 20.0, 0.0, 16.0), (8, 10))  # (ny, nx) cells of 2 m
    np.testing.assert_allclose(ex, np.arange(0.0, 20.1, 2.0))
    np.testing.assert_allclose(gy, np.arange(1.0, 16, 2.0))
    assert len(gx) == 10 and len(ey) == 9
    t = plane()
    pts, _ = survey(t, SurveySettings(spacing_m=0.2, height_sigma_m=0.0, scale_sigma=0.0))
    xx, yy = np.meshgrid(gx, gy)
    exact = 1.0 + 0.1 * xx - 0.05 * yy  # the plane at the cells' centres: no difference left but the offset
    d = survey_differences(t.extent_m, {"a": exact, "b": exact - 0.2}, pts, (4.0, 12.0))
    np.testing.assert_allclose(d["a"], 0.0, atol=1e-9)
    np.testing.assert_allclose(d["b"], -0.2, atol=1e-9)
    ex, ey, surveyed, truth = survey_surfaces(t, (8, 10), pts)
    assert surveyed.shape == truth.shape == (8, 10)
    # a plane's nodes in a cell (edges [a, b): their mean half a node spacing off its centre) average to the
    # plane there; the last row and column also hold the far edge's nodes
    np.testing.assert_allclose(truth[:-1, :-1], (exact - 0.1 * 0.05 + 0.05 * 0.05)[:-1, :-1], atol=1e-9)
    np.testing.assert_allclose(truth, exact, atol=0.01)
    np.testing.assert_allclose(surveyed, exact, atol=0.01)  # the survey's points, jittered within their cells
