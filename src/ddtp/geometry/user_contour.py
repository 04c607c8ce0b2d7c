"""User-supplied part contours: read a CSV or SVG outline, validate it, place it in the workspace.

A user brings one contour per file:

- **CSV**: two columns x, y.  The units come from the header (``x_mm,y_mm``, ``x_um,y_um``,
  ``x_m,y_m``, ``x [mm]``, ``x (mm)``) or from ``units=``; a comment line ``# closed: true``
  may declare the contour closed.  Lines starting with ``#`` are comments.
- **SVG**: one outline, a ``<path>`` or a basic shape (``<rect>``, ``<circle>``, ``<ellipse>``,
  ``<polygon>``, ``<polyline>``, ``<line>``).  `svgelements` reads the path data, the shapes, the
  ``transform`` of each element and its groups, ``<use>`` references and ``display: none``.  This
  module sizes the root's user unit (its ``width``/``height`` and ``viewBox``, or ``units=``),
  flattens Bezier curves and elliptical arcs by uniform subdivision with an a-priori bound on the
  chord error (||f - chord|| <= h^2/8 max||f''||, so every point of the exact curve lies within
  ``curve_tolerance_m`` of the polyline) and flips the y axis (SVG y points down, contour y up).

Vertices are kept exactly (corners stay sharp); consecutive duplicates are dropped.
:func:`validate_contour` refuses degenerate and self-intersecting contours (`shapely` finds the
segment pairs that meet), :func:`place_contour` moves a contour into the workspace and
:func:`load_user_contour` does all three.  Units are metres throughout.
"""

from __future__ import annotations

import io
import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
import svgelements as se
from numpy.typing import ArrayLike, NDArray

from ddtp.errors import ArgumentError, DataError, GeometryError
from ddtp.geometry.contour import Contour

FloatArray = NDArray[np.float64]

UNITS_M = {"m": 1.0, "mm": 1e-3, "um": 1e-6, "µm": 1e-6, "μm": 1e-6}  # micro sign and greek mu
# CSS lengths of the root's width/height.  Ours, not svgelements': it converts mm with 0.0393701 in/mm.
CSS_UNITS_M = {"mm": 1e-3, "cm": 1e-2, "q": 0.25e-3, "in": 0.0254, "pt": 0.0254 / 72.0, "pc": 0.0254 / 6.0, "px": 0.0254 / 96.0}  # fmt: skip
SVG_DEFAULT_UNITS = "mm"  # one SVG user unit, unless the root's width/height + viewBox say otherwise
DUPLICATE_TOL_M = 1e-12  # consecutive points closer than this are one point
MAX_POINTS_PER_CURVE = 200_000
_REL_EPS = 1e-9  # relative tolerance for collinearity, zero area and touching segments
_FIT_TOL_M = 1e-12

_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")
_CSS_LENGTH = re.compile(rf"^\s*({_NUMBER.pattern})\s*([a-zA-Z%]*)\s*$")
_CLOSED_COMMENT = re.compile(r"^#\s*closed\s*[:=]\s*(\S*)\s*$", re.IGNORECASE)
_HEADER_CELL = re.compile(r"^([xy])\s*(?:_\s*([^\s\[\]()]+)|\[\s*([^\]]*?)\s*\]|\(\s*([^)]*?)\s*\))?$", re.IGNORECASE)
_ROOT_SIZING = ("width", "height", "viewBox", "preserveAspectRatio")  # read here, hidden from svgelements
_NOT_DRAWN = ("mask", "marker", "symbol")  # containers svgelements would draw; it skips defs/clipPath/pattern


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
        A ``.csv`` / ``.txt`` file (two columns x, y) or an ``.svg`` file (one outline).
    units
        ``"m"``, ``"mm"`` or ``"um"``.  CSV: required unless the header names the units (and
        must agree with it).  SVG: the size of one user unit, overriding the document's
        ``width``/``height``/``viewBox`` and the default of 1 user unit = 1 mm.
    closed
        Overrides the file: the ``# closed:`` comment or first point == last point (CSV), a
        ``Z`` command or a closed shape (SVG).
    name
        Contour name, default the file stem.  SVG: also selects the element with this id.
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
    adjacent to the first); a closed contour encloses a non-negligible area.  "Touch" means
    within 1e-9 of the contour's extent (at most half the shortest segment).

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
    tol = min(_REL_EPS * extent, 0.5 * float(np.hypot(*(b - a).T).min()))
    segments = shapely.linestrings(np.stack([a, b], axis=1))
    _check_fold_backs(a, b, segments, contour.closed, tol, label)
    _check_crossings(segments, contour.closed, tol, label)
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
    margin_m: float,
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


def load_part(
    path: str | Path,
    workspace_m: tuple[float, float, float, float],
    *,
    units: str | None = None,
    closed: bool | None = None,
    margin_m: float,
    centre_m: ArrayLike | None = None,
) -> Contour:
    """A user's part (:func:`load_user_contour`), first checked centred in the workspace, so that what
    is wrong with the part itself is told apart from where it is placed.

    Raises
    ------
    DataError
        The part itself is unreadable, degenerate or too big for the workspace (names ``path``).
    ArgumentError
        ``centre_m`` places a valid part (partly) outside the workspace (names ``centre_m``).
    """
    args = {"units": units, "closed": closed, "margin_m": margin_m}
    try:
        part = load_user_contour(path, workspace_m, **args)
    except GeometryError as exc:
        raise DataError(path, str(exc).removeprefix(f"file '{path}': ")) from exc
    if centre_m is None:
        return part
    try:
        return load_user_contour(path, workspace_m, centre_m=tuple(centre_m), **args)
    except GeometryError as exc:
        raise ArgumentError("centre_m", str(exc)) from exc


# ============================================================================================
# CSV
# ============================================================================================
def _read_csv(p: Path, units: str | None, closed: bool | None) -> tuple[FloatArray, bool]:
    """Vertices in metres and closedness from a two-column CSV file."""
    try:
        text = p.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise DataError(p, f"cannot be read as UTF-8 text ({exc.__class__.__name__})") from exc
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


def _is_float(cell: str) -> bool:
    try:
        float(cell)
    except ValueError:
        return False
    return True


def _parse_bool(p: Path, value: str, lineno: int) -> bool:
    v = value.lower()
    if v in ("true", "yes", "1", "false", "no", "0"):
        return v in ("true", "yes", "1")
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
# SVG: svgelements reads the drawing; here the root's units, subpaths and flattening
# ============================================================================================
@dataclass
class _Subpath:
    """A Move and the svgelements segments drawn from it, in the element's own user units."""

    start: se.Point
    segments: list[se.PathSegment] = field(default_factory=list)
    closed: bool = False

    def points(self) -> list[se.Point]:
        """Start, control and end points (arcs: end points)."""
        ctrl = [[s.end] if isinstance(s, se.Arc | se.Linear) else list(s)[1:] for s in self.segments]
        return [self.start, *(q for c in ctrl for q in c)]


def _read_svg(p: Path, units: str | None, closed: bool | None, name: str | None, tol: float) -> tuple[FloatArray, bool]:
    """Vertices in metres (y up) and closedness from the one outline of an SVG."""
    try:
        tree = ET.parse(p)
    except (ET.ParseError, OSError) as exc:
        raise DataError(p, f"is not well-formed SVG/XML ({exc})") from exc
    root = tree.getroot()
    if _local(root.tag) != "svg":
        raise DataError(p, f"root element is <{_local(root.tag)}>, expected <svg>")
    if root.get("transform"):
        raise DataError(p, "a transform on the root <svg> is unsupported (move it to a <g>)")
    doc = _document_matrix(p, root, units)
    box = _view_box(p, root)
    for attr in _ROOT_SIZING:  # svgelements then reports the root's user units, exactly; a viewBox
        root.attrib.pop(attr, None)  # of the same size at the origin keeps what percentages refer to
    if box:
        root.attrib.update(width=repr(box[2]), height=repr(box[3]), viewBox=f"0 0 {box[2]!r} {box[3]!r}")
    for parent in list(root.iter()):
        for child in [c for c in parent if _local(c.tag) in _NOT_DRAWN]:
            parent.remove(child)
    buf = io.BytesIO()
    tree.write(buf)
    buf.seek(0)
    try:
        drawing = se.SVG.parse(buf, reify=False, on_error="raise")
    except ValueError as exc:
        raise DataError(p, _bad_path_data(root)) from exc
    found = []
    for k, elem in enumerate((e for e in drawing.elements() if isinstance(e, se.Shape)), start=1):
        tag, pid = elem.values.get("tag", "path"), elem.id or f"#{k}"
        t = elem.transform
        matrix = doc @ np.array([[t.a, t.c, t.e], [t.b, t.d, t.f], [0.0, 0.0, 1.0]])
        what = f"<{tag} id='{pid}'>"
        real = [s for s in _subpaths(p, what, elem) if not _is_degenerate(s, matrix)]
        found.append((what, tag, pid, elem.id, real, matrix))
    if not found:
        raise DataError(p, "holds no <path> element or shape (expected one <path d=...> with the contour)")
    chosen = [q for q in found if name is not None and q[3] == name]  # (what, tag, pid, id, subpaths, matrix)
    if not chosen:
        chosen = [q for q in found if q[4]]
        if not chosen:
            raise DataError(p, "holds no <path> with a non-degenerate outline")
        if len(chosen) > 1:
            ids = ", ".join(q[2] for q in chosen)
            tags = "/".join(sorted({f"<{q[1]}>" for q in chosen}))
            hint = f" (name={name!r} matches no id)" if name is not None else ""
            raise DataError(
                p,
                f"holds {len(chosen)} {tags} elements with an outline (ids: {ids}); pass name= to select one by id{hint}",
            )
    what, _, _, _, real, matrix = chosen[0]
    if not real:
        raise DataError(p, f"{what} has no non-degenerate outline")
    if len(real) > 1:
        raise DataError(p, f"{what} has {len(real)} subpaths with an outline, expected one contour per file")
    return _flatten(p, what, real[0], matrix, tol), real[0].closed if closed is None else closed


def _local(tag: object) -> str:
    """Tag name without its XML namespace."""
    return tag.rsplit("}", 1)[-1] if isinstance(tag, str) else ""


def _bad_path_data(root: ET.Element) -> str:
    """svgelements refuses malformed path data without saying where: name the first bad <path>."""
    for k, elem in enumerate((e for e in root.iter() if _local(e.tag) == "path"), start=1):
        try:
            se.Path(elem.get("d") or "")
        except ValueError:
            return f"<path id='{elem.get('id') or f'#{k}'}'>: malformed path data (expected a number or flag)"
    return "malformed SVG: svgelements refused it (expected a number or flag in an attribute)"


def _subpaths(p: Path, what: str, elem: se.Shape) -> list[_Subpath]:
    """Split an element's segments at each Move, and after a Z that drawing goes on from."""
    out: list[_Subpath] = []
    for seg in elem.segments(transformed=False):
        if isinstance(seg, se.Move):
            out.append(_Subpath(seg.end))
            continue
        if not out or seg.start is None:
            raise DataError(p, f"{what}: path data must start with a moveto (M or m)")
        if out[-1].closed:  # drawing after Z without M starts a new subpath at the old start
            out.append(_Subpath(seg.start))
        out[-1].segments.append(seg)
        out[-1].closed = isinstance(seg, se.Close)
    return out


def _apply(matrix: FloatArray, pts: ArrayLike | list[se.Point]) -> FloatArray:
    """Points (an (n, 2) array or svgelements Points) mapped by a 3x3 affine matrix."""
    q = np.atleast_2d(np.asarray(pts if isinstance(pts, np.ndarray) else [(q.x, q.y) for q in pts], dtype=float))
    return q @ matrix[:2, :2].T + matrix[:2, 2]


def _is_degenerate(sub: _Subpath, matrix: FloatArray) -> bool:
    """True if the subpath has zero length: all its points coincide (a stray ``M x,y``)."""
    pts = _apply(matrix, sub.points())
    return bool(np.all(np.hypot(*(pts - pts[0]).T) <= DUPLICATE_TOL_M))


def _flatten(p: Path, what: str, sub: _Subpath, matrix: FloatArray, tol: float) -> FloatArray:
    """Polyline of a subpath in metres; Bezier curves and arcs within ``tol`` of the exact curve.

    Bezier of degree d: max||B''|| <= d (d - 1) max_i ||Delta^2 P_i||.  Arc (svgelements samples it
    uniformly in the ellipse parameter): ||f''|| <= max(rx, ry) ||matrix||_2, with at least one
    point per quarter turn.
    """
    out = [_apply(matrix, [sub.start])]
    for seg in sub.segments:
        if isinstance(seg, se.QuadraticBezier | se.CubicBezier):
            ctrl = _apply(matrix, list(seg))
            deg = len(ctrl) - 1
            bound = deg * (deg - 1) * float(np.hypot(*(ctrl[:-2] - 2.0 * ctrl[1:-1] + ctrl[2:]).T).max())
            n = max(1, math.ceil(math.sqrt(bound / (8.0 * tol))))
        elif isinstance(seg, se.Arc) and seg.sweep != 0.0:  # sweep 0: a zero radius, a straight line
            r_max = max(seg.rx, seg.ry) * float(np.linalg.norm(matrix[:2, :2], 2))  # bounds ||f''||, metres
            h = math.sqrt(8.0 * tol / r_max) if r_max > 0.0 else math.inf
            n = max(1, math.ceil(abs(seg.sweep) / (math.pi / 2)), math.ceil(abs(seg.sweep) / h))
        else:
            out.append(_apply(matrix, [seg.end]))
            continue
        if n > MAX_POINTS_PER_CURVE:
            raise DataError(
                p, f"{what}: a curve needs {n} points for curve_tolerance_m={tol:g}; use a larger tolerance"
            )
        pts = _apply(matrix, seg.npoint(np.arange(1, n + 1) / n))
        pts[-1] = _apply(matrix, [seg.end])[0]
        out.append(pts)
    return np.vstack(out)


def _document_matrix(p: Path, root: ET.Element, units: str | None) -> FloatArray:
    """3x3 affine map from root user units to metres with y up."""
    flip = np.diag([1.0, -1.0, 1.0])
    if units is not None:
        s = UNITS_M[_check_units(p, units)]
        return flip @ np.diag([s, s, 1.0])
    width, height = _css_length(p, root, "width"), _css_length(p, root, "height")
    box = _view_box(p, root)
    if width is not None and height is not None and box:
        return flip @ _viewbox_matrix(p, root, box, width, height)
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


def _view_box(p: Path, root: ET.Element) -> list[float] | None:
    """The root's viewBox (min-x, min-y, width, height), None when absent."""
    raw = root.get("viewBox")
    if not raw:
        return None
    nums = [float(v) for v in _NUMBER.findall(raw)]
    if len(nums) != 4 or not (nums[2] > 0 and nums[3] > 0):
        raise DataError(p, f"root viewBox={raw!r}: expected 'min-x min-y width height' with positive sizes")
    return nums


def _viewbox_matrix(p: Path, root: ET.Element, box: list[float], width: float, height: float) -> FloatArray:
    """User units -> metres (y down) from viewBox, width, height and preserveAspectRatio."""
    vx, vy, vw, vh = box
    par = (root.get("preserveAspectRatio") or "xMidYMid meet").split()
    align = par[0] if par else "xMidYMid"
    if align == "none":
        sx, sy, tx, ty = width / vw, height / vh, 0.0, 0.0
    else:
        fractions = {"Min": 0.0, "Mid": 0.5, "Max": 1.0}
        if len(align) != 8 or align[1:4] not in fractions or align[5:8] not in fractions:
            raise DataError(p, f"root preserveAspectRatio={root.get('preserveAspectRatio')!r} not understood")
        sx = sy = (max if len(par) > 1 and par[1] == "slice" else min)(width / vw, height / vh)
        tx = fractions[align[1:4]] * (width - vw * sx)
        ty = fractions[align[5:8]] * (height - vh * sy)
    return np.array([[sx, 0.0, tx - vx * sx], [0.0, sy, ty - vy * sy], [0.0, 0.0, 1.0]])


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


def _check_fold_backs(a: FloatArray, b: FloatArray, segs: NDArray, closed: bool, tol: float, label: str) -> None:
    """Adjacent segments must not run back over each other (a 180-degree spike): the far end of
    either may not lie within ``tol`` of the other."""
    i = np.arange(len(a) if closed else len(a) - 1)
    j = (i + 1) % len(a)
    bad = np.flatnonzero(
        shapely.dwithin(shapely.points(b[j]), segs[i], tol) | shapely.dwithin(shapely.points(a[i]), segs[j], tol)
    )
    if len(bad):
        k = int(bad[0])
        raise GeometryError(
            f"contour '{label}': segments {k} and {int(j[k])} fold back on each other at vertex "
            f"{int(j[k])} {_fmt_mm_point(b[k])} mm"
        )


def _check_crossings(segs: NDArray, closed: bool, tol: float, label: str) -> None:
    """No two non-adjacent segments may cross, touch or overlap (come within ``tol``); an R-tree
    of the segments gives the candidate pairs, the first pair (by segment index) is reported."""
    m = len(segs)
    i, j = shapely.STRtree(segs).query(segs, predicate="dwithin", distance=tol)
    gap = np.abs(i - j)
    hit = (i < j) & (gap != 1) & ~(closed & (gap == m - 1))
    if not hit.any():
        return
    i, j = i[hit], j[hit]
    k = int(np.lexsort((j, i))[0])
    si, sj = segs[i[k]], segs[j[k]]
    if shapely.crosses(si, sj):
        verb, where = "cross", shapely.get_coordinates(shapely.intersection(si, sj))[0]
    else:
        verb, where = "touch or overlap", shapely.get_coordinates(shapely.shortest_line(si, sj))[0]
    more = " (and other segment pairs)" if len(i) > 1 else ""
    raise GeometryError(
        f"contour '{label}' intersects itself: segments {i[k]} and {j[k]} {verb} at about "
        f"{_fmt_mm_point(where)} mm{more}"
    )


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
