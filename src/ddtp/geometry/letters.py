"""Letter outlines from a bold sans font: the "letters" test case (Fig. 2.2, left).

The thesis traced the letters u, r, c, h of the ETH Zurich logo.  That logo is not free to ship,
so the outline of each letter of DejaVu Sans Bold (bundled with matplotlib) stands in for it.
Glyph outlines are quadratic Bezier curves and lines; they are sampled densely and exactly from
the Bezier control points (``Path.iter_bezier``), one :class:`Contour` per closed glyph contour,
so letters with holes give several contours.
"""

from __future__ import annotations

import numpy as np
from matplotlib.font_manager import FontProperties
from matplotlib.path import Path
from matplotlib.textpath import TextPath

from ddtp.errors import GeometryError
from ddtp.geometry.contour import Contour

FONT_FAMILY = "DejaVu Sans"
FONT_WEIGHT = "bold"


def glyph_contours(char: str, font_size_m: float, points_per_curve: int = 24) -> list[Contour]:
    """Closed outline contours of one glyph, counter-clockwise, in metres.

    Parameters
    ----------
    char
        A single character.
    font_size_m
        The font size (em height) in metres.
    points_per_curve
        Samples per Bezier curve segment (straight segments keep their two end points).

    Returns
    -------
    list of Contour
        Named ``letter_<char>`` for the first (outer) contour and ``letter_<char>_<k>`` after.
    """
    if len(char) != 1:
        raise GeometryError(f"expected a single character, got {char!r}")
    prop = FontProperties(family=FONT_FAMILY, weight=FONT_WEIGHT)
    path = TextPath((0.0, 0.0), char, size=1.0, prop=prop)
    contours: list[list[np.ndarray]] = []
    for bezier, code in path.iter_bezier():
        if code == Path.MOVETO:
            contours.append([bezier.control_points[-1][None, :]])
            continue
        if not contours:
            continue
        if bezier.degree <= 1:
            pts = bezier.control_points[-1:][:, :]
        else:
            t = np.linspace(0.0, 1.0, points_per_curve + 1)[1:]
            pts = bezier(t)
        contours[-1].append(np.asarray(pts, dtype=float))
    out: list[Contour] = []
    for k, pieces in enumerate(c for c in contours if sum(len(p) for p in c) >= 3):
        v = np.vstack(pieces) * font_size_m
        name = f"letter_{char}" if k == 0 else f"letter_{char}_{k}"
        c = Contour(v, closed=True, name=name)
        if c.signed_area() < 0:
            c = Contour(c.vertices[::-1].copy(), closed=True, name=name)
        out.append(c)
    if not out:
        raise GeometryError(f"glyph {char!r} has no outline in {FONT_FAMILY} {FONT_WEIGHT}")
    return out


def letters(chars: str, font_size_m: float, origin_m: tuple[float, float], advance_m: float) -> list[Contour]:
    """The letters of ``chars`` laid out in a row starting at ``origin_m``, ``advance_m`` apart."""
    out: list[Contour] = []
    for i, ch in enumerate(chars):
        for c in glyph_contours(ch, font_size_m):
            out.append(c.transformed(offset=(origin_m[0] + i * advance_m, origin_m[1])))
    return out
