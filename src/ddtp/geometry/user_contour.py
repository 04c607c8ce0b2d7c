"""User-supplied part contours: read a CSV or SVG outline, validate it, place it in the workspace.

A user brings one contour per file:

- **CSV**: two columns x, y.  The units come from the header (``x_mm,y_mm``, ``x_um,y_um``,
  ``x_m,y_m``, ``x [mm]``, ``x (mm)``) or from ``units=``; a comment line ``# closed: true``
  may declare the contour closed.  Lines starting with ``#`` are comments.
- **SVG**: one ``<path>`` (M L H V C S Q T A Z, absolute and relative).  Bezier curves and
  elliptical arcs are flattened by uniform subdivision with an a-priori bound on the chord error
  (the second-derivative bound ||f - chord|| <= h^2/8 max||f''||), so every point of the exact
  curve lies within ``curve_tolerance_m`` of the polyline.  Transforms on the path and its
  groups are applied.  The y axis is flipped (SVG y points down), so y is up in the contour.

Vertices are kept exactly (corners stay sharp); consecutive duplicates are dropped.
:func:`validate_contour` refuses degenerate and self-intersecting contours, :func:`place_contour`
moves a contour into the workspace and :func:`load_user_contour` does all three.
Units are metres throughout.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ddtp.errors import DataError, GeometryError
from ddtp.geometry.contour import Contour

FloatArray = NDArray[np.float64]

UNITS_M = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "μm": 1e-6}  # micro sign and greek mu
CSS_UNITS_M = {
    "mm": 1e-3,
    "cm": 1e-2,
    "q": 0.25e-3,
    "in": 0.0254,
    "pt": 0.0254 / 72.0,
    "pc": 0.0254 / 6.0,
    "px": 0.0254 / 96.0,
}
SVG_DEFAULT_UNITS = "mm"  # one SVG user unit, unless the root's width/height + viewBox say otherwise
DUPLICATE_TOL_M = 1e-12  # consecutive points closer than this are one point
MAX_POINTS_PER_CURVE = 200_000
_REL_EPS = 1e-9  # relative tolerance for collinearity, zero area and touching segments
_CHUNK_PAIRS = 1_000_000  # segment pairs tested per numpy chunk
_FIT_TOL_M = 1e-12

_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_SEPARATORS = re.compile(r"[\s,]*")
_PATH_COMMANDS = "MmLlHhVvCcSsQqTtAaZz"
_CLOSED_COMMENT = re.compile(r"^#\s*closed\s*[:=]\s*(\S*)\s*$", re.IGNORECASE)
_HEADER_CELL = re.compile(r"^([xy])\s*(?:_\s*([^\s\[\]()]+)|\[\s*([^\]]*?)\s*\]|\(\s*([^)]*?)\s*\))?$", re.IGNORECASE)
_CSS_LENGTH = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*([a-zA-Z%]*)\s*$")
_TRANSFORM = re.compile(r"\s*(matrix|translate|scale|rotate|skewX|skewY)\s*\(([^)]*)\)\s*,?")
_SKIPPED_SVG = {
    "defs", "clipPath", "mask", "marker", "pattern", "symbol", "metadata", "title", "desc",
    "style", "linearGradient", "radialGradient", "filter", "namedview",
}  # fmt: skip


# ============================================================================================
# public API
# ============================================================================================
def read_contour(
    path: str | Path,
    *,
    units: str | None = None,
    closed: bool | None = None,
    name: str | None = None,
    curve_tolerance_m: float = 2e-6,
) -> Contour:
    """Read a user's contour from a CSV or SVG file.

    Parameters
    ----------
    path
        A ``.csv`` / ``.txt`` file (two columns x, y) or an ``.svg`` file (one ``<path>``).
    units
        ``"m"``, ``"mm"`` or ``"um"``.  CSV: required unless the header names the units (and
        must agree with it).  SVG: the size of one user unit, overriding the document's
        ``width``/``height``/``viewBox`` and the default of 1 user unit = 1 mm.
    closed
        Overrides the file: the ``# closed:`` comment or first point == last point (CSV), a
        ``Z`` command (SVG).
    name
        Contour name, default the file stem.  SVG: also selects the ``<path>`` with this id.
    curve_tolerance_m
        SVG: bound on the distance between an exact Bezier or arc and its polyline, metres.

    Returns
    -------
    Contour
        Vertices in metres (y up), consecutive duplicates dropped, last vertex not repeated
        when closed.
    """
    p = Path(path)
    if not p.is_file():
        raise DataError(p, "missing (expected a .csv or .svg contour file)")
    suffix = p.suffix.lower()
    label = name if name is not None else p.stem
    if suffix in (".csv", ".txt"):
        vertices, is_closed = _read_csv(p, units, closed)
    elif suffix == ".svg":
        if not (math.isfinite(curve_tolerance_m) and curve_tolerance_m > 0.0):
            raise GeometryError(f"curve_tolerance_m must be positive and finite, got {curve_tolerance_m}")
        vertices, is_closed = _read_svg(p, units, closed, name, curve_tolerance_m)
    else:
        raise DataError(p, f"unsupported file type '{p.suffix}' (expected .csv, .txt or .svg)")
    vertices = _drop_duplicates(vertices)
    if is_closed and len(vertices) > 1 and np.hypot(*(vertices[-1] - vertices[0])) <= DUPLICATE_TOL_M:
        vertices = vertices[:-1]
    try:
        return Contour(vertices, closed=is_closed, name=label)
    except GeometryError as exc:
        raise GeometryError(f"file '{p}': {exc}") from exc


def validate_contour(contour: Contour, *, min_points: int = 3, declared_closed: bool | None = None) -> None:
    """Refuse a contour that cannot be traced: degenerate, wrongly closed or self-intersecting.

    Checks, in order: finite vertices; at least ``min_points`` vertices; non-zero length;
    closedness equals ``declared_closed`` (when given); an open contour does not end where it
    starts; not all points on one straight line; no segment folds back onto the next; no two
    non-adjacent segments cross, touch or overlap (the closing segment of a closed contour is
    adjacent to the first); a closed contour encloses a non-negligible area.

    Segment k runs from vertex k to vertex k + 1 (the last one of a closed contour back to 0).

    Raises
    ------
    GeometryError
        Naming the contour, and for a self-intersection the two segments and the point in mm.
    """
    v = np.asarray(contour.vertices, dtype=float)
    label = contour.name
    if not np.all(np.isfinite(v)):
        raise GeometryError(f"contour '{label}': vertices hold NaN or inf")
    if len(v) < min_points:
        raise GeometryError(f"contour '{label}': has {len(v)} points, needs at least {min_points}")
    if not contour.length > 0.0:
        raise GeometryError(f"contour '{label}': has zero length")
    if declared_closed is not None and contour.closed != declared_closed:
        want, got = ("closed", "open") if declared_closed else ("open", "closed")
        raise GeometryError(f"contour '{label}': declared {want} but is {got}")
    extent = float(np.hypot(*np.ptp(v, axis=0)))
    if not contour.closed and np.hypot(*(v[-1] - v[0])) <= _REL_EPS * extent:
        raise GeometryError(
            f"contour '{label}': open contour ends where it starts at {_fmt_mm_point(v[0])} mm; declare it closed"
        )
    _check_not_collinear(v, label)
    a, b = contour.segment_starts, contour.segment_ends
    seg_len = np.hypot(*(b - a).T)
    tol = min(_REL_EPS * extent, 0.5 * float(seg_len.min()))
    _check_fold_backs(a, b, contour.closed, tol, label)
    _check_crossings(a, b, contour.closed, tol, label)
    if contour.closed:
        area = contour.signed_area()
        if abs(area) <= _REL_EPS * contour.length**2:
            raise GeometryError(
                f"contour '{label}': encloses no area ({abs(area) * 1e6:.3g} mm^2 for a "
                f"{contour.length * 1e3:.3f} mm perimeter)"
            )


def place_contour(
    contour: Contour,
    workspace_m: tuple[float, float, float, float],
    *,
    centre_m: ArrayLike | None = None,
    origin_m: ArrayLike | None = None,
    margin_m: float = 0.0,
) -> Contour:
    """Translate a contour into the workspace.

    Parameters
    ----------
    contour
        The contour, any position.
    workspace_m
        (x_min, x_max, y_min, y_max) of the workspace, metres.
    centre_m
        Where the bounding-box centre goes; default the workspace centre.
    origin_m
        Where the bounding-box lower-left corner goes instead (not together with ``centre_m``).
    margin_m
        Clearance kept to every workspace edge, metres.

    Raises
    ------
    GeometryError
        If the contour, or the placed contour, does not fit the workspace shrunk by the margin.
    """
    box = _shrunk_workspace(workspace_m, margin_m)
    if centre_m is not None and origin_m is not None:
        raise GeometryError(f"contour '{contour.name}': give centre_m or origin_m, not both")
    x0, x1, y0, y1 = contour.bounds
    w, h = x1 - x0, y1 - y0
    bw, bh = box[1] - box[0], box[3] - box[2]
    if w > bw + _FIT_TOL_M or h > bh + _FIT_TOL_M:
        raise GeometryError(
            f"contour '{contour.name}' is {w * 1e3:.3f} x {h * 1e3:.3f} mm, workspace with margin is "
            f"{bw * 1e3:.3f} x {bh * 1e3:.3f} mm ({_fmt_box(box)})"
        )
    if origin_m is not None:
        offset = _point(origin_m, "origin_m") - np.array([x0, y0])
    else:
        ws = [float(c) for c in workspace_m]
        centre = (
            _point(centre_m, "centre_m")
            if centre_m is not None
            else np.array([(ws[0] + ws[1]) / 2, (ws[2] + ws[3]) / 2])
        )
        offset = centre - np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    placed = contour.transformed(offset=offset)
    _check_fits(placed, box)
    return placed


def load_user_contour(
    path: str | Path,
    workspace_m: tuple[float, float, float, float],
    *,
    units: str | None = None,
    closed: bool | None = None,
    name: str | None = None,
    centre_m: ArrayLike | None = None,
    origin_m: ArrayLike | None = None,
    margin_m: float = 0.005,
    curve_tolerance_m: float = 2e-6,
) -> Contour:
    """Read, validate and place a user's contour: :func:`read_contour`, :func:`validate_contour`,
    :func:`place_contour`, then check that the placed contour lies inside the workspace.

    The name defaults to the file stem.  See :func:`read_contour` for ``units``, ``closed``,
    ``name`` and ``curve_tolerance_m``, :func:`place_contour` for the placement arguments.
    """
    contour = read_contour(path, units=units, closed=closed, name=name, curve_tolerance_m=curve_tolerance_m)
    validate_contour(contour, declared_closed=closed)
    placed = place_contour(contour, workspace_m, centre_m=centre_m, origin_m=origin_m, margin_m=margin_m)
    _check_fits(placed, _shrunk_workspace(workspace_m, margin_m))
    return placed


# ============================================================================================
# CSV
# ============================================================================================
def _read_csv(p: Path, units: str | None, closed: bool | None) -> tuple[FloatArray, bool]:
    """Vertices in metres and closedness from a two-column CSV file."""
    text = _read_text(p)
    comment_closed: bool | None = None
    header_units: str | None = None
    header_seen = False
    delimiter: str | None = ""
    rows: list[tuple[float, float]] = []
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line:
            continue
        if line.startswith("#"):
            m = _CLOSED_COMMENT.match(line)
            if m:
                comment_closed = _parse_bool(p, m.group(1), lineno)
            continue
        if delimiter == "":
            delimiter = "," if "," in line else (";" if ";" in line else None)
        cells = [c.strip() for c in line.split(delimiter)]
        while cells and cells[-1] == "":
            cells.pop()
        if not rows and not header_seen and not _is_float(cells[0]):
            header_units = _header_units(p, cells, lineno)
            header_seen = True
            continue
        rows.append(_parse_row(p, cells, lineno, line))
    if not rows:
        raise DataError(p, "holds no coordinate rows (expected two columns x, y)")
    scale = UNITS_M[_resolve_csv_units(p, header_units, units)]
    xy = np.asarray(rows, dtype=float)
    if closed is not None:
        is_closed = closed
    elif comment_closed is not None:
        is_closed = comment_closed
    else:
        is_closed = len(xy) > 1 and bool(np.all(xy[0] == xy[-1]))
    return xy * scale, is_closed


def _read_text(p: Path) -> str:
    try:
        return p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(p, f"cannot be read as UTF-8 text ({exc.__class__.__name__})") from exc


def _is_float(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _parse_bool(p: Path, value: str, lineno: int) -> bool:
    v = value.lower()
    if v in ("true", "yes", "1"):
        return True
    if v in ("false", "no", "0"):
        return False
    raise DataError(p, f"line {lineno}: '# closed:' must be true or false, got {value!r}")


def _parse_row(p: Path, cells: list[str], lineno: int, line: str) -> tuple[float, float]:
    if len(cells) != 2:
        raise DataError(p, f"line {lineno}: expected 2 columns x, y, got {len(cells)} in {line!r}")
    try:
        x, y = float(cells[0]), float(cells[1])
    except ValueError as exc:
        raise DataError(p, f"line {lineno}: non-numeric value in {line!r}") from exc
    if not (math.isfinite(x) and math.isfinite(y)):
        raise DataError(p, f"line {lineno}: coordinate is NaN or inf in {line!r}")
    return x, y


def _header_units(p: Path, cells: list[str], lineno: int) -> str | None:
    """Units named by a header such as ``x_mm,y_mm`` or ``x [um], y [um]``; None for ``x,y``."""
    expected = "expected x_mm,y_mm / x_um,y_um / x_m,y_m, 'x [mm],y [mm]' or x,y"
    if len(cells) != 2:
        raise DataError(p, f"line {lineno}: header has {len(cells)} columns, {expected}")
    found = []
    for cell, axis in zip(cells, "xy"):
        m = _HEADER_CELL.match(cell)
        if not m or m.group(1).lower() != axis:
            raise DataError(p, f"line {lineno}: header {','.join(cells)!r} not understood, {expected}")
        unit = next((g for g in m.groups()[1:] if g is not None), None)
        if unit is not None:
            unit = unit.strip().lower()
            if unit not in UNITS_M:
                raise DataError(p, f"line {lineno}: unknown units {unit!r} in header (expected m, mm or um)")
        found.append(unit)
    if found[0] != found[1] and not (found[0] and found[1] and UNITS_M[found[0]] == UNITS_M[found[1]]):
        raise DataError(p, f"line {lineno}: header gives different units for x and y ({found[0]}, {found[1]})")
    return found[0] or found[1]


def _resolve_csv_units(p: Path, header_units: str | None, units: str | None) -> str:
    if units is not None:
        arg = _check_units(p, units)
        if header_units is not None and UNITS_M[header_units] != UNITS_M[arg]:
            raise DataError(p, f"header gives units '{header_units}' but units='{units}' was passed")
        return arg
    if header_units is None:
        raise DataError(
            p, "no units: name them in the header (x_mm,y_mm / x_um,y_um / x_m,y_m or 'x [mm]') or pass units='mm'"
        )
    return header_units


def _check_units(p: Path, units: str) -> str:
    key = units.strip().lower()
    if key not in UNITS_M:
        raise DataError(p, f"unknown units {units!r} (expected 'm', 'mm' or 'um')")
    return key


# ============================================================================================
# SVG: document, transforms, path data, flattening
# ============================================================================================
@dataclass
class _Subpath:
    """One subpath of an SVG path: start point and segments in user units."""

    start: tuple[float, float]
    segments: list[tuple] = field(default_factory=list)  # ("L", p1) ("Q", c, p1) ("C", c1, c2, p1) ("A", ...)
    closed: bool = False

    def points(self) -> FloatArray:
        """Start, control and end points (arcs: end points), user units."""
        pts = [self.start]
        for seg in self.segments:
            pts.extend(seg[-1:] if seg[0] == "A" else seg[1:])
        return np.asarray(pts, dtype=float)


class _PathDataError(Exception):
    """Malformed path data or transform; turned into a DataError naming the file and the path."""


def _read_svg(p: Path, units: str | None, closed: bool | None, name: str | None, tol: float) -> tuple[FloatArray, bool]:
    """Vertices in metres (y up) and closedness from the one meaningful ``<path>`` of an SVG."""
    try:
        root = ET.parse(p).getroot()
    except (ET.ParseError, OSError) as exc:
        raise DataError(p, f"is not well-formed SVG/XML ({exc})") from exc
    if _local(root.tag) != "svg":
        raise DataError(p, f"root element is <{_local(root.tag)}>, expected <svg>")
    if root.get("transform"):
        raise DataError(p, "a transform on the root <svg> is unsupported (move it to a <g>)")
    doc = _document_matrix(p, root, units)
    found: list[tuple[ET.Element, FloatArray]] = []
    _collect_paths(p, root, np.eye(3), found)
    if not found:
        raise DataError(p, "holds no <path> element (expected one <path d=...> with the contour)")
    parsed = []
    for elem, ctm in found:
        pid = elem.get("id") or f"#{len(parsed) + 1}"
        try:
            subpaths = _parse_path_data(elem.get("d") or "")
        except _PathDataError as exc:
            raise DataError(p, f"<path id='{pid}'>: {exc}") from exc
        matrix = doc @ ctm
        real = [s for s in subpaths if not _is_degenerate(s, matrix)]
        parsed.append((pid, elem.get("id"), real, matrix))
    chosen = [q for q in parsed if name is not None and q[1] == name]
    if not chosen:
        chosen = [q for q in parsed if q[2]]
        if not chosen:
            raise DataError(p, "holds no <path> with a non-degenerate outline")
        if len(chosen) > 1:
            ids = ", ".join(q[0] for q in chosen)
            hint = f" (name={name!r} matches no id)" if name is not None else ""
            raise DataError(
                p,
                f"holds {len(chosen)} <path> elements with an outline (ids: {ids}); pass name= to select one by id{hint}",
            )
    pid, _, real, matrix = chosen[0]
    if not real:
        raise DataError(p, f"<path id='{pid}'> has no non-degenerate outline")
    if len(real) > 1:
        raise DataError(p, f"<path id='{pid}'> has {len(real)} subpaths with an outline, expected one contour per file")
    try:
        vertices = _flatten(real[0], matrix, tol)
    except _PathDataError as exc:
        raise DataError(p, f"<path id='{pid}'>: {exc}") from exc
    return vertices, real[0].closed if closed is None else closed


def _local(tag: object) -> str:
    """Tag name without its XML namespace."""
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def _collect_paths(p: Path, elem: ET.Element, ctm: FloatArray, out: list[tuple[ET.Element, FloatArray]]) -> None:
    """Depth-first ``<path>`` elements with their transform to the root's user units."""
    for child in elem:
        tag = _local(child.tag)
        if not tag or tag in _SKIPPED_SVG:
            continue
        try:
            m = ctm @ _parse_transform(child.get("transform") or "")
        except _PathDataError as exc:
            raise DataError(p, f"<{tag} id='{child.get('id')}'>: {exc}") from exc
        if tag == "path":
            out.append((child, m))
        elif tag == "svg":
            raise DataError(p, "nested <svg> elements are unsupported")
        else:
            _collect_paths(p, child, m, out)


def _document_matrix(p: Path, root: ET.Element, units: str | None) -> FloatArray:
    """3x3 affine map from root user units to metres with y up."""
    flip = np.diag([1.0, -1.0, 1.0])
    if units is not None:
        s = UNITS_M[_check_units(p, units)]
        return flip @ np.diag([s, s, 1.0])
    width, height = _css_length(p, root, "width"), _css_length(p, root, "height")
    view_box = root.get("viewBox")
    if width is not None and height is not None and view_box:
        return flip @ _viewbox_matrix(p, root, view_box, width, height)
    if width is not None or height is not None:
        raise DataError(
            p,
            "the root's width/height carry units but there is no viewBox with both, so the size of a "
            "user unit is ambiguous; add a viewBox or pass units=",
        )
    s = UNITS_M[SVG_DEFAULT_UNITS]
    return flip @ np.diag([s, s, 1.0])


def _css_length(p: Path, root: ET.Element, attr: str) -> float | None:
    """A root width/height with a physical unit suffix in metres; None when unitless or absent."""
    raw = root.get(attr)
    if raw is None:
        return None
    m = _CSS_LENGTH.match(raw)
    if not m:
        raise DataError(p, f"root {attr}={raw!r} is not a length")
    value, unit = float(m.group(1)), m.group(2).lower()
    if unit in ("", "%"):
        return None
    if unit not in CSS_UNITS_M:
        raise DataError(p, f"root {attr}={raw!r}: unknown unit (expected one of {', '.join(CSS_UNITS_M)})")
    if not value > 0.0:
        raise DataError(p, f"root {attr}={raw!r} must be positive")
    return value * CSS_UNITS_M[unit]


def _viewbox_matrix(p: Path, root: ET.Element, view_box: str, width: float, height: float) -> FloatArray:
    """User units -> metres (y down) from viewBox, width, height and preserveAspectRatio."""
    nums = [float(v) for v in _NUMBER.findall(view_box)]
    if len(nums) != 4 or not (nums[2] > 0 and nums[3] > 0):
        raise DataError(p, f"root viewBox={view_box!r}: expected 'min-x min-y width height' with positive sizes")
    vx, vy, vw, vh = nums
    par = (root.get("preserveAspectRatio") or "xMidYMid meet").split()
    align = par[0] if par else "xMidYMid"
    if align == "none":
        sx, sy, tx, ty = width / vw, height / vh, 0.0, 0.0
    else:
        fractions = {"Min": 0.0, "Mid": 0.5, "Max": 1.0}
        if len(align) != 8 or align[1:4] not in fractions or align[5:8] not in fractions:
            raise DataError(p, f"root preserveAspectRatio={root.get('preserveAspectRatio')!r} not understood")
        slice_ = len(par) > 1 and par[1] == "slice"
        sx = sy = (max if slice_ else min)(width / vw, height / vh)
        tx = fractions[align[1:4]] * (width - vw * sx)
        ty = fractions[align[5:8]] * (height - vh * sy)
    return np.array([[sx, 0.0, tx - vx * sx], [0.0, sy, ty - vy * sy], [0.0, 0.0, 1.0]])


def _parse_transform(text: str) -> FloatArray:
    """3x3 matrix of an SVG transform list such as ``translate(10,5) rotate(30)``."""
    m = np.eye(3)
    pos = 0
    text = text.strip()
    while pos < len(text):
        t = _TRANSFORM.match(text, pos)
        if not t:
            raise _PathDataError(f"transform {text!r} not understood at position {pos}")
        pos = t.end()
        kind, args = t.group(1), [float(v) for v in _NUMBER.findall(t.group(2))]
        m = m @ _transform_matrix(kind, args, text)
    return m


def _transform_matrix(kind: str, args: list[float], text: str) -> FloatArray:
    counts = {"matrix": (6,), "translate": (1, 2), "scale": (1, 2), "rotate": (1, 3), "skewX": (1,), "skewY": (1,)}
    if len(args) not in counts[kind]:
        raise _PathDataError(f"transform {text!r}: {kind} takes {' or '.join(map(str, counts[kind]))} numbers")
    if kind == "matrix":
        a, b, c, d, e, f = args
        return np.array([[a, c, e], [b, d, f], [0.0, 0.0, 1.0]])
    if kind == "translate":
        return _affine(1.0, 0.0, 0.0, 1.0, args[0], args[1] if len(args) > 1 else 0.0)
    if kind == "scale":
        return _affine(args[0], 0.0, 0.0, args[1] if len(args) > 1 else args[0], 0.0, 0.0)
    if kind == "rotate":
        r = math.radians(args[0])
        cx, cy = (args[1], args[2]) if len(args) == 3 else (0.0, 0.0)
        rot = _affine(math.cos(r), -math.sin(r), math.sin(r), math.cos(r), 0.0, 0.0)
        return _affine(1.0, 0.0, 0.0, 1.0, cx, cy) @ rot @ _affine(1.0, 0.0, 0.0, 1.0, -cx, -cy)
    tan = math.tan(math.radians(args[0]))
    return _affine(1.0, tan, 0.0, 1.0, 0.0, 0.0) if kind == "skewX" else _affine(1.0, 0.0, tan, 1.0, 0.0, 0.0)


def _affine(a11: float, a12: float, a21: float, a22: float, tx: float, ty: float) -> FloatArray:
    return np.array([[a11, a12, tx], [a21, a22, ty], [0.0, 0.0, 1.0]])


class _Scanner:
    """Tokeniser for SVG path data: commands, numbers (``-.5.5`` is two) and arc flags."""

    def __init__(self, d: str) -> None:
        self.d, self.i = d, 0

    def _skip(self) -> None:
        self.i = _SEPARATORS.match(self.d, self.i).end()  # type: ignore[union-attr]

    def at_end(self) -> bool:
        self._skip()
        return self.i >= len(self.d)

    def command(self) -> str | None:
        """The next command letter (consumed), or None if a number follows."""
        self._skip()
        c = self.d[self.i]
        if c in _PATH_COMMANDS:
            self.i += 1
            return c
        if c in "+-.0123456789":
            return None
        raise _PathDataError(f"unexpected {c!r} at position {self.i} of the path data")

    def number(self) -> float:
        self._skip()
        m = _NUMBER.match(self.d, self.i)
        if not m:
            raise _PathDataError(f"expected a number at position {self.i} of the path data")
        self.i = m.end()
        return float(m.group())

    def flag(self) -> bool:
        self._skip()
        c = self.d[self.i : self.i + 1]
        if c not in ("0", "1"):
            raise _PathDataError(f"expected an arc flag 0 or 1 at position {self.i} of the path data")
        self.i += 1
        return c == "1"


def _parse_path_data(d: str) -> list[_Subpath]:
    """Subpaths of SVG path data, coordinates absolute in user units."""
    sc = _Scanner(d)
    subpaths: list[_Subpath] = []
    cur: _Subpath | None = None
    pos = start = (0.0, 0.0)
    cmd: str | None = None
    last_ctrl: tuple[str, tuple[float, float]] | None = None  # ("C"|"Q", control point) for S/T
    while not sc.at_end():
        letter = sc.command()
        if letter is not None:
            cmd = letter
        elif cmd is None:
            raise _PathDataError("path data must start with a moveto (M or m)")
        elif cmd in "Zz":
            raise _PathDataError(f"number after Z at position {sc.i} of the path data")
        if not subpaths and cmd not in "Mm":
            raise _PathDataError("path data must start with a moveto (M or m)")
        rel = cmd.islower()
        up = cmd.upper()
        ox, oy = pos if rel else (0.0, 0.0)
        if up == "M":
            pos = start = (ox + sc.number(), oy + sc.number())
            cur = _Subpath(start)
            subpaths.append(cur)
            cmd = "l" if rel else "L"  # implicit repetitions are linetos
            last_ctrl = None
            continue
        if up == "Z":
            if cur is not None:
                cur.closed = True
            pos, cur, last_ctrl = start, None, None
            continue
        if cur is None:  # drawing after Z without M starts a new subpath at the old start
            cur = _Subpath(start)
            subpaths.append(cur)
        seg, last_ctrl = _read_segment(sc, up, pos, ox, oy, last_ctrl)
        cur.segments.append(seg)
        pos = seg[-1]
    return subpaths


def _read_segment(
    sc: _Scanner,
    up: str,
    pos: tuple[float, float],
    ox: float,
    oy: float,
    last_ctrl: tuple[str, tuple[float, float]] | None,
) -> tuple[tuple, tuple[str, tuple[float, float]] | None]:
    """One drawing segment (absolute coordinates) and the control point that S/T reflect."""

    def pt() -> tuple[float, float]:
        return (ox + sc.number(), oy + sc.number())

    def reflected(kind: str) -> tuple[float, float]:
        if last_ctrl is not None and last_ctrl[0] == kind:
            return (2 * pos[0] - last_ctrl[1][0], 2 * pos[1] - last_ctrl[1][1])
        return pos

    if up == "L":
        return ("L", pt()), None
    if up == "H":
        return ("L", (ox + sc.number(), pos[1])), None
    if up == "V":
        return ("L", (pos[0], oy + sc.number())), None
    if up == "C":
        c1, c2, p1 = pt(), pt(), pt()
        return ("C", c1, c2, p1), ("C", c2)
    if up == "S":
        c1 = reflected("C")
        c2, p1 = pt(), pt()
        return ("C", c1, c2, p1), ("C", c2)
    if up == "Q":
        c, p1 = pt(), pt()
        return ("Q", c, p1), ("Q", c)
    if up == "T":
        c = reflected("Q")
        p1 = pt()
        return ("Q", c, p1), ("Q", c)
    rx, ry, phi = abs(sc.number()), abs(sc.number()), sc.number()
    large, sweep = sc.flag(), sc.flag()
    return ("A", rx, ry, phi, large, sweep, pt()), None


def _apply(matrix: FloatArray, pts: ArrayLike) -> FloatArray:
    q = np.atleast_2d(np.asarray(pts, dtype=float))
    return q @ matrix[:2, :2].T + matrix[:2, 2]


def _is_degenerate(sub: _Subpath, matrix: FloatArray) -> bool:
    """True if the subpath has zero length: all its points coincide (a stray ``M x,y``)."""
    pts = _apply(matrix, sub.points())
    return bool(np.all(np.hypot(*(pts - pts[0]).T) <= DUPLICATE_TOL_M))


def _flatten(sub: _Subpath, matrix: FloatArray, tol: float) -> FloatArray:
    """Polyline of a subpath in metres; Bezier curves and arcs within ``tol`` of the exact curve."""
    out = [_apply(matrix, sub.start)]
    pos = sub.start
    for seg in sub.segments:
        kind = seg[0]
        if kind == "L":
            out.append(_apply(matrix, seg[1]))
        elif kind in ("C", "Q"):
            out.append(_flatten_bezier(_apply(matrix, [pos, *seg[1:]]), tol))
        else:
            out.append(_flatten_arc(pos, seg, matrix, tol))
        pos = seg[-1]
    return np.vstack(out)


def _flatten_bezier(ctrl: FloatArray, tol: float) -> FloatArray:
    """Points B(k/n), k = 1..n, of a quadratic or cubic Bezier with n from the chord-error bound.

    ||B(t) - chord|| <= (1/n)^2 / 8 * max||B''||, and max||B''|| <= d (d - 1) max_i ||Delta^2 P_i||.
    """
    deg = len(ctrl) - 1
    second = ctrl[:-2] - 2.0 * ctrl[1:-1] + ctrl[2:]
    bound = deg * (deg - 1) * float(np.hypot(second[:, 0], second[:, 1]).max())
    n = max(1, math.ceil(math.sqrt(bound / (8.0 * tol))))
    if n > MAX_POINTS_PER_CURVE:
        raise _PathDataError(f"a curve needs {n} points for curve_tolerance_m={tol:g}; use a larger tolerance")
    t = (np.arange(1, n + 1) / n)[:, None]
    s = 1.0 - t
    if deg == 2:
        pts = s**2 * ctrl[0] + 2 * s * t * ctrl[1] + t**2 * ctrl[2]
    else:
        pts = s**3 * ctrl[0] + 3 * s**2 * t * ctrl[1] + 3 * s * t**2 * ctrl[2] + t**3 * ctrl[3]
    pts[-1] = ctrl[-1]
    return pts


def _flatten_arc(pos: tuple[float, float], seg: tuple, matrix: FloatArray, tol: float) -> FloatArray:
    """An elliptical arc by the SVG endpoint-to-centre conversion (SVG 1.1, F.6.5), sampled
    uniformly in the ellipse angle with the chord-error bound on the transformed ellipse."""
    _, rx, ry, phi_deg, large, sweep, end = seg
    (x1, y1), (x2, y2) = pos, end
    if (x1, y1) == (x2, y2):
        return np.empty((0, 2))  # omitted, as the SVG specification says
    if rx == 0.0 or ry == 0.0:
        return _apply(matrix, end)  # a straight line
    phi = math.radians(phi_deg)
    cp, sp = math.cos(phi), math.sin(phi)
    dx, dy = (x1 - x2) / 2.0, (y1 - y2) / 2.0
    x1p, y1p = cp * dx + sp * dy, -sp * dx + cp * dy
    lam = x1p**2 / rx**2 + y1p**2 / ry**2
    if lam > 1.0:  # radii too small: scale them up until the ellipse just reaches
        rx, ry = rx * math.sqrt(lam), ry * math.sqrt(lam)
    num = rx**2 * ry**2 - rx**2 * y1p**2 - ry**2 * x1p**2
    den = rx**2 * y1p**2 + ry**2 * x1p**2
    coef = math.sqrt(max(0.0, num / den))
    if large == sweep:
        coef = -coef
    cxp, cyp = coef * rx * y1p / ry, -coef * ry * x1p / rx
    cx = cp * cxp - sp * cyp + (x1 + x2) / 2.0
    cy = sp * cxp + cp * cyp + (y1 + y2) / 2.0
    theta1 = math.atan2((y1p - cyp) / ry, (x1p - cxp) / rx)
    dtheta = math.atan2((-y1p - cyp) / ry, (-x1p - cxp) / rx) - theta1
    if sweep and dtheta < 0.0:
        dtheta += 2.0 * math.pi
    elif not sweep and dtheta > 0.0:
        dtheta -= 2.0 * math.pi
    r_max = max(rx, ry) * float(np.linalg.norm(matrix[:2, :2], 2))  # bounds ||f''(theta)|| in metres
    h = math.sqrt(8.0 * tol / r_max) if r_max > 0.0 else math.inf
    n = max(1, math.ceil(abs(dtheta) / (math.pi / 2)), math.ceil(abs(dtheta) / h))
    if n > MAX_POINTS_PER_CURVE:
        raise _PathDataError(f"an arc needs {n} points for curve_tolerance_m={tol:g}; use a larger tolerance")
    th = theta1 + dtheta * np.arange(1, n + 1) / n
    x = cx + rx * np.cos(th) * cp - ry * np.sin(th) * sp
    y = cy + rx * np.cos(th) * sp + ry * np.sin(th) * cp
    pts = _apply(matrix, np.stack([x, y], axis=1))
    pts[-1] = _apply(matrix, end)[0]
    return pts


def _drop_duplicates(v: FloatArray) -> FloatArray:
    """Drop each point within DUPLICATE_TOL_M of the last point kept."""
    if len(v) < 2:
        return v
    keep = np.ones(len(v), dtype=bool)
    last = v[0]
    for k in range(1, len(v)):
        if math.hypot(v[k, 0] - last[0], v[k, 1] - last[1]) <= DUPLICATE_TOL_M:
            keep[k] = False
        else:
            last = v[k]
    return v[keep]


# ============================================================================================
# validation
# ============================================================================================
def _check_not_collinear(v: FloatArray, label: str) -> None:
    centred = v - v.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    along = centred @ vt[0]
    across = np.abs(centred @ vt[1]) if len(vt) > 1 else np.zeros(len(v))
    if across.max() <= _REL_EPS * np.ptp(along):
        raise GeometryError(f"contour '{label}': all {len(v)} points lie on one straight line")


def _point_segment(p: FloatArray, a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Row-wise distance from p to segment a-b, and the closest point."""
    ab = b - a
    len2 = np.einsum("ij,ij->i", ab, ab)
    t = np.einsum("ij,ij->i", p - a, ab) / np.where(len2 > 0.0, len2, 1.0)
    q = a + np.clip(t, 0.0, 1.0)[:, None] * ab
    return np.hypot(*(p - q).T), q


def _check_fold_backs(a: FloatArray, b: FloatArray, closed: bool, tol: float, label: str) -> None:
    """Adjacent segments must not run back over each other (a 180-degree spike)."""
    m = len(a)
    i = np.arange(m if closed else m - 1)
    j = (i + 1) % m
    if len(i) == 0 or (closed and m < 3):
        return
    d1, _ = _point_segment(b[j], a[i], b[i])
    d2, _ = _point_segment(a[i], a[j], b[j])
    bad = np.flatnonzero((d1 <= tol) | (d2 <= tol))
    if len(bad):
        k = int(bad[0])
        raise GeometryError(
            f"contour '{label}': segments {k} and {int(j[k])} fold back on each other at vertex "
            f"{int(j[k])} {_fmt_mm_point(b[k])} mm"
        )


def _check_crossings(a: FloatArray, b: FloatArray, closed: bool, tol: float, label: str) -> None:
    """No two non-adjacent segments may cross, touch or overlap.

    Bounding-box prefilter: segments sorted by their lower bound along the sweep axis (x or y,
    whichever gives fewer overlapping pairs); the pairs whose boxes overlap are tested exactly,
    ``_CHUNK_PAIRS`` at a time.
    """
    m = len(a)
    lo, hi = np.minimum(a, b) - tol, np.maximum(a, b) + tol
    sweeps = []
    for axis in (0, 1):
        order = np.argsort(lo[:, axis], kind="stable")
        end = np.searchsorted(lo[order, axis], hi[order, axis], side="right")
        sweeps.append((order, np.maximum(end - np.arange(m) - 1, 0)))
    order, counts = min(sweeps, key=lambda sw: int(sw[1].sum()))
    cum = np.concatenate([[0], np.cumsum(counts)])
    hits, best = 0, None
    k0 = 0
    while k0 < m:
        k1 = int(np.searchsorted(cum, cum[k0] + _CHUNK_PAIRS, side="right")) - 1
        k1 = min(m, max(k1, k0 + 1))
        cnt = counts[k0:k1]
        total = int(cnt.sum())
        if total:
            rep = np.repeat(np.arange(k0, k1), cnt)
            off = np.arange(total) - np.repeat(cum[k0:k1] - cum[k0], cnt)
            i, j = order[rep], order[rep + 1 + off]
            gap = np.abs(i - j)
            overlap = np.all((lo[i] <= hi[j]) & (lo[j] <= hi[i]), axis=1)
            keep = overlap & (gap != 1) & ~(closed & (gap == m - 1))
            i, j = np.minimum(i[keep], j[keep]), np.maximum(i[keep], j[keep])
            hit = _segments_meet(a[i], b[i], a[j], b[j], tol)
            if hit.any():  # report the first pair of the first chunk that has any
                hits = int(hit.sum())
                best = min(zip(i[hit].tolist(), j[hit].tolist()))
                break
        k0 = k1
    if best is not None:
        i0, j0 = best
        verb, where = _meeting_point(a[i0], b[i0], a[j0], b[j0])
        more = " (and other segment pairs)" if hits > 1 else ""
        raise GeometryError(
            f"contour '{label}' intersects itself: segments {i0} and {j0} {verb} at about "
            f"{_fmt_mm_point(where)} mm{more}"
        )


def _orientation(o: FloatArray, d: FloatArray, q: FloatArray) -> FloatArray:
    """Sign of cross(d, q - o), zero when it is within rounding of zero."""
    w = q - o
    cr = d[:, 0] * w[:, 1] - d[:, 1] * w[:, 0]
    scale = np.hypot(*d.T) * np.hypot(*w.T)
    return np.where(np.abs(cr) <= 1e-12 * scale, 0.0, np.sign(cr))


def _segments_meet(p1: FloatArray, p2: FloatArray, q1: FloatArray, q2: FloatArray, tol: float) -> NDArray[np.bool_]:
    """Row-wise: segments p1-p2 and q1-q2 cross properly or come within ``tol``."""
    dp, dq = p2 - p1, q2 - q1
    o1, o2 = _orientation(p1, dp, q1), _orientation(p1, dp, q2)
    o3, o4 = _orientation(q1, dq, p1), _orientation(q1, dq, p2)
    proper = (o1 * o2 < 0) & (o3 * o4 < 0)
    near = (
        (_point_segment(q1, p1, p2)[0] <= tol)
        | (_point_segment(q2, p1, p2)[0] <= tol)
        | (_point_segment(p1, q1, q2)[0] <= tol)
        | (_point_segment(p2, q1, q2)[0] <= tol)
    )
    return proper | near  # type: ignore[no-any-return]


def _meeting_point(p1: FloatArray, p2: FloatArray, q1: FloatArray, q2: FloatArray) -> tuple[str, FloatArray]:
    """'cross' and the crossing point, or 'touch or overlap' and the nearest endpoint contact."""
    dp, dq = p2 - p1, q2 - q1
    den = dp[0] * dq[1] - dp[1] * dq[0]
    if abs(den) > 1e-12 * math.hypot(*dp) * math.hypot(*dq):
        w = q1 - p1
        t = (w[0] * dq[1] - w[1] * dq[0]) / den
        u = (w[0] * dp[1] - w[1] * dp[0]) / den
        if 0.0 < t < 1.0 and 0.0 < u < 1.0:
            return "cross", p1 + t * dp
    cands = [
        _point_segment(q1[None], p1[None], p2[None]),
        _point_segment(q2[None], p1[None], p2[None]),
        _point_segment(p1[None], q1[None], q2[None]),
        _point_segment(p2[None], q1[None], q2[None]),
    ]
    _, q = min(cands, key=lambda c: float(c[0][0]))
    return "touch or overlap", q[0]


# ============================================================================================
# placement
# ============================================================================================
def _shrunk_workspace(
    workspace_m: tuple[float, float, float, float], margin_m: float
) -> tuple[float, float, float, float]:
    ws = [float(c) for c in workspace_m]
    if len(ws) != 4 or not all(math.isfinite(c) for c in ws) or not (ws[0] < ws[1] and ws[2] < ws[3]):
        raise GeometryError(
            f"workspace must be finite (x_min, x_max, y_min, y_max) with min < max, got {tuple(workspace_m)}"
        )
    if not (math.isfinite(margin_m) and margin_m >= 0.0):
        raise GeometryError(f"margin_m must be finite and >= 0, got {margin_m}")
    box = (ws[0] + margin_m, ws[1] - margin_m, ws[2] + margin_m, ws[3] - margin_m)
    if not (box[0] < box[1] and box[2] < box[3]):
        raise GeometryError(
            f"workspace {_fmt_box(tuple(ws))} has no room left inside a margin of {margin_m * 1e3:.3f} mm"
        )
    return box


def _check_fits(contour: Contour, box: tuple[float, float, float, float]) -> None:
    x0, x1, y0, y1 = contour.bounds
    if x0 < box[0] - _FIT_TOL_M or x1 > box[1] + _FIT_TOL_M or y0 < box[2] - _FIT_TOL_M or y1 > box[3] + _FIT_TOL_M:
        raise GeometryError(
            f"contour '{contour.name}' placed at {_fmt_box((x0, x1, y0, y1))} leaves the workspace with margin "
            f"{_fmt_box(box)}"
        )


def _point(value: ArrayLike, what: str) -> FloatArray:
    q = np.asarray(value, dtype=float).ravel()
    if q.shape != (2,) or not np.all(np.isfinite(q)):
        raise GeometryError(f"{what} must be a finite (x, y) pair in metres, got {value!r}")
    return q


def _fmt_mm_point(q: ArrayLike) -> str:
    x, y = np.asarray(q, dtype=float) * 1e3
    return f"({x:.3f}, {y:.3f})"


def _fmt_box(box: tuple[float, ...]) -> str:
    x0, x1, y0, y1 = (c * 1e3 for c in box)
    return f"x {x0:.3f}..{x1:.3f}, y {y0:.3f}..{y1:.3f} mm"
