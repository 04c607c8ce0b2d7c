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

q_pos uses the trace of the *position* block of Sigma^chi (m^2): the thesis's tr(Sigma^chi) adds
rad^2 to m^2; the position block is the "quality of position fix" its name says.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.optimize
from numpy.typing import NDArray

from ddtp.bounds import MISSING, bounded

FloatArray = NDArray[np.float64]
# body (x fwd, y left, z up) -> camera (x right, y down, z fwd)
_R_CB = np.array([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])


def rotation(psi: float, theta: float, phi: float) -> FloatArray:
    """R_gb (body -> global) for yaw psi, pitch theta, roll phi (ZYX)."""
    cy, sy, cp, sp, cr, sr = np.cos(psi), np.sin(psi), np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


def rotations(psi: FloatArray, theta: FloatArray, phi: FloatArray) -> FloatArray:
    """R_gb for arrays of yaw, pitch, roll: (n, 3, 3), equal to :func:`rotation` per element."""
    cy, sy, cp, sp, cr, sr = np.cos(psi), np.sin(psi), np.cos(theta), np.sin(theta), np.cos(phi), np.sin(phi)
    r = np.empty((len(np.atleast_1d(psi)), 3, 3))
    r[:, 0, 0], r[:, 0, 1], r[:, 0, 2] = cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr
    r[:, 1, 0], r[:, 1, 1], r[:, 1, 2] = sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr
    r[:, 2, 0], r[:, 2, 1], r[:, 2, 2] = -sp, cp * sr, cp * cr
    return r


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
        p, (psi, theta, phi) = np.asarray(chi[:3], dtype=float), chi[3:6]
        r_cg = _R_CB @ rotation(psi, theta, phi).T
        pc = (np.asarray(points_g, dtype=float) - p) @ r_cg.T
        z = pc[:, 2]
        safe = np.where(z > 1e-9, z, 1.0)
        f = self.focal_px
        uv = np.column_stack([f * pc[:, 0] / safe + self.width_px / 2, f * pc[:, 1] / safe + self.height_px / 2])
        vis = (
            (z > 1e-9) & (uv[:, 0] >= 0) & (uv[:, 0] <= self.width_px) & (uv[:, 1] >= 0) & (uv[:, 1] <= self.height_px)
        )
        return uv, vis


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


def projection_jacobian(camera: Camera, chi: FloatArray, points_g: FloatArray, step: float = 1e-6) -> FloatArray:
    """J = dP_im / dchi (2N x 6) at chi, central differences, for the given (visible) features."""
    chi = np.asarray(chi, dtype=float)
    cols = []
    for k in range(6):
        d = np.zeros(6)
        d[k] = step
        up, _ = camera.project(chi + d, points_g)
        dn, _ = camera.project(chi - d, points_g)
        cols.append(((up - dn) / (2 * step)).ravel())
    return np.column_stack(cols)


def pose_covariance(
    camera: Camera, chi: FloatArray, features_g: FloatArray, min_features: int = 4
) -> tuple[FloatArray | None, int]:
    """(4.6): Sigma^chi = sigma^2 (J'J)^-1 at the true pose, from the features in view (None if too few)."""
    _, vis = camera.project(chi, features_g)
    n = int(vis.sum())
    if n < min_features:
        return None, n
    j = projection_jacobian(camera, chi, features_g[vis])
    jtj = j.T @ j
    if np.linalg.cond(jtj) > 1e14:
        return None, n
    return camera.pixel_sigma**2 * np.linalg.inv(jtj), n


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
