"""Regular training geometries: circles, regular polygons and spirals of many sizes (Sec. 2.3)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ddtp.geometry.contour import Contour


def circle(radius_m: float, n: int = 256, name: str = "circle") -> Contour:
    """A circle of ``radius_m`` about the origin, starting at angle 0, counter-clockwise."""
    th = np.linspace(0.0, 2 * np.pi, n, endpoint=False)
    return Contour(radius_m * np.column_stack([np.cos(th), np.sin(th)]), closed=True, name=name)


def polygon(sides: int, radius_m: float, rotation_rad: float = 0.0, name: str = "polygon") -> Contour:
    """A regular polygon with circumradius ``radius_m``; its corners stay sharp."""
    th = rotation_rad + np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    return Contour(radius_m * np.column_stack([np.cos(th), np.sin(th)]), closed=True, name=name)


def spiral(turns: float, radius_m: float, n_per_turn: int = 200, name: str = "spiral") -> Contour:
    """An open Archimedean spiral from the centre out to ``radius_m`` in ``turns`` turns."""
    n = int(np.ceil(turns * n_per_turn)) + 1
    th = np.linspace(0.0, 2 * np.pi * turns, n)
    rad = radius_m * th / th[-1]
    return Contour(np.column_stack([rad * np.cos(th), rad * np.sin(th)]), closed=False, name=name)


def training_shapes(
    circle_radii_m: Sequence[float],
    polygon_sides: Sequence[int],
    polygon_radii_m: Sequence[float],
    spiral_turns: Sequence[float],
    spiral_radii_m: Sequence[float],
    centre_box_m: tuple[float, float, float, float],
    rng: np.random.Generator,
) -> list[Contour]:
    """All regular training shapes, each placed at a random centre inside ``centre_box_m``.

    ``centre_box_m`` is (x_min, x_max, y_min, y_max) for the centres; the caller makes it small
    enough that every shape fits the workspace.
    """
    shapes: list[Contour] = []
    for r in circle_radii_m:
        shapes.append(circle(r, name=f"circle_r{r * 1e3:g}mm"))
    for k in polygon_sides:
        for r in polygon_radii_m:
            rot = float(rng.uniform(0.0, 2 * np.pi / k))
            shapes.append(polygon(k, r, rot, name=f"polygon{k}_r{r * 1e3:g}mm"))
    for t in spiral_turns:
        for r in spiral_radii_m:
            shapes.append(spiral(t, r, name=f"spiral{t:g}_r{r * 1e3:g}mm"))
    x0, x1, y0, y1 = centre_box_m
    placed = []
    for c in shapes:
        centre = (rng.uniform(x0, x1), rng.uniform(y0, y1))
        placed.append(c.transformed(offset=centre))
    return placed
