"""ddtp.geometry.build: the test cases and training shapes placed in the workspace, the workspace
and the sizing rule checked, errors naming the geometry settings' field."""

from __future__ import annotations

import dataclasses

import pytest

from conftest import ROOT
from ddtp.errors import ArgumentError, GeometryError
from ddtp.geometry.build import build_geometries, check_inside, check_times, geometry_summary
from ddtp.geometry.shapes import circle


def test_a_contour_outside_the_workspace_is_refused(cfg):
    w = cfg.plant.workspace
    inside = circle(0.005, n=50).transformed(offset=(w.x_min_m + 0.01, w.y_min_m + 0.01))
    check_inside(inside, cfg.plant)
    across = circle(0.005, n=50).transformed(offset=(w.x_max_m, w.y_min_m + 0.01))
    with pytest.raises(GeometryError, match="outside the workspace"):
        check_inside(across, cfg.plant)


def test_the_sizing_rule_names_the_size_to_change(cfg):
    g = cfg.geometry
    lo, hi = g.kinematics.letters_time_range_s
    check_times({"letter_u": (lo + hi) / 2}, {"letter_u": "letter"}, g)
    with pytest.raises(ArgumentError) as err:
        check_times({"letter_u": hi + 0.1}, {"letter_u": "letter"}, g)
    assert err.value.argument == "letters.font_size_m"
    lo, hi = g.kinematics.airfoil_time_range_s
    with pytest.raises(ArgumentError) as err:
        check_times({"airfoil": lo / 2}, {"airfoil": "airfoil"}, g)
    assert err.value.argument == "airfoil.chord_m"


def test_a_margin_that_leaves_no_room_is_refused(cfg):
    w = cfg.plant.workspace
    half = min(w.x_max_m - w.x_min_m, w.y_max_m - w.y_min_m) / 2
    g = dataclasses.replace(cfg.geometry, training=dataclasses.replace(cfg.geometry.training, margin_m=half))
    with pytest.raises(ArgumentError) as err:
        build_geometries(g, cfg.plant, str(ROOT / cfg.paths.airfoil_dat))
    assert err.value.argument == "training.margin_m"


def test_geometry_summary_lists_the_test_cases_and_counts_the_training_shapes():
    square = circle(0.01, n=4)  # a square of side 0.01 sqrt(2), inscribed in the circle
    contours = [(circle(0.01, n=4, name="letter_u"), "letter"), (square, "training"), (square, "training")]
    s = geometry_summary(contours, {"letter_u": 0.9}, 2.0)
    assert s["kinematic_time_s"] == {"letter_u": 0.9} and s["training_shapes"] == 2 and s["a_max_m_s2"] == 2.0
    assert list(s["path_length_m"]) == ["letter_u"]
    assert s["path_length_m"]["letter_u"] == pytest.approx(4 * 0.01 * 2**0.5)
