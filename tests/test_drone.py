"""Chapter 4 building blocks: the terrain's volume and slopes, camera-feature localisation (4.4)-(4.7)."""

from __future__ import annotations

import numpy as np
import pytest

from ddtp.drone import Camera, FlightBox, Terrain, cone, estimate_pose, feasible, from_dem, from_file, pose_covariance, q_pos, wall_features
from ddtp.errors import DataError


def test_cone_volume_matches_the_closed_form():
    t, exact = cone(radius_m=3.0, repose_deg=35.0, spacing_m=0.02)
    assert t.volume_m3() == pytest.approx(exact, rel=2e-3)
    coarse, _ = cone(radius_m=3.0, repose_deg=35.0, spacing_m=0.25)
    assert abs(coarse.volume_m3() - exact) > abs(t.volume_m3() - exact)  # the error shrinks with the spacing


def test_slope_sigma_of_a_plane_and_of_the_dem():
    y, x = np.mgrid[0:50, 0:60] * 0.1
    plane = Terrain(0.3 * x + 0.0 * y, 0.1, 0.1)
    # slopes dh/dx = 0.3 everywhere and dh/dy = 0: rms over both = 0.3 / sqrt(2)
    assert plane.slope_sigma() == pytest.approx(0.3 / np.sqrt(2), rel=1e-9)
    dem = from_dem(scale=1e-3)
    assert dem.shape == (344, 403) and dem.heights_m.min() == 0.0
    assert 0.0 < dem.slope_sigma() < 2.0 and dem.volume_m3() > 0
    x0, x1, y0, y1 = dem.extent_m
    assert 25 < x1 - x0 < 40 and 25 < y1 - y0 < 40  # 3 arc-second cells scaled 1e-3: a hall some 30 m across


def test_bad_heightmaps_are_refused(tmp_path):
    h = np.ones((5, 5))
    h[2, 3] = np.nan
    with pytest.raises(DataError, match="non-finite.*row 2, column 3"):
        Terrain(h, 0.1, 0.1)
    with pytest.raises(DataError, match="2-D grid"):
        Terrain(np.ones(5), 0.1, 0.1)
    np.save(tmp_path / "h.npy", np.ones((4, 6)))
    assert from_file(tmp_path / "h.npy", 0.5).volume_m3() == pytest.approx(1.5 * 2.5)
    (tmp_path / "bad.csv").write_text("1,2\n3\n")
    with pytest.raises(DataError, match="bad.csv"):
        from_file(tmp_path / "bad.csv", 0.5)


def hall():
    cam = Camera(width_px=1280, height_px=960, fov_deg=90.0, pixel_sigma=1.0)
    feats = wall_features((0.0, 30.0), (1.0, 9.0), y_wall=30.0, nx=16, nz=5)
    return cam, feats


def test_pose_estimate_recovers_the_pose_and_its_covariance_matches_the_spread():
    cam, feats = hall()
    chi = np.array([12.0, 10.0, 7.0, np.pi / 2, 0.02, -0.01])  # facing the wall (north)
    uv, vis = cam.project(chi, feats)
    assert vis.sum() >= 10
    sigma, n = pose_covariance(cam, chi, feats)
    rng = np.random.default_rng(0)
    est = []
    for _ in range(60):
        noisy = uv[vis] + rng.normal(0, cam.pixel_sigma, size=uv[vis].shape)
        x, _ = estimate_pose(cam, noisy, feats[vis], chi + [0.3, -0.2, 0.1, 0.05, 0.0, 0.0])
        est.append(x)
    est = np.array(est)
    assert np.allclose(est.mean(axis=0), chi, atol=5 * np.sqrt(np.diag(sigma)) / np.sqrt(60) + 1e-9)
    spread = est.std(axis=0)
    assert np.all(np.abs(spread / np.sqrt(np.diag(sigma)) - 1) < 0.35)  # (4.6) predicts the scatter


def test_q_pos_falls_with_distance_and_c_free_needs_features():
    cam, feats = hall()
    near = q_pos(pose_covariance(cam, np.array([15.0, 24.0, 7.0, np.pi / 2, 0, 0]), feats)[0])
    far = q_pos(pose_covariance(cam, np.array([15.0, 4.0, 7.0, np.pi / 2, 0, 0]), feats)[0])
    assert near > far > 0
    box = FlightBox((0.0, 30.0), (0.0, 29.0), (2.0, 9.0))
    facing_away = np.array([15.0, 10.0, 7.0, -np.pi / 2, 0, 0])
    assert pose_covariance(cam, facing_away, feats)[0] is None  # no feature in view
    assert not feasible(cam, facing_away, feats, box, tau=1.0, min_features=4)
    assert feasible(cam, np.array([15.0, 10.0, 7.0, np.pi / 2, 0, 0]), feats, box, tau=0.5 * far, min_features=4)
    assert not feasible(cam, np.array([15.0, 29.5, 7.0, np.pi / 2, 0, 0]), feats, box, tau=0.0, min_features=4)  # outside C
