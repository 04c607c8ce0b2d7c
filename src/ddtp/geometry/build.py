"""The pipeline's geometries Xi(s): the test cases of Fig. 2.2 (the letters and the airfoil) and the
regular training shapes, placed in the workspace and checked against it and against the sizing rule
(each test case takes a given time on the kinematic time-optimal profile at the sizing a_max).

The settings are those of the ``geometry`` config group (:class:`~ddtp.config.schema.GeometryConfig`);
an error names the field of it that is wrong (``letters.font_size_m``): the stage prefixes the group.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ddtp.config.schema import GeometryConfig, PlantConfig
from ddtp.errors import ArgumentError, GeometryError
from ddtp.geometry.airfoil import airfoil_contour
from ddtp.geometry.contour import Contour
from ddtp.geometry.kinematics import time_optimal_profile
from ddtp.geometry.letters import letters
from ddtp.geometry.shapes import training_shapes

TEST_CASE_KINDS = ("letter", "airfoil")


def check_inside(c: Contour, plant: PlantConfig) -> None:
    """Raise :class:`GeometryError` if the contour leaves the workspace."""
    w = plant.workspace
    x0, x1, y0, y1 = c.bounds
    if x0 < w.x_min_m or x1 > w.x_max_m or y0 < w.y_min_m or y1 > w.y_max_m:
        raise GeometryError(
            f"contour '{c.name}' spans x [{x0:.4f}, {x1:.4f}] m, y [{y0:.4f}, {y1:.4f}] m, outside the workspace "
            f"x [{w.x_min_m}, {w.x_max_m}], y [{w.y_min_m}, {w.y_max_m}]"
        )


def build_geometries(cfg: GeometryConfig, plant: PlantConfig, airfoil_file: str) -> list[tuple[Contour, str]]:
    """Letters, airfoil and training shapes, placed in the workspace, with their kinds
    (``letter``, ``airfoil``, ``training``); every one checked inside the workspace (:func:`check_inside`)."""
    lc = cfg.letters
    if len(lc.origin_m) != 2 or len(cfg.airfoil.leading_edge_m) != 2:
        raise ArgumentError("letters.origin_m", "positions must be [x, y] pairs in metres")
    out: list[tuple[Contour, str]] = [
        (c, "letter") for c in letters(lc.chars, lc.font_size_m, (lc.origin_m[0], lc.origin_m[1]), lc.advance_m)
    ]
    ac = cfg.airfoil
    foil = airfoil_contour(
        airfoil_file, ac.chord_m, ac.spar_cut.x_cut, ac.spar_cut.y_lo, ac.spar_cut.y_hi, ac.max_spacing_m
    )
    out.append((foil.transformed(offset=tuple(ac.leading_edge_m)), "airfoil"))
    tc = cfg.training
    w = plant.workspace
    box = (w.x_min_m + tc.margin_m, w.x_max_m - tc.margin_m, w.y_min_m + tc.margin_m, w.y_max_m - tc.margin_m)
    if box[0] >= box[1] or box[2] >= box[3]:
        raise ArgumentError("training.margin_m", f"{tc.margin_m} m leaves no room in the workspace")
    shapes = training_shapes(
        tc.circle_radii_m,
        tc.polygon_sides,
        tc.polygon_radii_m,
        tc.spiral_turns,
        tc.spiral_radii_m,
        box,
        np.random.default_rng(tc.seed),
    )
    out += [(c, "training") for c in shapes]
    for c, _ in out:
        check_inside(c, plant)
    return out


def kinematic_times(contours: list[tuple[Contour, str]], cfg: GeometryConfig) -> dict[str, float]:
    """Kinematic time-optimal traversal time of each test case (letters, airfoil) at the sizing a_max, s."""
    k = cfg.kinematics
    return {
        c.name: time_optimal_profile(c, k.a_max_m_s2, k.v_max_m_s, k.ds_m).duration
        for c, kind in contours
        if kind in TEST_CASE_KINDS
    }


def check_times(times: dict[str, float], kinds: dict[str, str], cfg: GeometryConfig) -> None:
    """Each letter and the airfoil must take the configured time range (the sizing rule): an
    :class:`ArgumentError` names the size to change (``letters.font_size_m`` or ``airfoil.chord_m``)."""
    k = cfg.kinematics
    for name, t in times.items():
        lo, hi = k.letters_time_range_s if kinds[name] == "letter" else k.airfoil_time_range_s
        if not lo <= t <= hi:
            key = "letters.font_size_m" if kinds[name] == "letter" else "airfoil.chord_m"
            raise ArgumentError(
                key,
                f"'{name}' takes {t:.3f} s at a_max = {k.a_max_m_s2} m/s^2, outside [{lo}, {hi}] s; rescale it "
                f"(time grows with the square root of the size)",
            )


def geometry_summary(contours: list[tuple[Contour, str]], times: dict[str, float], a_max_m_s2: float) -> dict[str, Any]:
    """The test cases' kinematic times [s] (:func:`kinematic_times`, at ``a_max_m_s2``) and path
    lengths [m], and how many training shapes there are."""
    return {
        "kinematic_time_s": times,
        "path_length_m": {c.name: c.length for c, kind in contours if kind in ("letter", "airfoil")},
        "training_shapes": sum(1 for _, kind in contours if kind == "training"),
        "a_max_m_s2": a_max_m_s2,
    }
