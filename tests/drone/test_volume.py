"""The calibrated volume estimate (ddtp.drone.volume): its per-cell planes and its pose-error variance."""

from __future__ import annotations

import numpy as np
import pytest

from ddtp.drone.flight import FlightSettings, FlightTwin, Track
from ddtp.drone.localisation import Camera
from ddtp.drone.volume import ReturnBins, pose_error_variance


def test_cell_planes_recover_a_plane_where_the_bin_mean_is_biased():
    x = np.arange(0.25, 5.0, 0.5)
    bins = ReturnBins(x, x)
    rng = np.random.default_rng(0)
    # returns crowded on one side of every cell: the plain mean of their heights leans that way
    pts = np.column_stack([rng.uniform(0, 5, 4000) ** 0.5 * 5**0.5, rng.uniform(0, 5, 4000), np.zeros(4000)])
    pts[:, 2] = 0.4 + 0.2 * pts[:, 0] - 0.1 * pts[:, 1]
    bins.add(pts, np.full(len(pts), 1e-6), np.zeros(len(pts), np.intp), np.zeros((len(pts), 3)))
    seen, y, r = bins.cell_heights(slope_sigma=0.3)
    xx, yy = np.meshgrid(x, x)
    truth = (0.4 + 0.2 * xx - 0.1 * yy).ravel()[seen]  # a plane's cell mean: its value at the centre
    n = bins.count[seen]
    crowded = (bins.sums[seen, 6] / n - truth)[n >= 5]
    assert np.abs(crowded).max() > 1e-3  # the plain mean errs ...
    np.testing.assert_allclose(y[n >= 5], truth[n >= 5], atol=1e-4)  # ... the plane does not
    assert np.all(r > 0) and np.all(r[n >= 5] < 1e-5)  # noise 1e-6 per return, over >= 5 returns and 3 unknowns


@pytest.fixture(scope="module")
def errors():
    """Estimation errors of 160 short flights of the twin (3 s at 100 Hz) and their logged filters."""
    feats = np.column_stack([np.full(40, 12.0), np.tile(np.linspace(-4, 4, 8), 5), np.repeat(np.linspace(1, 6, 5), 8)])
    settings = FlightSettings()
    out = []
    for seed in range(160):
        twin = FlightTwin(Camera(), feats, np.random.default_rng(seed), settings=settings)
        twin.reset(np.array([0.0, 0.0, 4.0]))
        tr = Track.concat([twin.fly_segment(np.array([1.5, 0.5, 4.0])), twin.fly_segment(np.array([0.5, -0.5, 4.0]))])
        out.append(tr)
    return settings, out


def test_pose_error_variance_matches_the_twins_errors(errors):
    settings, tracks = errors
    steps = len(tracks[0].t_s)
    rng = np.random.default_rng(1)
    beta = np.zeros((steps, 9))
    beta[:, 2] = rng.uniform(0, 1, steps)  # weights on the height error over the flight ...
    beta[:, 6:] = rng.normal(0, 3, (steps, 3))  # ... and on the attitude errors (m of height per rad)
    u = []
    for tr in tracks:
        e = tr.chi_est - tr.chi_true
        u.append(np.sum(beta[:, 2] * e[:, 2]) + np.sum(beta[:, 6:] * e[:, 3:]))
    predicted = np.mean([pose_error_variance(tr, beta, settings) for tr in tracks])
    assert np.var(u) == pytest.approx(predicted, rel=0.3)  # 160 samples: the variance's own scatter is 11 %
    # the errors are correlated in time: the sum's variance is far above the white-noise one
    white = np.mean([np.sum(beta[:, 2] ** 2 * tr.sigma_x[:, 2, 2]) for tr in tracks])
    assert predicted > 5 * white


def test_pose_error_variance_refuses_a_beta_of_the_wrong_length(errors):
    settings, tracks = errors
    with pytest.raises(Exception, match="one row per control step"):
        pose_error_variance(tracks[0], np.zeros((3, 9)), settings)


def test_calibrated_volume_of_a_plane_with_an_unseen_strip(errors, monkeypatch):
    import ddtp.drone.volume as volume

    settings, tracks = errors
    track = tracks[0]
    x = np.arange(0.25, 6.0, 0.5)
    bins = ReturnBins(x, x)
    rng = np.random.default_rng(2)
    pts = np.column_stack([rng.uniform(0, 6, 6000), rng.uniform(0, 6, 6000), np.zeros(6000)])
    pts = pts[pts[:, 0] < 4.5]  # the cells beyond x = 4.5 m stay unseen
    pts[:, 2] = 0.4 + 0.05 * pts[:, 0] + 0.03 * pts[:, 1] + rng.normal(0, 0.01, len(pts))
    steps = rng.integers(0, len(track.t_s), len(pts))
    bins.add(pts, np.full(len(pts), 1e-4), steps, np.zeros((len(pts), 3)))
    args = (bins, track, settings, 1.5, 0.3, volume.VolumeSettings(fit_cells=100))
    est = volume.calibrated_volume(*args)
    true_v = 36.0 * (0.4 + 0.05 * 3.0 + 0.03 * 3.0)  # the plane's mean height over [0, 6]^2 times the area
    assert est.cells_observed == 9 * 12 and abs(est.volume_m3 - true_v) < 3 * est.volume_sd_m3
    assert est.gp_sd_m3 > 0 and est.pose_sd_m3 > 0
    monkeypatch.setattr(volume, "_BLOCK", 7)  # the unseen cells' kernels in blocks of 7: the same estimate
    small = volume.calibrated_volume(*args)
    assert small.volume_m3 == pytest.approx(est.volume_m3, rel=1e-12)
    assert small.volume_sd_m3 == pytest.approx(est.volume_sd_m3, rel=1e-9)


def test_a_ray_sets_the_ceiling_of_the_cells_it_passes_over_but_not_of_its_own():
    x = np.arange(0.25, 10.0, 0.5)  # cells 0.5 m wide
    bins = ReturnBins(x, x)
    origin, hit = np.array([[0.25, 5.25, 10.0]]), np.array([[9.75, 5.25, 0.5]])
    bins.add(hit, np.full(1, 1e-4), np.zeros(1, np.intp), np.zeros((1, 3)), origin)
    ceiling = bins.ceiling.reshape(len(x), len(x))
    row = ceiling[10]  # y = 5.25
    assert np.isinf(row[-1]) and np.isinf(ceiling[0]).all()  # the hit's own cell, and the rows it never crossed
    # over the cell centred at x = 5.25 the ray is at 10 - 9.5 (5.0 / 9.5) = 5.0 m, within a half-cell sample
    assert row[10] == pytest.approx(10.0 - 9.5 * (5.0 / 9.5), abs=9.5 * 0.5 / 9.5)
    assert np.all(np.diff(row[np.isfinite(row)]) < 0)  # the ray descends towards its hit


def test_a_shadow_pulls_a_cell_above_its_ceiling_down_and_leaves_one_far_below_alone():
    from ddtp.drone.volume import _shadow_bounds

    mean = np.array([0.0, 1.0, 1.0, 1.0])
    unseen = np.array([1, 2, 3])
    post_var = np.full(3, 0.04)  # s = 0.2 m
    ceiling = np.array([0.5, 3.0, np.inf])  # 2.5 s below the mean, 10 s above it, no ray
    d = _shadow_bounds(mean, unseen, post_var, ceiling, 0.01**2)
    assert mean[1] < 0.5 and d[0] < 0.5  # pulled under its ceiling, and far surer of it
    assert mean[2] == pytest.approx(1.0, abs=1e-9) and d[1] == pytest.approx(1.0, abs=1e-6)
    assert mean[3] == 1.0 and d[2] == 1.0 and mean[0] == 0.0
    # the moments against a Monte Carlo of the truncated normal (sigma_r -> 0: a hard bound)
    f = np.random.default_rng(0).normal(1.0, 0.2, 2_000_000)
    f = f[f < 0.9]
    m2 = np.array([0.0, 1.0])
    dd = _shadow_bounds(m2, np.array([1]), np.array([0.04]), np.array([0.9]), 1e-12)
    assert m2[1] == pytest.approx(f.mean(), abs=1e-3) and dd[0] == pytest.approx(f.std() / 0.2, abs=1e-3)
