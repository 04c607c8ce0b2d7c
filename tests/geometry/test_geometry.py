"""Contours, exact point-to-curve distance, deviation norms (2.2), (2.11), the test cases."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import ROOT
from ddtp.geometry.build import build_geometries, kinematic_times
from ddtp.geometry.contour import Contour, deviation_norms, point_segment_distance
from ddtp.geometry.kinematics import _turning, smooth_path, time_optimal_profile
from ddtp.geometry.shapes import circle


def test_point_segment_distance_is_exact_not_nearest_vertex():
    a, b = np.array([[0.0, 0.0]]), np.array([[1.0, 0.0]])
    d, idx, t = point_segment_distance(np.array([[0.5, 0.3], [2.0, 0.0], [-1.0, 1.0]]), a, b)
    np.testing.assert_allclose(d, [0.3, 1.0, np.sqrt(2.0)])
    np.testing.assert_allclose(t, [0.5, 1.0, 0.0])


def test_distance_matches_brute_force_on_random_polyline():
    rng = np.random.default_rng(0)
    verts = rng.uniform(0, 1, (30, 2))
    c = Contour(verts, closed=True)
    pts = rng.uniform(-0.2, 1.2, (200, 2))
    a, b = verts, np.roll(verts, -1, axis=0)
    ab = b - a
    t = np.clip(np.einsum("mkj,kj->mk", pts[:, None] - a[None], ab) / (ab**2).sum(1), 0, 1)
    proj = a[None] + t[..., None] * ab[None]
    brute = np.linalg.norm(pts[:, None] - proj, axis=2).min(axis=1)
    np.testing.assert_allclose(c.distance(pts), brute, atol=1e-12)


def test_deviation_norms_on_circle_offset():
    c = circle(0.01, n=4000)
    theta = np.linspace(0, 2 * np.pi, 500, endpoint=False)
    d = np.where(np.arange(500) % 2 == 0, 10e-6, 30e-6)  # alternate 10 and 30 um outside
    g = np.stack([(0.01 + d) * np.cos(theta), (0.01 + d) * np.sin(theta)], axis=1)
    n = deviation_norms(c, g)
    # polygon chords sit slightly inside the circle: tolerance of the chord sagitta (~ 0.3 nm)
    assert n.L1 == pytest.approx(20e-6, abs=1e-9)
    assert n.L2 == pytest.approx(np.sqrt((10e-6**2 + 30e-6**2) / 2), abs=1e-9)
    assert n.Linf == pytest.approx(30e-6, abs=1e-9)


def test_arc_length_parameterisation():
    c = circle(0.02, n=2000)
    assert c.length == pytest.approx(2 * np.pi * 0.02, rel=1e-5)
    p = c.point_at(np.array([0.0, c.length / 4]))
    assert np.linalg.norm(p[1] - p[0]) == pytest.approx(np.sqrt(2) * 0.02, rel=1e-4)


def _limits_on_a_fine_grid(contour, prof, a_max, v_max):
    """max |a_j| / a_max and max |v_j| / v_max of gamma(t) = Xi(s(t)) along the smooth path, s_ddot
    constant on each grid interval, checked at five points per interval."""
    path = smooth_path(contour)
    s, u = prof.s, prof.speed**2
    sdd = np.diff(u) / (2 * np.diff(s))
    a_worst = v_worst = 0.0
    for f in np.linspace(0.0, 1.0, 5):
        ss, uu = s[:-1] + f * np.diff(s), u[:-1] + f * np.diff(u)
        a = path(ss, 1) * sdd[:, None] + path(ss, 2) * uu[:, None]
        v = path(ss, 1) * np.sqrt(uu)[:, None]
        a_worst, v_worst = max(a_worst, np.abs(a).max() / a_max), max(v_worst, np.abs(v).max() / v_max)
    return a_worst, v_worst


def test_kinematic_time_of_a_straight_line_is_bang_bang():
    # rest to rest on a line: T = 2 sqrt(L / a) below the speed limit, L / v + v / a at it; on the diagonal
    # both axes accelerate, so the path may take a sqrt(2)
    line = Contour(np.array([[0.0, 0.0], [0.01, 0.0]]), closed=False)
    assert time_optimal_profile(line, 1.0, 1.5, ds=2e-5).duration == pytest.approx(0.2, rel=2e-3)
    diag = Contour(np.array([[0.0, 0.0], [0.01, 0.01]]) / np.sqrt(2), closed=False)
    assert time_optimal_profile(diag, 1.0, 1.5, ds=2e-5).duration == pytest.approx(
        2 * np.sqrt(0.01 / np.sqrt(2)), rel=2e-3
    )
    long = Contour(np.array([[0.0, 0.0], [0.5, 0.0]]), closed=False)
    assert time_optimal_profile(long, 1.0, 0.1, ds=1e-3).duration == pytest.approx(0.5 / 0.1 + 0.1 / 1.0, rel=2e-3)


def test_kinematic_time_does_not_depend_on_how_densely_the_curve_is_sampled():
    # finite differences on the polyline at a grid finer than its vertices took 1.70 s for 256 vertices and
    # 0.71 s for 4096; the smooth path gives the same time for both (and a coarse grid agrees)
    times = [
        time_optimal_profile(circle(0.01, n=n), 1.0, 1.5, ds=ds).duration
        for n, ds in ((256, 2e-5), (4096, 2e-5), (256, 1e-4))
    ]
    assert max(times) / min(times) < 1.005, times
    # the steady speed on the circle is bounded by v^2 / R <= sqrt(2) a (per-axis limits, at 45 degrees)
    prof = time_optimal_profile(circle(0.01, n=256), 1.0, 1.5, ds=2e-5)
    assert prof.speed.max() <= np.sqrt(np.sqrt(2) * 1.0 * 0.01) * 1.001


@pytest.mark.parametrize("v_max", [1.5, 0.05])
def test_kinematic_profile_stays_within_the_limits_between_its_grid_points(v_max):
    th = np.linspace(0.0, 2 * np.pi, 400, endpoint=False)
    ellipse = Contour(np.c_[0.01 * np.cos(th), 0.003 * np.sin(th)], closed=True, name="ellipse")
    r = 0.01 * (1 + 0.25 * np.cos(5 * th))
    lobed = Contour(np.c_[r * np.cos(th), r * np.sin(th)], closed=True, name="lobed")
    for c in (ellipse, lobed):
        for a_max in (1.0, 3.0):
            prof = time_optimal_profile(c, a_max, v_max, ds=2e-5)
            a, v = _limits_on_a_fine_grid(c, prof, a_max, v_max)
            assert a <= 1.01 and v <= 1.001, (c.name, a_max, a, v)
            assert a >= 0.99  # and time-optimal: some axis at its limit
            assert prof.speed[0] == 0.0 and prof.speed[-1] == 0.0


def test_smooth_path_keeps_to_the_polyline_its_corners_and_its_straights():
    # a square: four corners, four straight pieces, on the polyline exactly; a circle of 256 vertices: no
    # corner, one periodic spline within a micrometre of the polyline
    sq = Contour(np.array([[0.0, 0.0], [0.01, 0.0], [0.01, 0.01], [0.0, 0.01]]), closed=True)
    path = smooth_path(sq)
    np.testing.assert_allclose(path.breaks, [0.0, 0.01, 0.02, 0.03, 0.04])
    s = np.linspace(0.0, sq.length, 4001)
    assert sq.distance(path(s)).max() < 1e-12
    c = circle(0.01, n=256)
    assert len(smooth_path(c).pieces) == 1
    assert c.distance(smooth_path(c)(np.linspace(0.0, c.length, 5000))).max() < 1e-6
    # a long straight next to a finely sampled arc (a letter's stem and bowl): the straight stays straight
    th = np.linspace(0.0, np.pi / 2, 60)
    arc = np.c_[0.001 * np.cos(th), 0.001 * np.sin(th)]  # from (1, 0) to (0, 1) mm, tangent to the stem at its end
    stem = Contour(np.vstack([[[0.001, -0.01]], arc]), closed=False)
    p = smooth_path(stem)
    on_stem = p(np.linspace(0.0, 0.0099, 500))
    assert np.abs(on_stem[:, 0] - 0.001).max() < 1e-7


def test_a_corner_at_the_start_of_a_closed_contour_is_a_corner():
    # a teardrop: two straights from the tip (vertex 0), tangent to a round end; the tip its only corner
    R, c = 0.002, 0.004  # the end's radius and its centre's distance from the tip: tangents at 60 degrees
    phi = np.arccos(R / c)  # the tangent points, seen from the centre (-c, 0), at +-phi from the tip's side
    th = np.linspace(phi, 2 * np.pi - phi, 200)
    arc = np.c_[-c + R * np.cos(th), R * np.sin(th)]
    f = np.linspace(0.0, 1.0, 60)[1:-1, None]
    drop = Contour(np.vstack([[[0.0, 0.0]], f * arc[0], arc, (1 - f) * arc[-1]]), closed=True, name="teardrop")
    assert np.degrees(_turning(np.vstack([drop.vertices, drop.vertices[:1]]))).max() < 30.0  # no other corner
    path = smooth_path(drop)
    assert not path.periodic and path.breaks[0] == 0.0
    assert drop.distance(path(np.linspace(0.0, drop.length, 5000))).max() < 2e-6  # not rounded off at the tip
    prof = time_optimal_profile(drop, 1.0, 1.5, ds=2e-5)
    assert prof.speed[0] == 0.0 and prof.speed[-1] == 0.0


def test_a_short_piece_refines_only_its_own_grid():
    sq = Contour(np.array([[0.0, 0.0], [0.01, 0.0], [0.01, 0.01], [0.0, 0.01]]), closed=True)
    chamfered = Contour(
        np.array([[0.0, 0.0], [0.01, 0.0], [0.01, 0.01], [1e-6, 0.01], [0.0, 0.01 - 1e-6]]), closed=True
    )
    n_sq = len(time_optimal_profile(sq, 1.0, 1.5, ds=5e-5).s)
    n_ch = len(time_optimal_profile(chamfered, 1.0, 1.5, ds=5e-5).s)
    assert n_ch < 1.2 * n_sq, (n_sq, n_ch)


def test_a_square_is_traversed_from_corner_to_corner_at_rest():
    sq = Contour(np.array([[0.0, 0.0], [0.01, 0.0], [0.01, 0.01], [0.0, 0.01]]), closed=True)
    prof = time_optimal_profile(sq, 1.0, 1.5, ds=2e-5)
    assert prof.duration == pytest.approx(4 * 0.2, rel=2e-3)  # four sides, each bang-bang from rest to rest
    at = np.searchsorted(prof.s, [0.01, 0.02, 0.03])
    assert np.all(prof.speed[at] == 0.0)


def test_test_cases_have_the_thesis_sizes(cfg):
    contours = build_geometries(cfg.geometry, cfg.plant, str(ROOT / cfg.paths.airfoil_dat))
    names = {c.name for c, _ in contours}
    assert {"letter_u", "letter_r", "letter_c", "letter_h", "airfoil"} <= names
    times = kinematic_times(contours, cfg.geometry)
    for letter in "urch":
        assert 0.5 <= times[f"letter_{letter}"] <= 1.5
    assert 1.0 <= times["airfoil"] <= 2.0  # it slows at the kinks of its outline (the .dat points)
    kinds = {c.name: k for c, k in contours}
    assert sum(1 for k in kinds.values() if k == "training") >= 20
