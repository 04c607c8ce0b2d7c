"""User contours: CSV/SVG reading, flattening within tolerance, validation, placement."""

from __future__ import annotations

import numpy as np
import pytest

from ddtp.errors import ArgumentError, DataError, GeometryError
from ddtp.geometry.contour import Contour, point_segment_distance
from ddtp.geometry.user_contour import load_part, load_user_contour, place_contour, read_contour, validate_contour

WORKSPACE = (0.0, 0.1, 0.0, 0.1)  # 100 x 100 mm


def _write(tmp_path, name: str, text: str):
    p = tmp_path / name
    p.write_text(text)
    return p


def _svg(body: str, root_attrs: str = "") -> str:
    return f'<svg xmlns="http://www.w3.org/2000/svg" {root_attrs}>\n{body}\n</svg>\n'


def _bezier(ctrl, n: int = 4001) -> np.ndarray:
    ctrl = np.asarray(ctrl, dtype=float)
    t = np.linspace(0.0, 1.0, n)[:, None]
    deg = len(ctrl) - 1
    from math import comb

    return sum(comb(deg, k) * (1 - t) ** (deg - k) * t**k * ctrl[k] for k in range(deg + 1))


def _max_distance(points: np.ndarray, c: Contour) -> float:
    d, _, _ = point_segment_distance(points, c.segment_starts, c.segment_ends)
    return float(d.max())


def _has_vertex(c: Contour, xy) -> bool:
    return bool(np.any(np.all(c.vertices == np.asarray(xy, dtype=float), axis=1)))


# ------------------------------------------------------------------------------------------
# CSV
# ------------------------------------------------------------------------------------------
SQUARE_MM = "x_mm,y_mm\n0,0\n10,0\n10,5\n0,5\n"


def test_csv_in_mm_round_trips_to_metres(tmp_path):
    c = read_contour(_write(tmp_path, "plate.csv", SQUARE_MM), closed=True)
    np.testing.assert_allclose(c.vertices, [[0, 0], [0.010, 0], [0.010, 0.005], [0, 0.005]], rtol=0, atol=1e-15)
    assert c.closed and c.name == "plate"
    assert c.length == pytest.approx(0.030)


def test_csv_um_and_mm_give_the_same_contour(tmp_path):
    mm = read_contour(_write(tmp_path, "a.csv", "x [mm], y [mm]\n0,0\n12.5,0\n12.5,7.25\n"), closed=True)
    um = read_contour(_write(tmp_path, "b.csv", "x_um,y_um\n0,0\n12500,0\n12500,7250\n"), closed=True)
    plain = read_contour(_write(tmp_path, "c.csv", "0 0\n0.0125 0\n0.0125 0.00725\n"), units="m", closed=True)
    np.testing.assert_allclose(um.vertices, mm.vertices, rtol=1e-15, atol=0)
    np.testing.assert_allclose(plain.vertices, mm.vertices, rtol=1e-15, atol=0)


def test_csv_units_missing_or_contradicting_are_refused(tmp_path):
    with pytest.raises(DataError, match="no units"):
        read_contour(_write(tmp_path, "nounits.csv", "x,y\n0,0\n1,0\n1,1\n"))
    with pytest.raises(DataError, match="no units"):
        read_contour(_write(tmp_path, "noheader.csv", "0,0\n1,0\n1,1\n"))
    with pytest.raises(DataError, match="header gives units 'mm' but units='um'"):
        read_contour(_write(tmp_path, "clash.csv", SQUARE_MM), units="um")
    assert read_contour(_write(tmp_path, "agree.csv", SQUARE_MM), units="mm").bounds[1] == pytest.approx(0.010)


def test_csv_bad_rows_are_named(tmp_path):
    with pytest.raises(DataError, match=r"nan\.csv.*line 4: coordinate is NaN or inf"):
        read_contour(_write(tmp_path, "nan.csv", "x_mm,y_mm\n0,0\n1,0\nnan,1\n0,1\n"))
    with pytest.raises(DataError, match="line 3: non-numeric"):
        read_contour(_write(tmp_path, "text.csv", "# part\nx_mm,y_mm\n0,abc\n1,0\n1,1\n"))
    with pytest.raises(DataError, match="line 3: expected 2 columns"):
        read_contour(_write(tmp_path, "one.csv", "x_mm,y_mm\n0,0\n1\n1,1\n"))
    with pytest.raises(DataError, match="line 2: coordinate is NaN or inf"):
        read_contour(_write(tmp_path, "inf.csv", "x_mm,y_mm\ninf,0\n1,0\n1,1\n"))


def test_csv_closedness_comment_repeat_and_override(tmp_path):
    assert read_contour(_write(tmp_path, "c.csv", "# closed: true\n" + SQUARE_MM)).closed
    assert not read_contour(_write(tmp_path, "o.csv", "# closed: false\n" + SQUARE_MM)).closed
    assert not read_contour(_write(tmp_path, "plain.csv", SQUARE_MM)).closed
    rep = read_contour(_write(tmp_path, "rep.csv", SQUARE_MM + "0,0\n"))
    assert rep.closed and len(rep.vertices) == 4  # first == last: closed, the repeat is dropped
    assert not read_contour(_write(tmp_path, "ov.csv", "# closed: true\n" + SQUARE_MM), closed=False).closed
    dup = read_contour(_write(tmp_path, "dup.csv", "x_mm,y_mm\n0,0\n10,0\n10,0\n10,5\n"), closed=True)
    assert len(dup.vertices) == 3  # consecutive duplicate dropped


# ------------------------------------------------------------------------------------------
# validation
# ------------------------------------------------------------------------------------------
def test_bow_tie_is_refused_as_self_intersecting():
    bow = Contour(np.array([[0, 0], [10, 10], [10, 0], [0, 10]]) * 1e-3, closed=True, name="bowtie")
    with pytest.raises(
        GeometryError, match=r"'bowtie' intersects itself: segments 0 and 2 cross at about \(5\.000, 5\.000\) mm"
    ):
        validate_contour(bow)


def test_collinear_closed_contour_is_refused():
    line = Contour(np.array([[0, 0], [1, 1], [2, 2], [3, 3]]) * 1e-3, closed=True, name="line")
    with pytest.raises(GeometryError, match="all 4 points lie on one straight line"):
        validate_contour(line)


def test_touching_folding_and_wrongly_closed_contours_are_refused():
    # open path whose last segment ends on its first segment (a T-contact, no proper crossing)
    t = Contour(np.array([[0, 0], [10, 0], [10, 5], [5, 5], [5, 0]]) * 1e-3, closed=False, name="t")
    with pytest.raises(GeometryError, match=r"segments 0 and 3 touch or overlap at about \(5\.000, 0\.000\) mm"):
        validate_contour(t)
    spike = Contour(np.array([[0, 0], [10, 0], [10, 10], [10, 3], [0, 10]]) * 1e-3, closed=True, name="spike")
    with pytest.raises(GeometryError, match="segments 1 and 2 fold back"):
        validate_contour(spike)
    sq = Contour(np.array([[0, 0], [1, 0], [1, 1], [0, 1]]) * 1e-3, closed=True, name="sq")
    validate_contour(sq, declared_closed=True)  # last and first segments are adjacent: fine
    with pytest.raises(GeometryError, match="declared open but is closed"):
        validate_contour(sq, declared_closed=False)
    loop = Contour(np.array([[0, 0], [1, 0], [1, 1], [0, 0]]) * 1e-3, closed=False, name="loop")
    with pytest.raises(GeometryError, match="ends where it starts"):
        validate_contour(loop)


def test_valid_concave_and_dense_contours_pass():
    ell = np.array([[0, 0], [20, 0], [20, 5], [5, 5], [5, 20], [0, 20]]) * 1e-3
    validate_contour(Contour(ell, closed=True, name="ell"))
    theta = np.linspace(0.0, 2 * np.pi, 20_000, endpoint=False)  # 20k segments, bbox prefilter
    validate_contour(Contour(0.04 * np.c_[np.cos(theta), np.sin(theta)], closed=True, name="circle"))
    s = np.linspace(0.0, 12 * np.pi, 5_000)
    r = 1e-3 + 5e-4 * s
    validate_contour(Contour(np.c_[r * np.cos(s), r * np.sin(s)], closed=False, name="spiral"))


# ------------------------------------------------------------------------------------------
# placement
# ------------------------------------------------------------------------------------------
def test_too_big_contour_is_refused_and_a_fitting_one_is_centred():
    big = Contour(np.array([[0, 0], [0.15, 0], [0.15, 0.02], [0, 0.02]]), closed=True, name="big")
    with pytest.raises(
        GeometryError, match=r"contour 'big' is 150\.000 x 20\.000 mm, workspace with margin is 90\.000 x 90\.000 mm"
    ):
        place_contour(big, WORKSPACE, margin_m=0.005)
    small = Contour(np.array([[-0.3, 0.2], [-0.26, 0.2], [-0.26, 0.23]]), closed=True, name="small")
    placed = place_contour(small, WORKSPACE, margin_m=0.005)
    x0, x1, y0, y1 = placed.bounds
    assert ((x0 + x1) / 2, (y0 + y1) / 2) == pytest.approx((0.05, 0.05), abs=1e-15)
    assert (x1 - x0, y1 - y0) == pytest.approx((0.04, 0.03), abs=1e-15)
    corner = place_contour(small, WORKSPACE, origin_m=(0.01, 0.02))
    assert corner.bounds[0] == pytest.approx(0.01) and corner.bounds[2] == pytest.approx(0.02)
    with pytest.raises(GeometryError, match="leaves the workspace with margin"):
        place_contour(small, WORKSPACE, origin_m=(0.08, 0.0))


def test_load_user_contour_reads_validates_and_places(tmp_path):
    c = load_user_contour(
        _write(tmp_path, "bracket.csv", "# closed: true\n" + SQUARE_MM),
        WORKSPACE,
        centre_m=(0.03, 0.07),
        margin_m=0.005,
    )
    assert c.name == "bracket" and c.closed
    x0, x1, y0, y1 = c.bounds
    assert ((x0 + x1) / 2, (y0 + y1) / 2) == pytest.approx((0.03, 0.07))
    bow = _write(tmp_path, "bow.csv", "x_mm,y_mm\n0,0\n10,10\n10,0\n0,10\n0,0\n")
    with pytest.raises(GeometryError, match="intersects itself"):
        load_user_contour(bow, WORKSPACE, margin_m=0.005)


# ------------------------------------------------------------------------------------------
# SVG
# ------------------------------------------------------------------------------------------
PART_D = "m 10,20 h 30 v 10 c 0,10 -10,20 -20,20 L 10,50 z"


def test_svg_relative_path_hv_and_cubic_bezier(tmp_path):
    # 100 mm over a 200-unit viewBox: one user unit is 0.5 mm
    svg = _svg(f'<g><path id="part" d="{PART_D}"/></g>', 'width="100mm" height="50mm" viewBox="0 0 200 100"')
    tol = 2e-6
    c = read_contour(_write(tmp_path, "part.svg", svg), curve_tolerance_m=tol)
    assert c.closed and c.name == "part"
    np.testing.assert_array_equal(c.vertices[0], [0.005, -0.010])  # m 10,20; y flipped
    assert _has_vertex(c, [0.020, -0.010])  # after h 30
    assert _has_vertex(c, [0.020, -0.015])  # after v 10: down in SVG, so lower y here
    assert _has_vertex(c, [0.010, -0.025])  # Bezier end point kept exactly
    assert c.vertices[-1] == pytest.approx([0.005, -0.025])  # L 10,50, then Z closes
    exact = _bezier([[0.020, -0.015], [0.020, -0.020], [0.015, -0.025], [0.010, -0.025]])
    assert _max_distance(exact, c) <= tol
    coarse = read_contour(tmp_path / "part.svg", curve_tolerance_m=2e-5)
    assert len(coarse.vertices) < len(c.vertices)
    assert _max_distance(exact, coarse) <= 2e-5
    validate_contour(c)


def test_svg_units_default_override_and_ambiguity(tmp_path):
    body = f'<path d="{PART_D}"/>'
    default = read_contour(_write(tmp_path, "mm.svg", _svg(body)))  # user unit = 1 mm
    np.testing.assert_array_equal(default.vertices[0], [0.010, -0.020])
    um = read_contour(tmp_path / "mm.svg", units="um")
    np.testing.assert_allclose(um.vertices[0], [10e-6, -20e-6])
    inch = read_contour(_write(tmp_path, "in.svg", _svg(body, 'width="2in" height="1in" viewBox="0 0 200 100"')))
    np.testing.assert_allclose(inch.vertices[0], [10 * 0.0254 / 100, -20 * 0.0254 / 100])
    with pytest.raises(DataError, match="ambiguous"):
        read_contour(_write(tmp_path, "amb.svg", _svg(body, 'width="100mm" height="50mm"')))


def test_svg_implicit_commands_and_compact_numbers(tmp_path):
    a = read_contour(_write(tmp_path, "a.svg", _svg('<path d="M0,0 10,0 10,10 0,10z"/>')))
    b = read_contour(_write(tmp_path, "b.svg", _svg('<path d="M0 0h10v10h-10z"/>')))
    np.testing.assert_array_equal(a.vertices, b.vertices)
    c = read_contour(_write(tmp_path, "c.svg", _svg('<path d="M-.5.5L1e1-.5.5,10z"/>')))
    np.testing.assert_allclose(c.vertices, [[-0.5e-3, -0.5e-3], [10e-3, 0.5e-3], [0.5e-3, -10e-3]], atol=1e-18)
    assert c.closed


def test_svg_quadratic_smooth_arc_and_transform(tmp_path):
    tol = 1e-6
    q = read_contour(_write(tmp_path, "q.svg", _svg('<path d="M0 0 Q 5 10 10 0 T 20 0"/>')), curve_tolerance_m=tol)
    assert not q.closed
    first = _bezier(np.array([[0, 0], [5, -10], [10, 0]]) * 1e-3)
    second = _bezier(np.array([[10, 0], [15, 10], [20, 0]]) * 1e-3)  # T reflects the control point
    assert _max_distance(first, q) <= tol and _max_distance(second, q) <= tol
    arc = read_contour(
        _write(tmp_path, "arc.svg", _svg('<path d="M 0 0 A 10 10 0 0 1 20 0 Z"/>')), curve_tolerance_m=tol
    )
    r = np.hypot(arc.vertices[:, 0] - 0.010, arc.vertices[:, 1])
    np.testing.assert_allclose(r, 0.010, atol=1e-15)
    assert arc.bounds[3] == pytest.approx(0.010)  # sweep 1 in y-down SVG: the arc bulges up here
    th = np.linspace(0.0, np.pi, 4001)
    assert _max_distance(np.c_[0.010 + 0.010 * np.cos(th), 0.010 * np.sin(th)], arc) <= tol
    # quarter-circle end points: the flags pick the centre (0, 10) or (10, 0) in SVG units
    small = read_contour(
        _write(tmp_path, "small.svg", _svg('<path d="M 0 0 A 10 10 0 0 1 10 10"/>')), curve_tolerance_m=tol
    )
    np.testing.assert_allclose(np.hypot(small.vertices[:, 0], small.vertices[:, 1] + 0.010), 0.010, atol=1e-15)
    assert small.length == pytest.approx(np.pi / 2 * 0.010, rel=1e-4)
    large = read_contour(
        _write(tmp_path, "large.svg", _svg('<path d="M 0 0 A 10 10 0 1 1 10 10"/>')), curve_tolerance_m=tol
    )
    np.testing.assert_allclose(np.hypot(large.vertices[:, 0] - 0.010, large.vertices[:, 1]), 0.010, atol=1e-15)
    assert large.length == pytest.approx(1.5 * np.pi * 0.010, rel=1e-4)
    moved = read_contour(
        _write(tmp_path, "t.svg", _svg('<g transform="translate(10,0) scale(2)"><path d="M1 1 h4 v3 z"/></g>'))
    )
    np.testing.assert_allclose(moved.vertices, [[12e-3, -2e-3], [20e-3, -2e-3], [20e-3, -8e-3]], atol=1e-18)


def test_svg_subpaths_and_several_paths(tmp_path):
    two = _svg('<path id="p" d="M0 0 h10 v10 z M20 0 h10 v10 z"/>')
    with pytest.raises(DataError, match="<path id='p'> has 2 subpaths with an outline, expected one contour per file"):
        read_contour(_write(tmp_path, "two.svg", two))
    stray = read_contour(_write(tmp_path, "stray.svg", _svg('<path d="M5 5 M0 0 h10 v10 z m 3 3"/><path d="M1 1"/>')))
    assert len(stray.vertices) == 3 and stray.closed
    both = _svg('<path id="a" d="M0 0 h10 v10 z"/><path id="b" d="M0 0 h20 v20 z"/>')
    with pytest.raises(DataError, match=r"2 <path> elements with an outline \(ids: a, b\); pass name="):
        read_contour(_write(tmp_path, "both.svg", both))
    b = read_contour(tmp_path / "both.svg", name="b")
    assert b.name == "b" and b.bounds[1] == pytest.approx(0.020)
    with pytest.raises(DataError, match="expected a number"):
        read_contour(_write(tmp_path, "bad.svg", _svg('<path d="M0 0 L 10"/>')))


def test_svg_circle_in_a_rotated_group_of_an_mm_document(tmp_path):
    # 50 mm over a 100-unit viewBox: one user unit is 0.5 mm; the circle's centre turns with the group
    body = '<g transform="rotate(30)"><circle id="disc" cx="40" cy="20" r="10"/></g>'
    tol = 1e-6
    c = read_contour(
        _write(tmp_path, "disc.svg", _svg(body, 'width="50mm" height="50mm" viewBox="0 0 100 100"')),
        curve_tolerance_m=tol,
    )
    assert c.closed and c.name == "disc"
    a = np.radians(30.0)
    centre = 0.5e-3 * np.array([40 * np.cos(a) - 20 * np.sin(a), -(40 * np.sin(a) + 20 * np.cos(a))])
    r = 5e-3
    np.testing.assert_allclose(np.hypot(*(c.vertices - centre).T), r, rtol=0, atol=1e-15)
    n = len(c.vertices)  # four quarter arcs, equally split: a regular n-gon inscribed in the circle
    assert n % 4 == 0 and r * (1 - np.cos(np.pi / n)) <= tol
    assert abs(c.signed_area()) == pytest.approx(n / 2 * r**2 * np.sin(2 * np.pi / n), rel=1e-12)
    assert c.length == pytest.approx(2 * n * r * np.sin(np.pi / n), rel=1e-12)
    validate_contour(c, declared_closed=True)


def test_svg_rounded_rect_rotated_ellipse_polygon_and_polyline(tmp_path):
    body = (
        '<rect id="plate" x="0" y="0" width="40" height="20" rx="5"/>'
        '<ellipse id="lens" cx="60" cy="30" rx="12" ry="4" transform="rotate(25 60 30)"/>'
        '<polygon id="tri" points="0,0 30,0 0,20"/><polyline id="hook" points="0,0 10,0 10,5"/>'
    )
    path = _write(tmp_path, "shapes.svg", _svg(body))  # user unit = 1 mm
    with pytest.raises(DataError, match=r"holds 4 <ellipse>/<polygon>/<polyline>/<rect> elements with an outline"):
        read_contour(path)
    tol = 1e-6
    plate = read_contour(path, name="plate", curve_tolerance_m=tol)
    exact = (40 * 20 - (4 - np.pi) * 5**2) * 1e-6  # corners of radius 5 mm cut off
    arcs = 2 * np.pi * 5e-3  # the polygon is inscribed: it loses at most tol times the arc length
    assert plate.closed and exact - arcs * tol <= abs(plate.signed_area()) <= exact
    assert plate.bounds == pytest.approx((0.0, 0.040, -0.020, 0.0), abs=1e-15)
    lens = read_contour(path, name="lens", curve_tolerance_m=tol)
    b = np.radians(-25.0)  # y flipped: the rotation turns the other way
    d = lens.vertices - [0.060, -0.030]
    u, w = d @ [np.cos(b), np.sin(b)], d @ [-np.sin(b), np.cos(b)]
    np.testing.assert_allclose((u / 0.012) ** 2 + (w / 0.004) ** 2, 1.0, rtol=0, atol=1e-12)
    exact = np.pi * 12e-3 * 4e-3
    assert exact - lens.length * tol <= abs(lens.signed_area()) <= exact
    tri = read_contour(path, name="tri")
    assert tri.closed and abs(tri.signed_area()) == pytest.approx(0.5 * 30e-3 * 20e-3, rel=1e-12)
    hook = read_contour(path, name="hook")
    assert not hook.closed and hook.length == pytest.approx(15e-3, rel=1e-12)


def test_a_part_is_told_apart_from_where_it_is_placed(tmp_path):
    part = _write(tmp_path, "bracket.csv", "# closed: true\n" + SQUARE_MM)
    centred = load_part(part, WORKSPACE, margin_m=0.005)
    assert np.mean(centred.bounds[:2]) == pytest.approx(0.05) and np.mean(centred.bounds[2:]) == pytest.approx(0.05)
    placed = load_part(part, WORKSPACE, margin_m=0.005, centre_m=[0.02, 0.03])
    assert np.mean(placed.bounds[:2]) == pytest.approx(0.02) and np.mean(placed.bounds[2:]) == pytest.approx(0.03)
    with pytest.raises(ArgumentError, match="centre_m.*leaves the workspace"):  # a good part, placed off
        load_part(part, WORKSPACE, margin_m=0.005, centre_m=[0.099, 0.05])
    big = _write(tmp_path, "big.csv", "# closed: true\nx_mm,y_mm\n0,0\n150,0\n150,20\n0,20\n")
    with pytest.raises(DataError, match="big.csv.*150.000 x 20.000 mm") as err:  # the part itself: its file
        load_part(big, WORKSPACE, margin_m=0.005, centre_m=[0.05, 0.05])
    assert str(err.value).count("big.csv") == 1  # named once, not twice
