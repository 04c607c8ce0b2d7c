"""The flight twin (4.2): a quadcopter's rigid-body dynamics under a cascaded position/attitude
controller g(r, chi_hat), following rest-to-rest waypoint references with bounded derivatives, with
its state estimated from the IMU and the camera-feature localisation (4.5)-(4.6).

- Dynamics (4.2a): chi_full = (p, v, ZYX angles (psi, theta, phi), body rates omega); thrust along
  the body z axis, linear drag, J omega' = tau - omega x J omega.  The battery state b of the
  thesis's 13 states is left out (no model of it would change a scan).  Thrust and torques are the
  inputs (a rotor-voltage map in front of them would change nothing downstream); thrust and tilt are
  saturated.  Semi-implicit Euler at ``rate_hz``.
- Controller (4.2b): a_cmd = a_r + K_p (p_r - p_hat) + K_d (v_r - v_hat); thrust |m (a_cmd + g e3)|,
  the attitude that points the body z axis along it at the reference yaw, and a PD attitude loop.
- Reference: each segment between waypoints follows s(tau) = 35 tau^4 - 84 tau^5 + 70 tau^6 - 20 tau^7,
  whose velocity, acceleration, jerk and snap vanish at both ends; the segment's duration is the
  least that keeps speed <= v_max and acceleration <= a_max (Sec. 4.2: the controller follows r
  closely when its derivatives up to snap are bounded).
- Estimation: a Kalman filter on (p, v) predicts with the IMU's specific force (accelerometer noise)
  rotated by the estimated attitude, and updates with the vision position fix at ``vision_hz``, whose
  error is drawn from Sigma^chi (4.6) at the true pose (no update where too few features are seen).
  The attitude estimate is the gyro's integration, whose error walks at ``gyro_walk_rad``/sqrt(s),
  corrected at every fix by a per-axis Kalman filter with the fix's attitude variance.  The
  filters together stand in for the thesis's EKF (Sec. 4.3).  The mapping pose covariance Sigma^x
  of (4.9) is the position filter's block beside the attitude filter's variances; the filter uses the
  Joseph form, which keeps its covariance positive definite.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ddtp.bounds import bounded
from ddtp.drone.localisation import Camera, pose_covariance, rotation

FloatArray = NDArray[np.float64]
G = 9.81


def _smoothstep7() -> tuple[float, float]:
    tau = np.linspace(0.0, 1.0, 20001)
    ds = 140 * tau**3 - 420 * tau**4 + 420 * tau**5 - 140 * tau**6
    dds = 420 * tau**2 - 1680 * tau**3 + 2100 * tau**4 - 840 * tau**5
    return float(ds.max()), float(np.abs(dds).max())


_PEAK_V, _PEAK_A = _smoothstep7()  # 35/16 and 7.51: peak ds/dtau and |d2s/dtau2| of s(tau)


@dataclass(frozen=True)
class Quadcopter:
    mass_kg: float = 1.2
    inertia_kg_m2: tuple[float, float, float] = (0.012, 0.012, 0.022)
    drag_n_s_m: float = 0.15
    max_thrust_n: float = 30.0
    max_tilt_rad: float = 0.5


@dataclass
class FlightSettings:
    """The flight twin's loop rates, limits, gains and sensor noise; the schema of ``drone.flight``."""

    rate_hz: float = bounded(100.0, gt=0.0)
    vision_hz: float = bounded(20.0, gt=0.0)
    v_max_m_s: float = bounded(1.5, gt=0.0)
    a_max_m_s2: float = bounded(1.0, gt=0.0)
    kp_pos: float = bounded(2.0, gt=0.0)
    kd_pos: float = bounded(2.8, gt=0.0)
    kp_att: float = bounded(150.0, gt=0.0)
    kd_att: float = bounded(24.0, gt=0.0)
    accel_sigma_m_s2: float = bounded(0.05, ge=0.0)
    gyro_walk_rad: float = bounded(2e-3, ge=0.0)  # attitude random walk of the gyro integration, rad / sqrt(s)
    min_features: int = bounded(6, ge=3)  # features in view for a pose fix (and for C_free, free_space)


def segment_duration(length_m: float, v_max: float, a_max: float) -> float:
    """The least duration of the rest-to-rest segment with speed <= v_max and acceleration <= a_max."""
    if length_m <= 0:
        return 0.0
    return max(_PEAK_V * length_m / v_max, float(np.sqrt(_PEAK_A * length_m / a_max)))


def reference(
    p_from: FloatArray, p_to: FloatArray, duration_s: float, t: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Position, velocity and acceleration of the segment's reference at times t in [0, duration]."""
    tau = np.clip(np.asarray(t, dtype=float) / duration_s, 0.0, 1.0)[:, None]
    s = 35 * tau**4 - 84 * tau**5 + 70 * tau**6 - 20 * tau**7
    ds = (140 * tau**3 - 420 * tau**4 + 420 * tau**5 - 140 * tau**6) / duration_s
    dds = (420 * tau**2 - 1680 * tau**3 + 2100 * tau**4 - 840 * tau**5) / duration_s**2
    delta = np.asarray(p_to, dtype=float) - np.asarray(p_from, dtype=float)
    return p_from + s * delta, ds * delta, dds * delta


@dataclass
class Track:
    """What one segment logged, one row per control step: time, the true and the estimated pose
    chi = (p, psi, theta, phi), the mapping pose covariance Sigma^x (6 x 6), and the reference."""

    t_s: FloatArray
    chi_true: FloatArray
    chi_est: FloatArray
    sigma_x: FloatArray
    p_ref: FloatArray

    @staticmethod
    def concat(tracks: list[Track]) -> Track:
        return Track(
            *(
                np.concatenate([getattr(tr, f) for tr in tracks])
                for f in ("t_s", "chi_true", "chi_est", "sigma_x", "p_ref")
            )
        )


@dataclass
class FlightTwin:
    """The quadcopter, its controller and its estimator, flown segment by segment."""

    camera: Camera
    features_g: FloatArray
    rng: np.random.Generator
    quad: Quadcopter = field(default_factory=Quadcopter)
    settings: FlightSettings = field(default_factory=FlightSettings)
    yaw: float = 0.0

    def reset(self, p0: FloatArray) -> None:
        """At rest, level, at p0, with the yaw fixed; the filter starts from a first vision fix."""
        self.t = 0.0
        self.p = np.array(p0, dtype=float)
        self.v = np.zeros(3)
        self.ang = np.array([self.yaw, 0.0, 0.0])  # psi, theta, phi
        self.w = np.zeros(3)
        self.x_hat = np.concatenate([self.p, self.v])
        self.P = np.diag([0.05**2] * 3 + [0.01**2] * 3)
        self.att_err = self.rng.normal(0.0, 1e-3, 3)
        self.p_att = np.full(3, 1e-3**2)
        self._step_count = 0
        self._wp = self.p.copy()
        self._vision()

    def _vision(self) -> None:
        chi = np.concatenate([self.p, self.ang])
        sigma, _ = pose_covariance(self.camera, chi, self.features_g, self.settings.min_features)
        if sigma is None:  # too few features: dead reckoning until the next fix
            return
        err = self.rng.multivariate_normal(np.zeros(6), sigma)
        z, r = self.p + err[:3], sigma[:3, :3]
        h = np.hstack([np.eye(3), np.zeros((3, 3))])
        s = h @ self.P @ h.T + r
        k = np.linalg.solve(s, h @ self.P).T
        self.x_hat = self.x_hat + k @ (z - self.x_hat[:3])
        ikh = np.eye(6) - k @ h
        self.P = ikh @ self.P @ ikh.T + k @ r @ k.T  # Joseph form: stays symmetric positive definite
        self.P = 0.5 * (self.P + self.P.T)
        # attitude: the gyro-propagated estimate's error, corrected by the fix's (a Kalman filter per axis)
        r_att = np.diag(sigma)[3:]
        gain = self.p_att / (self.p_att + r_att)
        self.att_err = self.att_err + gain * (err[3:] - self.att_err)
        self.p_att = (1.0 - gain) * self.p_att

    def fly_segment(self, p_to: FloatArray) -> Track:
        """Fly from the current reference point (the last waypoint) to ``p_to``, at rest at both ends."""
        st, q = self.settings, self.quad
        dt = 1.0 / st.rate_hz
        p_from = self._wp
        p_to = np.asarray(p_to, dtype=float)
        dur = max(segment_duration(float(np.linalg.norm(p_to - p_from)), st.v_max_m_s, st.a_max_m_s2), 1.0 / st.rate_hz)
        n = max(int(np.ceil(dur / dt)), 1)
        tt = np.arange(1, n + 1) * dt
        pr, vr, ar = reference(p_from, p_to, dur, tt)
        vision_every = max(int(round(st.rate_hz / st.vision_hz)), 1)
        J = np.array(q.inertia_kg_m2)
        e3 = np.array([0.0, 0.0, 1.0])
        f_pos = np.array([1.0, 1.0, 0.0])
        qa = st.accel_sigma_m_s2**2
        F = np.eye(6)
        F[:3, 3:] = dt * np.eye(3)
        B = np.vstack([dt**2 * np.eye(3), dt * np.eye(3)])  # the semi-implicit Euler step of the truth
        Qk = qa * B @ B.T
        out_t, out_true, out_est, out_sig = np.empty(n), np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6, 6))
        for k in range(n):
            ang_hat = self.ang + self.att_err
            p_hat, v_hat = self.x_hat[:3], self.x_hat[3:]
            a_cmd = ar[k] + st.kp_pos * (pr[k] - p_hat) + st.kd_pos * (vr[k] - v_hat)
            force = q.mass_kg * (a_cmd + G * e3) + q.drag_n_s_m * v_hat * f_pos
            cy, sy = np.cos(self.yaw), np.sin(self.yaw)
            b = np.array([cy * force[0] + sy * force[1], -sy * force[0] + cy * force[1], force[2]])
            tilt = np.arctan2(np.hypot(b[0], b[1]), b[2])
            if tilt > q.max_tilt_rad:  # keep the vertical component, shorten the horizontal
                b[:2] *= b[2] * np.tan(q.max_tilt_rad) / np.hypot(b[0], b[1])
            thrust = min(float(np.linalg.norm(b)), q.max_thrust_n)
            bn = b / np.linalg.norm(b)
            phi_d, theta_d = np.arcsin(-bn[1]), np.arctan2(bn[0], bn[2])
            err = np.array([self.yaw, theta_d, phi_d]) - ang_hat
            err[0] = (err[0] + np.pi) % (2 * np.pi) - np.pi
            # body-rate command from the angle errors (psi, theta, phi) -> (r, q, p)
            w_err = np.array([err[2], err[1], err[0]])
            tau = J * (st.kp_att * w_err - st.kd_att * self.w)
            # true dynamics, semi-implicit Euler
            r_gb = rotation(*self.ang)
            acc = r_gb @ (thrust / q.mass_kg * e3) - G * e3 - q.drag_n_s_m / q.mass_kg * self.v * f_pos
            self.w = self.w + dt * (tau - np.cross(self.w, J * self.w)) / J
            psi, theta, phi = self.ang
            pw, qw, rw = self.w
            dphi = pw + np.sin(phi) * np.tan(theta) * qw + np.cos(phi) * np.tan(theta) * rw
            dtheta = np.cos(phi) * qw - np.sin(phi) * rw
            dpsi = (np.sin(phi) * qw + np.cos(phi) * rw) / np.cos(theta)
            self.ang = self.ang + dt * np.array([dpsi, dtheta, dphi])
            self.v = self.v + dt * acc
            self.p = self.p + dt * self.v
            self.t += dt
            # estimator: IMU prediction, vision update
            a_meas = acc + self.rng.normal(0.0, st.accel_sigma_m_s2, 3)
            a_world = (
                rotation(*ang_hat) @ r_gb.T @ (a_meas + G * e3) - G * e3
            )  # specific force in the body frame, rotated back
            self.x_hat = F @ self.x_hat + B @ a_world
            self.P = F @ self.P @ F.T + Qk
            self.p_att = self.p_att + st.gyro_walk_rad**2 * dt
            self.att_err = self.att_err + self.rng.normal(0.0, st.gyro_walk_rad * np.sqrt(dt), 3)
            self._step_count += 1
            if self._step_count % vision_every == 0:
                self._vision()
            out_t[k] = self.t
            out_true[k, :3], out_true[k, 3:] = self.p, self.ang
            out_est[k, :3], out_est[k, 3:] = self.x_hat[:3], self.ang + self.att_err
            sig = np.zeros((6, 6))
            sig[:3, :3], sig[3:, 3:] = self.P[:3, :3], np.diag(self.p_att)
            out_sig[k] = sig
        self._wp = p_to
        return Track(out_t, out_true, out_est, out_sig, pr)
