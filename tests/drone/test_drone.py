"""Chapter 4 building blocks: the terrain's volume and slopes, camera-feature localisation (4.4)-(4.7)."""

from __future__ import annotations

import numpy as np
import pytest

from ddtp.drone import (
    Camera,
    FlightBox,
    Terrain,
    cone,
    estimate_pose,
    feasible,
    from_dem,
    from_file,
    pose_covariance,
    q_pos,
    wall_features,
)
from ddtp.errors import DataError


def test_a_terrain_covers_a_box_only_inside_its_domain():
    t = Terrain(np.zeros((3, 2)), 0.1, 0.075, 1.0, 2.0)  # D = [1, 1.1] x [2, 2.15]
    assert t.covers((1.0, 1.1), (2.0, 2.15)) and t.covers((1.02, 1.05), (2.1, 2.12))
    assert not t.covers((0.9, 1.05), (2.0, 2.1)) and not t.covers((1.0, 1.1), (2.0, 31.0))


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
    assert not feasible(
        cam, np.array([15.0, 29.5, 7.0, np.pi / 2, 0, 0]), feats, box, tau=0.0, min_features=4
    )  # outside C


def test_lidar_hits_lie_on_the_surface_and_a_ridge_casts_a_shadow():
    from ddtp.drone.lidar import beam_directions, cast

    x = np.linspace(-6, 6, 241)
    xx, yy = np.meshgrid(x, x)
    h = np.where(np.abs(yy - 1.0) < 0.2, 3.0, 0.0)  # a 3 m ridge along x at y = 1
    t = Terrain(h, x[1] - x[0], x[1] - x[0], -6.0, -6.0)
    origin = np.array([0.0, 0.0, 4.0])
    alpha = np.linspace(-1.2, 1.2, 200)
    d = cast(t, origin, beam_directions(alpha), 0.5, 12.0, 0.05)
    pts = origin + d[:, None] * beam_directions(alpha)
    ok = np.isfinite(d)
    assert ok.sum() > 150
    assert np.allclose(pts[ok, 2], t.height_at(pts[ok, 0], pts[ok, 1]), atol=0.005)  # on the surface, ridge walls too
    # seen from (y 0, z 4), the ridge's far top edge (the last grid row at 3 m: y 1.15, z 3) hides the floor
    # from y = 1.2 to 1.15 * 4 / 1 = 4.6
    floor_y = pts[ok & (pts[:, 2] < 0.01), 1]
    assert not np.any((floor_y > 1.3) & (floor_y < 4.4))
    assert np.any(floor_y > 4.9) and np.any((floor_y > 0.0) & (floor_y < 0.8))  # visible on both sides of the shadow


def test_hit_covariance_matches_the_scatter_from_pose_angle_and_range_noise():
    from ddtp.drone.lidar import height_variance, hit_covariance, hit_points

    rng = np.random.default_rng(1)
    chi = np.array([1.0, 2.0, 7.0, 0.3, 0.02, -0.01])
    alpha = np.array([0.0, 0.4, -0.7])
    ranges = np.array([7.0, 7.5, 9.0])
    sig_chi = np.diag([0.02, 0.03, 0.01, 0.004, 0.003, 0.002]) ** 2
    sa, sd = 0.003, 0.02
    cov = hit_covariance(chi, alpha, ranges, sig_chi, sa, sd)
    samples = []
    for _ in range(4000):
        c = chi + rng.multivariate_normal(np.zeros(6), sig_chi)
        samples.append(hit_points(c, alpha + rng.normal(0, sa, 3), ranges + rng.normal(0, sd, 3)))
    samples = np.array(samples)  # (4000, 3 beams, 3)
    for b in range(3):
        emp = np.cov(samples[:, b, :].T)
        assert np.allclose(np.sqrt(np.diag(emp)), np.sqrt(np.diag(cov[b])), rtol=0.08)
    assert height_variance(cov, 0.0) == pytest.approx(cov[:, 2, 2])
    assert np.all(height_variance(cov, 0.5) > cov[:, 2, 2])  # horizontal errors on a sloped surface add height error


def test_chunked_fusion_equals_sequential_kalman_updates():
    from ddtp.drone.fusion import HeightGrid

    rng = np.random.default_rng(3)
    x = np.linspace(0, 2, 11)
    pts = np.column_stack([rng.uniform(0, 2, 40), rng.uniform(0, 2, 40), rng.normal(1.0, 0.05, 40)])
    var = rng.uniform(1e-4, 1e-3, 40)
    chunk = HeightGrid(x, x, 0.5, 1.0, lengthscale_m=0.3, sigma_t=0.4)
    chunk.update(pts, var)
    seq = HeightGrid(x, x, 0.5, 1.0, lengthscale_m=0.3, sigma_t=0.4)
    for p, v in zip(pts, var):  # (4.15) one measurement at a time, per grid point in reach
        dist = np.linalg.norm(seq.points - p[:2], axis=1)
        for i in np.nonzero(dist <= seq.radius)[0]:  # every grid point in reach, found by brute force
            s = dist[i]
            k = seq.var[i] / (seq.var[i] + v + seq.sigma_t**2 * np.expm1(s / seq.l))
            seq.mu[i] += k * (p[2] - seq.mu[i])
            seq.var[i] *= 1 - k
    assert np.allclose(chunk.mu, seq.mu) and np.allclose(chunk.var, seq.var)
    assert chunk.var.max() <= 1.0 and chunk.var.min() < 1e-2  # information only reduces the variance


def test_fused_scan_of_a_cone_recovers_its_volume():
    from ddtp.drone.fusion import HeightGrid
    from ddtp.drone.lidar import Lidar, scan

    t, exact = cone(radius_m=3.0, repose_deg=35.0, spacing_m=0.05, margin_m=1.0)
    lidar = Lidar(range_sigma_m=0.01, angle_sigma_rad=0.001)
    x0, x1, y0, y1 = t.extent_m
    grid = HeightGrid(
        np.linspace(x0, x1, 41), np.linspace(y0, y1, 41), 0.0, 2.0, lengthscale_m=0.25, sigma_t=t.slope_sigma()
    )
    rng = np.random.default_rng(0)
    sig = np.diag([1e-3] * 3 + [1e-4] * 3) ** 2
    time = 0.0
    for xline in np.linspace(x0 + 0.5, x1 - 0.5, 9):  # a lawnmower at 7 m, scan plane across x
        for y in np.linspace(y0 + 0.5, y1 - 0.5, 9):
            chi = np.array([xline, y, 7.0, np.pi / 2, 0.0, 0.0])
            ts, alpha = lidar.angles(time, 400)
            time = ts[-1] + 1 / lidar.samples_per_s
            s = scan(t, lidar, chi, chi, sig, alpha, t.slope_sigma(), rng)
            grid.update(s.points_m, s.height_var_m2)
    mu_v, sd_v = grid.volume()
    assert grid.fused > 1000
    assert abs(mu_v - exact) / exact < 0.05, (mu_v, exact)
    assert 0 < sd_v / mu_v < 0.05


def test_reference_segment_keeps_its_bounds_and_the_twin_follows_it():
    from ddtp.drone.flight import FlightSettings, FlightTwin, reference, segment_duration

    st = FlightSettings(v_max_m_s=1.5, a_max_m_s2=1.0)
    a, b = np.array([2.0, 3.0, 7.0]), np.array([5.0, 4.0, 7.0])
    dur = segment_duration(float(np.linalg.norm(b - a)), st.v_max_m_s, st.a_max_m_s2)
    t = np.linspace(0, dur, 4001)
    p, v, acc = reference(a, b, dur, t)
    assert (
        np.allclose(p[0], a) and np.allclose(p[-1], b) and np.allclose(v[[0, -1]], 0) and np.allclose(acc[[0, -1]], 0)
    )
    speed, accel = np.linalg.norm(v, axis=1).max(), np.linalg.norm(acc, axis=1).max()
    assert speed <= st.v_max_m_s + 1e-9 and accel <= st.a_max_m_s2 + 1e-9
    assert max(speed / st.v_max_m_s, accel / st.a_max_m_s2) > 0.999  # the shortest such duration: one bound is active
    cam = Camera(pixel_sigma=0.5)
    yy, zz = np.meshgrid(np.linspace(0, 20, 8), np.linspace(1, 9, 5))
    feats = np.column_stack([np.full(yy.size, 20.0), yy.ravel(), zz.ravel()])
    twin = FlightTwin(cam, feats, np.random.default_rng(0), settings=st)
    twin.reset(a)
    tracks = [twin.fly_segment(b), twin.fly_segment(a)]
    from ddtp.drone.flight import Track

    tr = Track.concat(tracks)
    assert np.abs(tr.chi_true[:, :3] - tr.p_ref).max() < 0.1  # the controller follows r closely
    assert np.linalg.norm(tr.chi_true[-1, :3] - a) < 0.05  # and comes to rest at the waypoint
    err = tr.chi_est[:, :3] - tr.chi_true[:, :3]
    nees = np.einsum("ni,nij,nj->n", err, np.linalg.inv(tr.sigma_x[:, :3, :3]), err)
    assert 1.0 < nees.mean() < 9.0  # the filter's covariance matches its errors (3 for a consistent filter)


def test_local_sparse_gp_equals_the_dense_gp_when_the_cutoff_covers_the_grid():
    from ddtp.drone.gp import SparseGP

    x = np.linspace(0.25, 2.75, 6)
    xx, yy = np.meshgrid(x, x)
    pts = np.column_stack([xx.ravel(), yy.ravel()])
    rng = np.random.default_rng(4)
    mu = 0.3 + rng.normal(0, 0.1, len(pts))
    var = rng.uniform(1e-3, 0.5, len(pts))
    gp = SparseGP(pts, 0.25, lengthscale_m=0.8, nu=1.5, cutoff=10.0, prior_mean_m=0.3, prior_sigma_m=1.0)
    pred = gp.predict(mu, var)
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    k = gp.k(d)
    a = k + np.diag(var)
    mean = 0.3 + k @ np.linalg.solve(a, mu - 0.3)  # (4.13a)
    cov = k - k @ np.linalg.solve(a, k)  # (4.13b)
    assert np.allclose(pred.mean_m, mean, atol=1e-10) and np.allclose(pred.var_m2, np.diag(cov), atol=1e-10)
    assert pred.volume_m3 == pytest.approx(0.25 * mean.sum()) and pred.volume_sd_m3 == pytest.approx(
        0.25 * np.sqrt(np.diag(cov).sum())
    )
    assert gp.volume_sd_full(var) == pytest.approx(0.25 * np.sqrt(cov.sum()), rel=1e-9)
    from sklearn.gaussian_process.kernels import Matern

    r = np.clip(d / 8.0, 0, 1)  # (4.12), scikit-learn's, times the taper
    assert np.allclose(k, Matern(length_scale=0.8, nu=1.5)(pts) * (1 - r) ** 4 * (4 * r + 1))


def test_the_incremental_gp_prediction_equals_a_fresh_one_bit_for_bit():
    from ddtp.drone.fusion import HeightGrid
    from ddtp.drone.gp import SparseGP

    grid = HeightGrid.over((0.0, 12.0, 0.0, 10.0), 0.5, mu0_m=0.3, sigma0_m=1.0, lengthscale_m=1.0, sigma_t=0.2)

    def fresh() -> SparseGP:
        return SparseGP(grid.points, grid.area_m2, 1.0, 1.5, 2.0, prior_mean_m=0.3, prior_sigma_m=1.0)

    gp = fresh()
    gp.predict(grid.mu, grid.var)
    rng = np.random.default_rng(5)
    for corner in (1.0, 8.0):  # two updates in different corners: the second leaves most points as they were
        pts = np.column_stack(
            [rng.uniform(corner, corner + 2, 300), rng.uniform(1, 3, 300), rng.normal(0.8, 0.05, 300)]
        )
        grid.update(pts, np.full(300, 1e-3))
        inc, new = gp.predict(grid.mu, grid.var), fresh().predict(grid.mu, grid.var)
        assert np.array_equal(inc.mean_m, new.mean_m) and np.array_equal(inc.var_m2, new.var_m2)
        assert inc.volume_m3 == new.volume_m3 and inc.volume_sd_m3 == new.volume_sd_m3
    assert inc.var_m2.min() < 0.01 and inc.var_m2.max() > 0.2  # seen and unseen points both: a partial update


def test_the_height_grid_must_be_regular():
    from ddtp.drone.fusion import HeightGrid
    from ddtp.errors import ArgumentError

    with pytest.raises(ArgumentError, match="evenly spaced"):
        HeightGrid(np.array([0.0, 0.5, 1.5]), np.linspace(0, 1, 3), 0.3, 1.0, lengthscale_m=1.0, sigma_t=0.2)


def test_the_tapered_kernel_is_a_covariance_where_the_cut_off_one_is_not():
    from scipy.spatial.distance import cdist
    from sklearn.gaussian_process.kernels import Matern

    from ddtp.drone.gp import SparseGP

    x = np.arange(0.25, 15.0, 0.5)
    xx, yy = np.meshgrid(x, x)
    pts = np.column_stack([xx.ravel(), yy.ravel()])
    d = cdist(pts, pts)
    cut = np.where(d <= 2.0, Matern(length_scale=1.0, nu=1.5)(pts), 0.0)  # set to zero beyond gamma l = 2 m
    assert np.linalg.eigvalsh(cut).min() < -1e-3
    gp = SparseGP(pts, 0.25, lengthscale_m=1.0, nu=1.5, cutoff=2.0, prior_mean_m=0.0, prior_sigma_m=1.0)
    assert np.linalg.eigvalsh(gp.K.toarray()).min() > 0
    assert gp.K.nnz == np.count_nonzero(d < 2.0)  # zero beyond gamma l all the same


def test_gp_interpolates_an_unseen_cell_from_its_neighbours():
    from ddtp.drone.gp import SparseGP

    x = np.arange(0.25, 5.0, 0.5)
    xx, yy = np.meshgrid(x, x)
    pts = np.column_stack([xx.ravel(), yy.ravel()])
    h = 0.5 + 0.1 * pts[:, 0]
    var = np.full(len(pts), 1e-4)
    hole = np.argmin(np.linalg.norm(pts - [2.25, 2.25], axis=1))
    mu = h.copy()
    mu[hole], var[hole] = 0.3, 1.0  # never measured: the prior
    pred = SparseGP(pts, 0.25, 1.0, 1.5, 2.0, prior_mean_m=0.3, prior_sigma_m=1.0).predict(mu, var)
    # the neighbours pull the prediction more than halfway from the prior to the truth, and the variance down
    assert abs(pred.mean_m[hole] - h[hole]) < 0.5 * abs(mu[hole] - h[hole])
    assert pred.var_m2[hole] < 0.5 * var[hole]


def _free(q: float = 50.0, no_fly=()):
    from ddtp.drone.planning import FreeSpace

    xs, ys = np.arange(0, 20.01, 1.0), np.arange(0, 20.01, 1.0)
    sig = np.broadcast_to(np.diag([1e-4] * 3 + [1e-6] * 3), (len(ys), len(xs), 6, 6)).copy()
    return FreeSpace(
        xs, ys, np.full((len(ys), len(xs)), q), sig, 10.0, FlightBox((1, 19), (1, 19), (5, 9)), list(no_fly), 7.0, 0.0
    )


def test_square_wave_resamples_its_legs_and_checks_c_free():
    from ddtp.drone.planning import SquareWave
    from ddtp.errors import ArgumentError

    sw = SquareWave((2.0, 18.0, 2.0, 18.0), legs=3, steps=16)
    assert sw.length_m == pytest.approx(3 * 16 + 16)
    steps = np.linalg.norm(np.diff(sw.waypoints, axis=0), axis=1)
    assert sw.step_m == pytest.approx(4.0) and np.allclose(steps, 4.0)  # the corners fall on multiples of R here
    assert np.allclose(sw.waypoints[[0, -1]], [[2, 2], [18, 18]])
    sw.check(_free())
    with pytest.raises(ArgumentError, match="'rect'.*leaves C_free"):
        sw.check(_free(no_fly=[(8.0, 12.0, 8.0, 12.0)]))


def test_greedy_goes_where_the_map_is_unknown_and_receding_horizon_looks_ahead():
    from ddtp.drone.fusion import HeightGrid
    from ddtp.drone.lidar import Lidar
    from ddtp.drone.planning import Greedy, RecedingHorizon, ScanPredictor
    from ddtp.errors import PlanningError

    grid = HeightGrid.over((0.0, 20.0, 0.0, 20.0), 1.0, mu0_m=0.3, sigma0_m=1.0, lengthscale_m=1.0, sigma_t=0.2)
    known = grid.points[:, 0] < 10.0
    grid.var[known] = 1e-4  # the west half is mapped
    free = _free()
    pred = ScanPredictor(grid, Lidar(d_max_m=9.0), free, 0.3, 0.2, segment_s=4.0)
    here = np.array([10.0, 10.0])
    nxt = Greedy(pred, 3.0, 8).next(0, here, 1.0 / grid.var)
    assert nxt[0] > here[0] + 2.0  # east, into the unknown, along x: the scan plane (y-z) sweeps a swath across y
    info = pred.info(here, here + [3.0, 0.0])
    assert info.sum() > 0 and np.all(info >= 0)
    rh1 = RecedingHorizon(pred, 3.0, 8, horizon=1, beam=4)
    rh1.steps = 10
    assert np.allclose(rh1.next(0, here, 1.0 / grid.var), nxt)  # horizon 1 is the greedy choice
    rh3 = RecedingHorizon(pred, 3.0, 8, horizon=3, beam=3)
    rh3.steps = 10
    assert free.segment_free(here, rh3.next(0, here, 1.0 / grid.var))
    nowhere = ScanPredictor(grid, Lidar(d_max_m=9.0), _free(q=5.0), 0.3, 0.2, 4.0)  # q_pos below tau everywhere
    with pytest.raises(PlanningError, match="no waypoint within R"):
        Greedy(nowhere, 3.0, 8).next(0, here, 1.0 / grid.var)


def test_a_short_mission_over_a_cone_and_its_bad_inputs():
    from ddtp.drone.flight import FlightSettings, FlightTwin
    from ddtp.drone.fusion import HeightGrid
    from ddtp.drone.gp import SparseGP
    from ddtp.drone.lidar import Lidar
    from ddtp.drone.mission import fly
    from ddtp.drone.planning import SquareWave
    from ddtp.errors import ArgumentError

    t, exact = cone(radius_m=6.0, repose_deg=20.0, spacing_m=0.1, margin_m=4.0)
    x0, x1, y0, y1 = t.extent_m
    t = Terrain(t.heights_m, t.dx_m, t.dy_m, 0.0, 0.0)  # the hall's corner at the origin
    free = _free()
    yy, zz = np.meshgrid(np.linspace(0, 20, 8), np.linspace(1, 9, 5))
    feats = np.column_stack([np.full(yy.size, 25.0), yy.ravel(), zz.ravel()])
    grid = HeightGrid.over(t.extent_m, 0.5, mu0_m=0.5, sigma0_m=1.0, lengthscale_m=1.0, sigma_t=t.slope_sigma())
    gp = SparseGP(grid.points, grid.area_m2, 1.0, 1.5, 2.0, 0.5, 1.0)
    sw = SquareWave((2.0, 18.0, 3.0, 17.0), legs=3, steps=12)
    lidar = Lidar(samples_per_s=2000.0)
    twin = FlightTwin(
        Camera(pixel_sigma=0.5), feats, np.random.default_rng(1), settings=FlightSettings(v_max_m_s=2.0, a_max_m_s2=1.5)
    )
    res = fly(
        sw,
        twin,
        lidar,
        t,
        grid,
        gp,
        free,
        sw.start,
        12,
        t.slope_sigma(),
        np.random.default_rng(2),
        snapshot_steps=(6, 12),
    )
    assert len(res.volume_m3) == 13 and sorted(res.snapshots) == [6, 12] and res.samples[-1] > 20_000
    assert abs(res.volume_m3[-1] - exact) / exact < 0.05  # the cone's closed-form volume
    assert res.volume_sd_m3[-1] < res.volume_sd_m3[0] / 10  # the flight took the prior's uncertainty away
    assert np.allclose(res.waypoints, sw.waypoints)
    with pytest.raises(ArgumentError, match="'steps'.*at least one step"):
        fly(sw, twin, lidar, t, grid, gp, free, sw.start, 0, t.slope_sigma(), np.random.default_rng(2))
    with pytest.raises(ArgumentError, match="'start_xy'.*outside C_free"):
        fly(sw, twin, lidar, t, grid, gp, free, np.array([0.5, 0.5]), 3, t.slope_sigma(), np.random.default_rng(2))


def test_volume_sigma_matches_the_scatter_on_a_flat_floor_with_white_noise():
    """Where (4.15)'s assumptions hold (a flat surface: no terrain between a return and a grid point,
    independent range noise), (4.14c) predicts the volume error's scatter over repetitions."""
    from ddtp.drone.fusion import HeightGrid
    from ddtp.drone.gp import SparseGP

    rng = np.random.default_rng(0)
    z, gp = [], None
    for _ in range(20):
        g = HeightGrid.over((0, 10, 0, 10), 0.5, mu0_m=0.3, sigma0_m=1.0, lengthscale_m=1.0, sigma_t=0.2)
        n = 20_000
        pts = np.column_stack([rng.uniform(0, 10, n), rng.uniform(0, 10, n), 0.5 + rng.normal(0, 0.05, n)])
        g.update(pts, np.full(n, 0.05**2))
        gp = gp or SparseGP(g.points, g.area_m2, 1.0, 1.5, 2.0, 0.3, 1.0)
        pred = gp.predict(g.mu, g.var)
        z.append((pred.volume_m3 - 50.0) / pred.volume_sd_m3)
    assert abs(np.mean(z)) < 0.6 and 0.7 < np.std(z) < 1.8, (np.mean(z), np.std(z))


def test_c_free_between_lattice_nodes_takes_the_worst_node():
    free = _free()
    free.q[5, 5] = 1.0  # one node below tau = 10
    assert not free.free(np.array([5.5, 5.5]))[0] and not free.free(np.array([4.5, 4.5]))[0]
    assert free.free(np.array([6.5, 6.5]))[0] and free.free(np.array([3.5, 5.0]))[0]


def test_sand_piles_are_cones_and_ridges_at_the_angle_of_repose():
    from ddtp.drone.terrain import Pile, sand_piles
    from ddtp.errors import ArgumentError

    phi, h = 34.0, 3.0
    r = h / np.tan(np.radians(phi))
    cone = sand_piles([Pile((10.0, 10.0), (10.0, 10.0), h)], (0.0, 20.0, 0.0, 20.0), 0.05, phi)
    assert cone.volume_m3() == pytest.approx(np.pi * r**2 * h / 3, rel=2e-3)
    ridge = sand_piles([Pile((5.0, 10.0), (15.0, 10.0), h)], (0.0, 20.0, 0.0, 20.0), 0.05, phi)
    assert ridge.volume_m3() == pytest.approx(h * r * 10.0 + np.pi * r**2 * h / 3, rel=2e-3)  # prism + two half cones
    assert np.percentile(np.abs(ridge.slopes()), 99.9) <= np.tan(np.radians(phi)) * 1.01  # no slope above repose
    # two piles that meet merge on their envelope: less than both apart; a cap flattens the top
    both = sand_piles(
        [Pile((8.0, 10.0), (8.0, 10.0), h), Pile((12.0, 10.0), (12.0, 10.0), 4.0, cap_m=3.5)],
        (0.0, 20.0, 0.0, 20.0),
        0.05,
        phi,
    )
    alone = np.pi * r**2 * h / 3 + np.pi * (4.0 / np.tan(np.radians(phi))) ** 2 * 4.0 / 3
    assert both.volume_m3() < alone and both.heights_m.max() == pytest.approx(3.5)
    rough = sand_piles(
        [Pile((10.0, 10.0), (10.0, 10.0), h)],
        (0.0, 20.0, 0.0, 20.0),
        0.05,
        phi,
        roughness_m=0.03,
        roughness_scale_m=0.1,
    )
    on = cone.heights_m > 0.5  # the pile above its toe, where the roughness is in full
    assert rough.heights_m[0, 0] == 0.0 and np.std((rough.heights_m - cone.heights_m)[on]) == pytest.approx(
        0.03, rel=0.1
    )
    with pytest.raises(ArgumentError, match="angle of repose"):
        sand_piles([Pile((1.0, 1.0), (1.0, 1.0), 1.0)], (0.0, 5.0, 0.0, 5.0), 0.1, 90.0)
    with pytest.raises(ArgumentError, match="cap"):
        sand_piles([Pile((1.0, 1.0), (1.0, 1.0), 1.0, cap_m=2.0)], (0.0, 5.0, 0.0, 5.0), 0.1, 30.0)


def test_random_piles_keep_their_ranges_and_differ_from_hall_to_hall():
    from ddtp.drone.terrain import RandomPiles, SandHall, random_piles

    s = RandomPiles(count=(2, 4), height_m=(1.0, 3.0), ridge_fraction=0.5, cap_fraction=0.5, margin_m=3.0)
    rng = np.random.default_rng(0)
    layouts = [random_piles(s, (0.0, 30.0, 0.0, 32.0), rng) for _ in range(40)]
    piles = [p for ps in layouts for p in ps]
    assert all(2 <= len(ps) <= 4 for ps in layouts) and {len(ps) for ps in layouts} == {2, 3, 4}
    assert all(1.0 <= p.height_m <= 3.0 for p in piles)
    ends = np.array([p.start + p.end for p in piles])
    assert ends[:, [0, 2]].min() >= 3.0 and ends[:, [0, 2]].max() <= 27.0 and ends[:, [1, 3]].max() <= 29.0
    ridges = [p for p in piles if p.start != p.end]
    capped = [p for p in piles if p.cap_m is not None]
    assert 0.3 < len(ridges) / len(piles) < 0.7 and 0.3 < len(capped) / len(piles) < 0.7
    assert all(0.6 * p.height_m <= p.cap_m <= 0.95 * p.height_m for p in capped)
    vols = {round(SandHall(spacing_m=0.25, piles=ps, roughness_m=0.0).terrain().volume_m3(), 3) for ps in layouts[:5]}
    assert len(vols) == 5  # five halls, five volumes
    again = random_piles(s, (0.0, 30.0, 0.0, 32.0), np.random.default_rng(0))
    assert again == layouts[0]  # the generator fixes the layout
