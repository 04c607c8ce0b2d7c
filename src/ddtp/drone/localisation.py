"""Camera-feature localisation (Sec. 4.3, (4.4)-(4.7)): projection, pose estimate, its covariance,
the quality of position fix q_pos and the feasible set C_free.

Frames: global (x east, y north, z up); drone body (x forward, y left, z up) at position p with
yaw psi, pitch theta, roll phi (ZYX); a forward camera on the body x axis, camera frame (x right,
y down, z forward), pinhole with focal length f (pixels) from the horizontal field of view.

- (4.4) :meth:`Camera.project`: P_im = C_im^c T_c^g(chi) P_g, with visibility (in front of the
  camera, inside the image);
- (4.5) :func:`estimate_pose`: nonlinear least squares over chi = (p, psi, theta, phi) with
  :func:`scipy.optimize.least_squares`;
- (4.6) :func:`pose_covariance`: sigma^2 (J'J)^-1 with J = dP_im/dchi at chi (central differences);
- (4.7) :func:`q_pos` = 1 / sqrt(tr Sigma_p) and :func:`feasible`: q_pos > tau, inside the flight
  box, at least ``min_features`` in view.

The projection and (4.6) are compiled (numba): the flight twin computes Sigma^chi at every vision
fix (20 Hz) and :func:`q_pos_map` at every lattice node.

q_pos uses the trace of the *position* block of Sigma^chi (m^2): the thesis's tr(Sigma^chi) adds
rad^2 to m^2; the position block is the "quality of position fix" its name says.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray

from ddtp.bounds import MISSING, bounded

FloatArray = NDArray[np.float64]


@numba.njit(cache=True)
def rotation(psi: float, theta: float, phi: float) -> FloatArray:  # pragma: no cover - compiled
    """R_gb (body -> global) for yaw psi, pitch theta, roll phi (ZYX): R_z(psi) R_y(theta) R_x(phi)
    multiplied out."""
    r = np.empty((3, 3))
    rotation_into(psi, theta, phi, r)
    return r


@numba.njit(cache=True)
def rotation_into(psi: float, theta: float, phi: float, r: FloatArray) -> None:  # pragma: no cover - compiled
    """:func:`rotation` into a (3, 3) buffer (compiled loops call it per beam without allocating)."""
    cy, sy, cp, sp, cr, sr = np.cos(psi), np.sin(psi), np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    r[0, 0], r[0, 1], r[0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    r[1, 0], r[1, 1], r[1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    r[2, 0], r[2, 1], r[2, 2] = -sp, cp * sr, cp * cr


@dataclass
class Camera:
    """Pinhole camera: resolution (pixels), horizontal field of view, pixel noise sigma; the schema
    of ``drone.camera``."""

    width_px: int = bounded(1280, ge=1)
    height_px: int = bounded(960, ge=1)
    fov_deg: float = bounded(90.0, gt=0.0, le=179.0)
    pixel_sigma: float = bounded(0.5, gt=0.0)

    @property
    def focal_px(self) -> float:
        return 0.5 * self.width_px / np.tan(np.radians(self.fov_deg) / 2)

    def project(self, chi: FloatArray, points_g: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        """(4.4): image coordinates (N, 2) of the features and whether each is visible."""
        pts = np.ascontiguousarray(points_g, dtype=float)
        uv, vis = np.empty((len(pts), 2)), np.empty(len(pts), dtype=np.bool_)
        _project(np.asarray(chi, dtype=float)[:6].copy(), pts, self._intrinsics(), uv, vis)
        return uv, vis

    def _intrinsics(self) -> FloatArray:
        """(f, width, height, pixel sigma): what the compiled kernels read."""
        return np.array([self.focal_px, float(self.width_px), float(self.height_px), self.pixel_sigma])


@numba.njit(cache=True)
def _project(chi, points_g, intrinsics, uv, vis):  # pragma: no cover - compiled
    """(4.4) for one pose, into uv (N, 2) and vis (N,): P_im = C_im^c T_c^g(chi) P_g, visible where in
    front of the camera (depth > 1e-9 m) and inside the image."""
    f, width, height = intrinsics[0], intrinsics[1], intrinsics[2]
    r_gb = rotation(chi[3], chi[4], chi[5])
    for k in range(points_g.shape[0]):
        dx, dy, dz = points_g[k, 0] - chi[0], points_g[k, 1] - chi[1], points_g[k, 2] - chi[2]
        # body coordinates R_gb' d, then camera (x right, y down, z fwd) = (-y_b, -z_b, x_b)
        xb = r_gb[0, 0] * dx + r_gb[1, 0] * dy + r_gb[2, 0] * dz
        yb = r_gb[0, 1] * dx + r_gb[1, 1] * dy + r_gb[2, 1] * dz
        zb = r_gb[0, 2] * dx + r_gb[1, 2] * dy + r_gb[2, 2] * dz
        depth = xb
        safe = depth if depth > 1e-9 else 1.0
        u, v = f * -yb / safe + width / 2, f * -zb / safe + height / 2
        uv[k, 0], uv[k, 1] = u, v
        vis[k] = depth > 1e-9 and u >= 0 and u <= width and v >= 0 and v <= height


@numba.njit(cache=True)
def _pose_covariance(chi, features_g, intrinsics, min_features, step):  # pragma: no cover - compiled
    """(4.6) at chi: (Sigma^chi, features in view, whether observable); J by central differences
    over the visible features, observable if >= ``min_features`` are in view and cond(J'J) <= 1e14."""
    n_all = features_g.shape[0]
    uv, vis = np.empty((n_all, 2)), np.empty(n_all, dtype=np.bool_)
    _project(chi, features_g, intrinsics, uv, vis)
    n = int(vis.sum())
    sigma = np.zeros((6, 6))
    if n < min_features:
        return sigma, n, False
    pts = features_g[vis]
    j = np.empty((2 * n, 6))
    up, dn = np.empty((n, 2)), np.empty((n, 2))
    seen = np.empty(n, dtype=np.bool_)
    for k in range(6):
        c = chi.copy()
        c[k] += step
        _project(c, pts, intrinsics, up, seen)
        c[k] -= 2 * step
        _project(c, pts, intrinsics, dn, seen)
        j[:, k] = ((up - dn) / (2 * step)).ravel()
    jtj = j.T @ j
    s = np.linalg.svd(jtj)[1]
    if s[0] > 1e14 * s[-1]:
        return sigma, n, False
    return intrinsics[3] ** 2 * np.linalg.inv(jtj), n, True


def wall_features(
    x_range: tuple[float, float],
    z_range: tuple[float, float],
    y_wall: float,
    nx: int,
    nz: int,
    jitter_m: float = 0.0,
    seed: int = 0,
) -> FloatArray:
    """Features on the wall plane y = y_wall (Fig. 4.1): an nx x nz grid, optionally jittered."""
    xs, zs = np.linspace(*x_range, nx), np.linspace(*z_range, nz)
    xx, zz = np.meshgrid(xs, zs)
    pts = np.column_stack([xx.ravel(), np.full(xx.size, y_wall), zz.ravel()])
    if jitter_m > 0:
        rng = np.random.default_rng(seed)
        pts[:, [0, 2]] += rng.uniform(-jitter_m, jitter_m, size=(len(pts), 2))
    return pts


def pose_covariance(
    camera: Camera, chi: FloatArray, features_g: FloatArray, min_features: int = 4, step: float = 1e-6
) -> tuple[FloatArray | None, int]:
    """(4.6): Sigma^chi = sigma^2 (J'J)^-1 at the true pose, J = dP_im/dchi by central differences
    (``step``) over the features in view; None if fewer than ``min_features`` or J'J is singular."""
    sigma, n, ok = _pose_covariance(
        np.asarray(chi, dtype=float)[:6].copy(),
        np.ascontiguousarray(features_g, dtype=float),
        camera._intrinsics(),
        int(min_features),
        float(step),
    )
    return (sigma if ok else None), int(n)


def q_pos(sigma: FloatArray | None) -> float:
    """Quality of position fix 1 / sqrt(tr Sigma_p) (1/m); 0 where the pose is not observable."""
    if sigma is None:
        return 0.0
    return float(1.0 / np.sqrt(np.trace(sigma[:3, :3])))


def estimate_pose(
    camera: Camera, measured_uv: FloatArray, features_g: FloatArray, chi0: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """(4.5): chi_hat = argmin sum ||P_im(chi) - measured||^2, and sigma^2 (J'J)^-1 at chi_hat."""

    def residual(chi: FloatArray) -> FloatArray:
        uv, _ = camera.project(chi, features_g)
        return (uv - measured_uv).ravel()

    import scipy.optimize  # here: ddtp.config imports this module for its settings, every stage at start

    sol = scipy.optimize.least_squares(residual, np.asarray(chi0, dtype=float), method="lm", x_scale="jac")
    j = sol.jac
    return sol.x, camera.pixel_sigma**2 * np.linalg.inv(j.T @ j)


@dataclass
class FlightBox:
    """Position constraints of C: the box the drone may fly in (m); the schema of
    ``drone.localisation.box`` (each a range [lo, hi])."""

    x: tuple[float, float] = bounded(MISSING, increasing=True)
    y: tuple[float, float] = bounded(MISSING, increasing=True)
    z: tuple[float, float] = bounded(MISSING, increasing=True)

    def contains(self, p: FloatArray) -> bool:
        return bool(
            self.x[0] <= p[0] <= self.x[1] and self.y[0] <= p[1] <= self.y[1] and self.z[0] <= p[2] <= self.z[1]
        )


def feasible(
    camera: Camera, chi: FloatArray, features_g: FloatArray, box: FlightBox, tau: float, min_features: int
) -> bool:
    """chi in C_free (4.7): inside the box, enough features in view, q_pos above tau."""
    if not box.contains(np.asarray(chi[:3])):
        return False
    sigma, _ = pose_covariance(camera, chi, features_g, min_features)
    return q_pos(sigma) > tau


def q_pos_map(
    camera: Camera, features_g: FloatArray, xs: FloatArray, ys: FloatArray, z: float, yaw: float, min_features: int = 4
) -> tuple[FloatArray, FloatArray]:
    """q_pos (len(ys), len(xs)) over a horizontal grid at height z and yaw (Fig. 4.5, right), and
    Sigma^chi (len(ys), len(xs), 6, 6) there (1e6 * identity where the pose is not observable)."""
    q = np.zeros((len(ys), len(xs)))
    sig = np.zeros((len(ys), len(xs), 6, 6))
    for i, y in enumerate(ys):
        for j, x in enumerate(xs):
            s, _ = pose_covariance(camera, np.array([x, y, z, yaw, 0.0, 0.0]), features_g, min_features)
            q[i, j] = q_pos(s)
            sig[i, j] = s if s is not None else np.eye(6) * 1e6
    return q, sig
