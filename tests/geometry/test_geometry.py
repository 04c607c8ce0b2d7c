"""Contours, exact point-to-curve distance, deviation norms (2.2), (2.11), the test cases."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import ROOT
from ddtp.geometry.contour import Contour, deviation_norms, point_segment_distance
from ddtp.geometry.kinematics import time_optimal_profile
from ddtp.geometry.shapes import circle
from ddtp.pipeline.geometry import build_geometries, kinematic_times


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


def test_kinematic_profile_respects_acceleration_limit():
    c = circle(0.01, n=2000)
    prof = time_optimal_profile(c, a_max=1.0, v_max=1.5, ds=2e-5)
    # steady speed on a circle of radius R under a per-axis limit: v^2 / R <= a
    assert prof.speed.max() <= np.sqrt(1.0 * 0.01) * 1.42  # per-axis limits allow up to sqrt(2) a
    assert prof.duration > 0


def test_test_cases_have_the_thesis_sizes(cfg):
    contours = build_geometries(cfg.geometry, cfg.plant, str(ROOT / cfg.paths.airfoil_dat))
    names = {c.name for c, _ in contours}
    assert {"letter_u", "letter_r", "letter_c", "letter_h", "airfoil"} <= names
    times = kinematic_times(contours, cfg.geometry)
    for letter in "urch":
        assert 0.5 <= times[f"letter_{letter}"] <= 1.5
    assert 1.0 <= times["airfoil"] <= 1.5
    kinds = {c.name: k for c, k in contours}
    assert sum(1 for k in kinds.values() if k == "training") >= 20
