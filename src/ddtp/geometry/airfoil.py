"""The airfoil test case (Fig. 2.2, right): Eppler e344 with a leading-edge spar cut-out.

The coordinates come from the UIUC airfoil database's Selig-format file (``e344.dat``: a title
line, then x/c, y/c from the trailing edge over the upper surface to the leading edge and back
along the lower surface).  The spar cut-out is a rectangular slot at the leading edge, between
y_lo and y_hi and from the nose back to x_cut: the outline runs along the upper surface to y_hi,
into the slot, down its back wall and out along y_lo to the lower surface.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ddtp.errors import DataError, GeometryError
from ddtp.geometry.contour import Contour


def read_selig(path: str | Path) -> np.ndarray:
    """Read a Selig-format airfoil file; returns (n, 2) chord-normalised coordinates."""
    p = Path(path)
    if not p.is_file():
        raise DataError(p, "missing (expected a Selig-format airfoil .dat file)")
    rows = []
    for line in p.read_text().splitlines()[1:]:
        parts = line.split()
        if len(parts) != 2:
            continue
        try:
            rows.append((float(parts[0]), float(parts[1])))
        except ValueError as exc:
            raise DataError(p, f"bad coordinate line {line!r}") from exc
    xy = np.asarray(rows, dtype=float)
    if len(xy) < 10 or not np.all(np.isfinite(xy)):
        raise DataError(p, f"expected at least 10 finite coordinate pairs, got {len(xy)}")
    return xy


def _crossing(a: np.ndarray, b: np.ndarray, y: float) -> np.ndarray:
    t = (y - a[1]) / (b[1] - a[1])
    return a + t * (b - a)


def with_spar_cutout(xy: np.ndarray, x_cut: float, y_lo: float, y_hi: float) -> np.ndarray:
    """Cut a rectangular slot [.., x_cut] x [y_lo, y_hi] into the nose of a Selig outline.

    All values are chord fractions.  The slot must lie inside the profile at ``x_cut``.
    """
    if not y_lo < y_hi:
        raise GeometryError(f"spar cut-out: need y_lo < y_hi, got {y_lo}, {y_hi}")
    i_le = int(np.argmin(xy[:, 0]))
    upper, lower = xy[: i_le + 1], xy[i_le:]  # upper: TE -> LE, lower: LE -> TE
    # upper surface: last crossing of y = y_hi before the nose
    iu = [k for k in range(len(upper) - 1) if (upper[k, 1] - y_hi) * (upper[k + 1, 1] - y_hi) <= 0]
    il = [k for k in range(len(lower) - 1) if (lower[k, 1] - y_lo) * (lower[k + 1, 1] - y_lo) <= 0]
    if not iu or not il:
        raise GeometryError("spar cut-out: slot edges do not cross the nose of the profile")
    ku, kl = iu[-1], il[0]
    pu = _crossing(upper[ku], upper[ku + 1], y_hi)
    pl = _crossing(lower[kl], lower[kl + 1], y_lo)
    if pu[0] >= x_cut or pl[0] >= x_cut:
        raise GeometryError(f"spar cut-out: slot depth x_cut={x_cut} does not reach past the nose")
    thickness_ok = (
        np.interp(x_cut, upper[::-1, 0], upper[::-1, 1]) > y_hi and np.interp(x_cut, lower[:, 0], lower[:, 1]) < y_lo
    )
    if not thickness_ok:
        raise GeometryError(f"spar cut-out: slot [{y_lo}, {y_hi}] is not inside the profile at x/c={x_cut}")
    slot = np.array([pu, [x_cut, y_hi], [x_cut, y_lo], pl])
    return np.vstack([upper[: ku + 1], slot, lower[kl + 1 :]])


def airfoil_contour(
    path: str | Path,
    chord_m: float,
    x_cut: float,
    y_lo: float,
    y_hi: float,
    max_spacing_m: float,
    name: str = "airfoil",
) -> Contour:
    """The airfoil outline in metres (leading edge at the origin), with the spar cut-out.

    The Selig file repeats the trailing edge point at both ends; the closed contour starts there.
    """
    xy = with_spar_cutout(read_selig(path), x_cut, y_lo, y_hi) * chord_m
    c = Contour(xy, closed=True, name=name)
    if c.signed_area() < 0:
        c = Contour(c.vertices[::-1].copy(), closed=True, name=name)
    return c.densified(max_spacing_m)
