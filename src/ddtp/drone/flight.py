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
- A segment's control steps and vision fixes run in one compiled loop (numba, :func:`_control_steps`);
  its noise comes from the twin's ``numpy.random.Generator`` in the order numpy would draw it (numba
  shares the generator's state and its algorithms).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numba
import numpy as np
from numpy.typing import NDArray

from ddtp.bounds import bounded
from ddtp.drone.localisation import Camera, _pose_covariance, rotation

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
    chi = (p, psi, theta, phi), the mapping pose covariance Sigma^x (6 x 6), the reference, and the
    filters' vision fix in that step (gain and fix covariance; zero where there was none): with
    :func:`filter_model` they give the estimation error's correlation over time
    (:func:`ddtp.drone.volume.pose_error_variance`)."""

    t_s: FloatArray
    chi_true: FloatArray
    chi_est: FloatArray
    sigma_x: FloatArray
    p_ref: FloatArray
    filter_p: FloatArray  # (n, 6, 6) the position filter's covariance of (p, v) after the step
    fix_gain: FloatArray  # (n, 6, 3) the position filter's Kalman gain K of the step's fix
    att_gain: FloatArray  # (n, 3) the attitude filters' gains
    fix_sigma: FloatArray  # (n, 6, 6) the fix's covariance Sigma^chi (4.6)

    @staticmethod
    def concat(tracks: list[Track]) -> Track:
        return Track(*(np.concatenate([getattr(tr, f.name) for tr in tracks]) for f in fields(Track)))


def filter_model(settings: FlightSettings) -> tuple[FloatArray, FloatArray, FloatArray, float]:
    """The position filter's prediction over one control step, x' = F x + B a, its process noise
    Q = sigma_a^2 B B' and the attitude error's random-walk variance per step: (F, B, Q, q_att)."""
    dt = 1.0 / settings.rate_hz
    F = np.eye(6)
    F[:3, 3:] = dt * np.eye(3)
    B = np.vstack([dt**2 * np.eye(3), dt * np.eye(3)])  # the semi-implicit Euler step of the truth
    return F, B, settings.accel_sigma_m_s2**2 * B @ B.T, settings.gyro_walk_rad**2 * dt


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
        self._features = np.ascontiguousarray(self.features_g, dtype=float)
        self._intrinsics = self.camera._intrinsics()
        self._vision()

    def _vision(self) -> None:
        """A vision fix: the position and attitude filters' update (the module docstring)."""
        _vision_update(
            self.p, self.ang, self.x_hat, self.P, self.att_err, self.p_att, self._features, self._intrinsics,
            self.settings.min_features, self.rng, np.zeros((6, 3)), np.zeros(3), np.zeros((6, 6)),
        )  # fmt: skip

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
        F, B, Qk, q_att = filter_model(st)
        gains = np.array(
            [dt, q.mass_kg, q.drag_n_s_m, q.max_thrust_n, q.max_tilt_rad, st.kp_pos, st.kd_pos, st.kp_att, st.kd_att]
        )
        noise = np.array([st.accel_sigma_m_s2, q_att, st.gyro_walk_rad * np.sqrt(dt)])
        inertia = np.array(q.inertia_kg_m2, dtype=float)
        out_t, out_true, out_est, out_sig = np.empty(n), np.empty((n, 6)), np.empty((n, 6)), np.empty((n, 6, 6))
        fix = (np.zeros((n, 6, 6)), np.zeros((n, 6, 3)), np.zeros((n, 3)), np.zeros((n, 6, 6)))
        clock = np.array([self.t, float(self._step_count)])
        _control_steps(
            n, vision_every, clock, self.p, self.v, self.ang, self.w, self.x_hat, self.P, self.att_err, self.p_att,
            pr, vr, ar, self.yaw, gains, noise, inertia, F, B, Qk, self._features, self._intrinsics,
            st.min_features, self.rng, out_t, out_true, out_est, out_sig, *fix,
        )  # fmt: skip
        self.t, self._step_count = float(clock[0]), int(clock[1])
        self._wp = p_to
        return Track(out_t, out_true, out_est, out_sig, pr, *fix)


@numba.njit(cache=True)
def _vision_update(
    p, ang, x_hat, P, att_err, p_att, features_g, intrinsics, min_features, rng, k_out, ga_out, sigma_out
):  # pragma: no cover - compiled
    """A vision fix at the true pose (p, ang): its error drawn from Sigma^chi (4.6) as
    ``rng.multivariate_normal`` draws it (z @ (U sqrt(S))' from the SVD), the position filter's update
    in Joseph form and the per-axis attitude filters' update, all in place; no fix (and no draw)
    where the pose is not observable.  The gains and the fix's covariances go to the ``*_out``."""
    chi = np.empty(6)
    chi[:3], chi[3:] = p, ang
    sigma, _, ok = _pose_covariance(chi, features_g, intrinsics, min_features, 1e-6)
    if not ok:  # too few features: dead reckoning until the next fix
        return
    z = rng.standard_normal(6)
    u, s, _ = np.linalg.svd(sigma)
    err = (u * np.sqrt(s)) @ z
    h = np.zeros((3, 6))
    h[0, 0] = h[1, 1] = h[2, 2] = 1.0
    r = sigma[:3, :3].copy()
    gain = np.linalg.solve(h @ P @ h.T + r, h @ P).T
    k_out[:], sigma_out[:] = gain, sigma
    x_hat[:] = x_hat + gain @ (p + err[:3] - x_hat[:3])
    ikh = np.eye(6) - gain @ h
    p_new = ikh @ P @ ikh.T + gain @ r @ gain.T  # Joseph form: stays symmetric positive definite
    P[:] = 0.5 * (p_new + p_new.T)
    for i in range(3):  # attitude: the gyro-propagated estimate's error, corrected by the fix's
        g_att = p_att[i] / (p_att[i] + sigma[3 + i, 3 + i])
        ga_out[i] = g_att
        att_err[i] = att_err[i] + g_att * (err[3 + i] - att_err[i])
        p_att[i] = (1.0 - g_att) * p_att[i]


@numba.njit(cache=True)
def _log_step(k, t, p, ang, x_hat, att_err, P, p_att, out_t, out_true, out_est, out_sig):  # pragma: no cover
    """Row k of the segment's :class:`Track`: time, true and estimated pose, mapping covariance Sigma^x."""
    out_t[k] = t
    out_true[k, :3], out_true[k, 3:] = p, ang
    out_est[k, :3], out_est[k, 3:] = x_hat[:3], ang + att_err
    out_sig[k] = 0.0
    out_sig[k, :3, :3] = P[:3, :3]
    for i in range(3):
        out_sig[k, 3 + i, 3 + i] = p_att[i]


@numba.njit(cache=True)
def _control_steps(
    n, vision_every, clock, p, v, ang, w, x_hat, P, att_err, p_att, pr, vr, ar, yaw, gains, noise, inertia,
    F, B, Qk, features_g, intrinsics, min_features, rng, out_t, out_true, out_est, out_sig,
    filter_p, fix_gain, att_gain, fix_sigma,
):  # fmt: skip  # pragma: no cover - compiled
    """The n control steps of a segment (the module docstring's controller, dynamics, IMU prediction
    and a vision fix every ``vision_every`` steps), state updated in place, one row of the
    :class:`Track` per step.  ``rng`` draws the noise step after step (accelerometer, gyro, fix)."""
    dt, m, drag, max_thrust, max_tilt, kp, kd, kp_att, kd_att = gains
    accel_sigma, att_var_rate, att_step_sigma = noise
    g = 9.81
    cy, sy = np.cos(yaw), np.sin(yaw)
    force, b, err, tau, acc = np.empty(3), np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    for k in range(n):
        ang_hat = ang + att_err
        for i in range(3):
            a_cmd = ar[k, i] + kp * (pr[k, i] - x_hat[i]) + kd * (vr[k, i] - x_hat[3 + i])
            force[i] = m * (a_cmd + (g if i == 2 else 0.0)) + (drag * x_hat[3 + i] if i < 2 else 0.0)
        b[0], b[1], b[2] = cy * force[0] + sy * force[1], -sy * force[0] + cy * force[1], force[2]
        horiz = np.hypot(b[0], b[1])
        if np.arctan2(horiz, b[2]) > max_tilt:  # keep the vertical component, shorten the horizontal
            scale = b[2] * np.tan(max_tilt) / horiz
            b[0], b[1] = b[0] * scale, b[1] * scale
        norm_b = np.sqrt(b[0] ** 2 + b[1] ** 2 + b[2] ** 2)
        thrust = min(norm_b, max_thrust)
        phi_d, theta_d = np.arcsin(-b[1] / norm_b), np.arctan2(b[0] / norm_b, b[2] / norm_b)
        err[0], err[1], err[2] = yaw - ang_hat[0], theta_d - ang_hat[1], phi_d - ang_hat[2]
        err[0] = (err[0] + np.pi) % (2 * np.pi) - np.pi
        # body-rate command from the angle errors (psi, theta, phi) -> (r, q, p)
        for i in range(3):
            tau[i] = inertia[i] * (kp_att * err[2 - i] - kd_att * w[i])
        r_gb = rotation(ang[0], ang[1], ang[2])
        for i in range(3):  # true dynamics, semi-implicit Euler
            acc[i] = r_gb[i, 2] * thrust / m - (g if i == 2 else 0.0) - (drag / m * v[i] if i < 2 else 0.0)
        jw = inertia * w
        cross = np.array([w[1] * jw[2] - w[2] * jw[1], w[2] * jw[0] - w[0] * jw[2], w[0] * jw[1] - w[1] * jw[0]])
        for i in range(3):
            w[i] = w[i] + dt * (tau[i] - cross[i]) / inertia[i]
        theta, phi = ang[1], ang[2]
        pw, qw, rw = w[0], w[1], w[2]
        dphi = pw + np.sin(phi) * np.tan(theta) * qw + np.cos(phi) * np.tan(theta) * rw
        dtheta = np.cos(phi) * qw - np.sin(phi) * rw
        dpsi = (np.sin(phi) * qw + np.cos(phi) * rw) / np.cos(theta)
        ang[0], ang[1], ang[2] = ang[0] + dt * dpsi, ang[1] + dt * dtheta, ang[2] + dt * dphi
        for i in range(3):
            v[i] = v[i] + dt * acc[i]
            p[i] = p[i] + dt * v[i]
        clock[0] += dt
        # estimator: IMU prediction (specific force in the body frame, rotated back with the estimate)
        a_meas = acc + rng.normal(0.0, accel_sigma, 3)
        a_meas[2] += g
        a_world = rotation(ang_hat[0], ang_hat[1], ang_hat[2]) @ (r_gb.T @ a_meas)
        a_world[2] -= g
        x_new = F @ x_hat + B @ a_world
        x_hat[:] = x_new
        P[:] = F @ P @ F.T + Qk
        for i in range(3):
            p_att[i] += att_var_rate
        att_err[:] = att_err + rng.normal(0.0, att_step_sigma, 3)
        clock[1] += 1.0
        if int(clock[1]) % vision_every == 0:
            _vision_update(
                p, ang, x_hat, P, att_err, p_att, features_g, intrinsics, min_features, rng,
                fix_gain[k], att_gain[k], fix_sigma[k],
            )  # fmt: skip
        _log_step(k, clock[0], p, ang, x_hat, att_err, P, p_att, out_t, out_true, out_est, out_sig)
        filter_p[k] = P
