"""Target geometries Xi(s) as arc-length-parameterised curves, with exact point-to-curve distance.

A :class:`Contour` is a dense polyline (vertices kept exactly, so corners stay sharp) with its
cumulative arc length ``s``.  Distances are exact point-to-segment distances on that polyline,
never nearest-vertex approximations.  Everything later in the pipeline measures with these:

- the deviation d(s, gamma) of (2.2), :meth:`Contour.deviation_along`;
- the distance of each output sample to the target, min_s ||gamma_i - Xi(s)||, used by the
  normalised norms L1, L2, L_inf of (2.11), :func:`deviation_norms`.

Units are metres throughout.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ddtp.errors import GeometryError

FloatArray = NDArray[np.float64]

_CHUNK_PAIRS = 2_000_000  # point-segment pairs evaluated per numpy chunk


def point_segment_distance(
    points: ArrayLike, a: ArrayLike, b: ArrayLike
) -> tuple[FloatArray, NDArray[np.intp], FloatArray]:
    """Exact distance from each point to the nearest of a set of segments.

    Parameters
    ----------
    points : (m, 2) array
        Query points.
    a, b : (k, 2) arrays
        Segment start and end points.

    Returns
    -------
    distance : (m,) array
        min over segments of the Euclidean distance to the segment.
    segment : (m,) int array
        Index of the nearest segment.
    t : (m,) array
        Position of the closest point on that segment, in [0, 1].
    """
    p = np.atleast_2d(np.asarray(points, dtype=float))
    a = np.atleast_2d(np.asarray(a, dtype=float))
    b = np.atleast_2d(np.asarray(b, dtype=float))
    ab = b - a
    len2 = np.einsum("ij,ij->i", ab, ab)
    len2_safe = np.where(len2 > 0.0, len2, 1.0)
    m, k = len(p), len(a)
    dist = np.empty(m)
    seg = np.empty(m, dtype=np.intp)
    tpar = np.empty(m)
    step = max(1, _CHUNK_PAIRS // max(k, 1))
    for lo in range(0, m, step):
        hi = min(m, lo + step)
        ap = p[lo:hi, None, :] - a[None, :, :]  # (c, k, 2)
        t = np.einsum("ckj,kj->ck", ap, ab) / len2_safe
        t = np.clip(np.where(len2 > 0.0, t, 0.0), 0.0, 1.0)
        diff = ap - t[..., None] * ab[None, :, :]
        d2 = np.einsum("ckj,ckj->ck", diff, diff)
        j = np.argmin(d2, axis=1)
        rows = np.arange(hi - lo)
        dist[lo:hi] = np.sqrt(d2[rows, j])
        seg[lo:hi] = j
        tpar[lo:hi] = t[rows, j]
    return dist, seg, tpar


@dataclass(frozen=True)
class Contour:
    """A planar curve Xi: [0, S] -> R^2 given by a dense polyline.

    Parameters
    ----------
    vertices : (n, 2) array
        Polyline vertices in metres.  For a closed contour the last vertex is *not* repeated;
        the closing segment from the last to the first vertex is implied.
    closed : bool
        Whether the contour is closed (a part outline) or open (a spiral).
    name : str
        Identifier, e.g. ``letter_r`` or ``airfoil``.
    """

    vertices: FloatArray
    closed: bool
    name: str = "contour"

    def __post_init__(self) -> None:
        v = np.asarray(self.vertices, dtype=float)
        if v.ndim != 2 or v.shape[1] != 2:
            raise GeometryError(f"contour '{self.name}': vertices must have shape (n, 2), got {v.shape}")
        if not np.all(np.isfinite(v)):
            raise GeometryError(f"contour '{self.name}': vertices hold NaN or inf")
        if self.closed and len(v) > 1 and np.allclose(v[0], v[-1]):
            v = v[:-1]
        # drop repeated consecutive vertices: a zero-length segment has no tangent
        keep = np.ones(len(v), dtype=bool)
        keep[1:] = np.any(np.abs(np.diff(v, axis=0)) > 0.0, axis=1)
        v = v[keep]
        need = 3 if self.closed else 2
        if len(v) < need:
            raise GeometryError(f"contour '{self.name}': needs at least {need} distinct points, got {len(v)}")
        object.__setattr__(self, "vertices", v)
        seg = np.diff(self._loop(), axis=0)
        lengths = np.hypot(seg[:, 0], seg[:, 1])
        if lengths.sum() <= 0.0:
            raise GeometryError(f"contour '{self.name}': has zero length")
        object.__setattr__(self, "_seg_len", lengths)
        object.__setattr__(self, "_s", np.concatenate([[0.0], np.cumsum(lengths)]))

    # ----------------------------------------------------------------------------------------
    def _loop(self) -> FloatArray:
        """Vertices with the first repeated at the end for a closed contour."""
        v = self.vertices
        return np.vstack([v, v[:1]]) if self.closed else v

    @property
    def segment_starts(self) -> FloatArray:
        return self._loop()[:-1]

    @property
    def segment_ends(self) -> FloatArray:
        return self._loop()[1:]

    @property
    def s_vertices(self) -> FloatArray:
        """Arc length at each vertex of :meth:`_loop` (length n+1 when closed), metres."""
        return self._s  # type: ignore[attr-defined,no-any-return]

    @property
    def length(self) -> float:
        """Total path length S in metres (the perimeter for a closed contour)."""
        return float(self._s[-1])  # type: ignore[attr-defined]

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) in metres."""
        v = self.vertices
        return float(v[:, 0].min()), float(v[:, 0].max()), float(v[:, 1].min()), float(v[:, 1].max())

    # ----------------------------------------------------------------------------------------
    def point_at(self, s: ArrayLike) -> FloatArray:
        """Xi(s): points at arc length ``s`` (metres), shape ``s.shape + (2,)``.

        For a closed contour ``s`` wraps modulo S; for an open one it is clipped to [0, S].
        """
        s_arr = np.asarray(s, dtype=float)
        loop = self._loop()
        sv = self.s_vertices
        if self.closed:
            s_arr = np.mod(s_arr, self.length)  # Xi(S) = Xi(0) on a closed contour
        else:
            s_arr = np.clip(s_arr, 0.0, self.length)
        x = np.interp(s_arr, sv, loop[:, 0])
        y = np.interp(s_arr, sv, loop[:, 1])
        return np.stack([x, y], axis=-1)

    def tangent_at(self, s: ArrayLike) -> FloatArray:
        """Unit tangent dXi/ds of the segment containing ``s``, shape ``s.shape + (2,)``."""
        s_arr = np.asarray(s, dtype=float)
        if self.closed:
            s_arr = np.mod(s_arr, self.length)
        s_arr = np.clip(s_arr, 0.0, self.length)
        idx = np.clip(np.searchsorted(self.s_vertices, s_arr, side="right") - 1, 0, len(self._seg_len) - 1)  # type: ignore[attr-defined]
        seg = self.segment_ends[idx] - self.segment_starts[idx]
        return seg / self._seg_len[idx][..., None]  # type: ignore[attr-defined,no-any-return]

    def sample(self, n: int) -> tuple[FloatArray, FloatArray]:
        """N points equally spaced in arc length: s_k = k S/(N-1), Xi_k = Xi(s_k) (Sec. 2.4)."""
        if n < 2:
            raise GeometryError(f"contour '{self.name}': cannot sample fewer than 2 points, got {n}")
        s = np.linspace(0.0, self.length, n)
        return s, self.point_at(s)

    # ----------------------------------------------------------------------------------------
    def project(self, points: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """Exact projection of points onto the curve.

        Returns
        -------
        distance : (m,) array
            min_s ||p - Xi(s)||, metres.
        s : (m,) array
            Arc length of the closest point on the curve, metres.
        """
        d, j, t = point_segment_distance(points, self.segment_starts, self.segment_ends)
        s = self.s_vertices[j] + t * self._seg_len[j]  # type: ignore[attr-defined]
        return d, s

    def distance(self, points: ArrayLike) -> FloatArray:
        """min_s ||p - Xi(s)|| for each point, metres (the summand of (2.11))."""
        return self.project(points)[0]

    def deviation_along(self, gamma: ArrayLike, s: ArrayLike) -> FloatArray:
        """The deviation d(s, gamma) = min_t ||Xi(s) - gamma(t)|| of (2.2).

        The output trajectory ``gamma`` (M, 2) is taken as the polyline through its samples.
        """
        g = np.atleast_2d(np.asarray(gamma, dtype=float))
        q = self.point_at(np.asarray(s, dtype=float).ravel())
        if len(g) == 1:
            return np.hypot(*(q - g[0]).T)
        d, _, _ = point_segment_distance(q, g[:-1], g[1:])
        return d

    # ----------------------------------------------------------------------------------------
    def transformed(self, scale: float = 1.0, offset: ArrayLike = (0.0, 0.0), name: str | None = None) -> Contour:
        """Scaled about the origin, then translated by ``offset`` (metres)."""
        v = self.vertices * float(scale) + np.asarray(offset, dtype=float)
        return Contour(v, self.closed, name or self.name)

    def centred_at(self, centre: ArrayLike) -> Contour:
        """Translated so that its bounding-box centre lies at ``centre``."""
        x0, x1, y0, y1 = self.bounds
        c = np.asarray(centre, dtype=float)
        return self.transformed(offset=c - np.array([(x0 + x1) / 2, (y0 + y1) / 2]))

    def densified(self, max_spacing: float) -> Contour:
        """Insert vertices so that no segment is longer than ``max_spacing``; corners are kept."""
        loop = self._loop()
        out = [loop[:1]]
        for a, b, length in zip(loop[:-1], loop[1:], self._seg_len):  # type: ignore[attr-defined]
            k = max(1, int(np.ceil(length / max_spacing)))
            t = np.arange(1, k + 1)[:, None] / k
            out.append(a + t * (b - a))
        v = np.vstack(out)
        if self.closed:
            v = v[:-1]
        return Contour(v, self.closed, self.name)

    def signed_area(self) -> float:
        """Shoelace area, positive for counter-clockwise closed contours (m^2)."""
        v = self.vertices
        return 0.5 * float(np.sum(v[:, 0] * np.roll(v[:, 1], -1) - np.roll(v[:, 0], -1) * v[:, 1]))


@dataclass(frozen=True)
class DeviationNorms:
    """The normalised deviation norms (2.11) of an output trajectory, metres."""

    L1: float
    L2: float
    Linf: float

    def as_um(self) -> dict[str, float]:
        return {"L1_um": self.L1 * 1e6, "L2_um": self.L2 * 1e6, "Linf_um": self.Linf * 1e6}


def deviation_norms(contour: Contour, gamma: ArrayLike) -> DeviationNorms:
    """L1 (2.11a), L2 (2.11b) and L_inf (2.11c) of the output samples gamma_i w.r.t. Xi.

    Parameters
    ----------
    contour
        The target geometry Xi.
    gamma : (M, 2) array
        Output samples in metres.
    """
    d = contour.distance(gamma)
    return DeviationNorms(L1=float(d.mean()), L2=float(np.sqrt(np.mean(d**2))), Linf=float(d.max()))


def pooled_l2(contours: Mapping[str, Contour], outputs: Mapping[str, ArrayLike]) -> float:
    """L2 (2.11b) over several shapes at once: sqrt(sum of d^2 / number of samples) over every output
    sample of every shape (``outputs[name]`` against ``contours[name]``), metres."""
    sq = np.concatenate([contours[n].distance(g) ** 2 for n, g in outputs.items()])
    return float(np.sqrt(sq.mean()))
