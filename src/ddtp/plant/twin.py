"""The stage twin: a simulated two-axis linear-motor stage under its built-in controller.

It plays the part of the experimental apparatus of Sec. 1.2 (ETEL DXL-LM325, Table 1.1).  The
Y axis carries the X axis, so it moves more mass.  Per axis, at the control rate (10 kHz):

- setpoint: the input trajectory r, sampled at the input rate (400 Hz), is linearly
  interpolated by the machine's trajectory interpolator with a one-sample delay, so the output
  logged at t_i depends only on r_0 .. r_{i-1}, exactly the causal structure of (2.4);
- controller: PID designed by pole placement for the nominal mass, P and I on the error, D on
  the (filtered, quantised) measured velocity, with conditional-integration anti-windup;
- amplifier and motor saturation: the force constant rolls off at high current, so the force
  is F = F_max tanh(u / F_max) for a demand u (linear for small u, never above F_max); this
  makes the stage less linear the harder it accelerates, as the thesis saw (Sec. 2.3);
- mechanics: m x'' = F - F_friction(x') - F_cogging(x) + F_disturbance, with Coulomb + Stribeck
  + viscous friction, a quadratic drag (cable carrier), and a position-periodic force ripple (cogging) of the linear motor;
- encoder: the position is quantised to the encoder resolution; the controller and the log
  see only that;
- repeatability: a band-limited random force disturbance and the quantisation make repeated
  runs of one input differ by about 2 um (Table 1.1).

Nothing outside :mod:`ddtp.plant` reads these internals: the models learn only from the logs.
Batches of trajectories are simulated together, vectorised over the batch.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from tqdm.auto import tqdm

from ddtp.config.schema import AxisConfig, PlantConfig
from ddtp.plant.limits import InputGuard

FloatArray = NDArray[np.float64]

AXES = ("x", "y")


@dataclass(frozen=True)
class AxisParameters:
    """Numerical parameters of one axis, derived from its :class:`AxisConfig`."""

    mass: float
    force_max: float
    kp: float
    ki: float
    kd: float
    coulomb: float
    stiction: float
    stribeck_velocity: float
    viscous: float
    drag: float
    friction_smoothing_velocity: float
    cogging_amplitude: float
    cogging_pitch: float
    cogging_phase: float

    @classmethod
    def from_config(cls, c: AxisConfig) -> AxisParameters:
        w = 2.0 * np.pi * c.bandwidth_hz
        m_nom = c.nominal_mass_kg
        # closed-loop poles of the nominal mass + PID at (s + w)^3
        return cls(
            mass=c.mass_kg,
            force_max=c.force_max_n,
            kp=3.0 * m_nom * w**2,
            ki=m_nom * w**3,
            kd=3.0 * m_nom * w,
            coulomb=c.coulomb_n,
            stiction=c.stiction_n,
            stribeck_velocity=c.stribeck_velocity_m_s,
            viscous=c.viscous_n_s_m,
            drag=c.drag_n_s2_m2,
            friction_smoothing_velocity=c.friction_smoothing_velocity_m_s,
            cogging_amplitude=c.cogging_amplitude_n,
            cogging_pitch=c.cogging_pitch_m,
            cogging_phase=c.cogging_phase_rad,
        )


def _stack(params: Sequence[AxisParameters], name: str) -> FloatArray:
    return np.array([getattr(p, name) for p in params], dtype=float)


class StageTwin:
    """Simulated two-axis stage: input trajectory r (input rate) -> measured position gamma.

    Parameters
    ----------
    config
        The plant configuration (``conf/plant/*.yaml``).

    Notes
    -----
    :meth:`run` checks every trajectory against the machine's guard before simulating any of
    them (workspace and absolute acceleration limit raise; recommended limits warn).
    """

    def __init__(self, config: PlantConfig) -> None:
        self.config = config
        self.axes = [AxisParameters.from_config(config.x), AxisParameters.from_config(config.y)]
        self.guard = InputGuard.from_config(config)
        self.dt_control = 1.0 / config.control_rate_hz
        self.input_dt = 1.0 / config.input_rate_hz
        self.substeps = int(round(config.control_rate_hz / config.input_rate_hz))
        self.log_every = int(round(config.control_rate_hz / config.log_rate_hz))

    # ----------------------------------------------------------------------------------------
    @property
    def log_rate_hz(self) -> float:
        return float(self.config.log_rate_hz)

    def run(
        self,
        inputs: Sequence[FloatArray] | FloatArray,
        rng: np.random.Generator,
        batch_size: int = 256,
        progress: bool = False,
        names: Sequence[str] | None = None,
    ) -> list[FloatArray]:
        """Run input trajectories on the stage and return the logged outputs.

        Parameters
        ----------
        inputs
            One (n, 2) array per trajectory, positions in metres at the input rate; the stage
            starts at rest at r_0 and holds r_{n-1} after the end.
        rng
            Source of the repeatability noise.
        batch_size
            Trajectories simulated together.
        progress
            Show a progress bar over input samples.
        names
            Labels used in guard messages.

        Returns
        -------
        list of (n * log_rate / input_rate, 2) arrays
            Measured positions gamma in metres, the first at t = 0.
        """
        trajs = [np.asarray(r, dtype=float) for r in (inputs if isinstance(inputs, list | tuple) else list(inputs))]
        labels = list(names) if names is not None else [f"trajectory {k}" for k in range(len(trajs))]
        self.guard.check_all(trajs, self.input_dt, labels)
        order = np.argsort([len(r) for r in trajs], kind="stable")
        outputs: list[FloatArray | None] = [None] * len(trajs)
        total = sum(len(r) for r in trajs)
        bar = tqdm(total=total, unit="sample", desc="stage twin", disable=not progress, leave=False)
        for lo in range(0, len(trajs), batch_size):
            idx = order[lo : lo + batch_size]
            batch = [trajs[k] for k in idx]
            for k, out in zip(idx, self._simulate_batch(batch, rng)):
                outputs[k] = out
            bar.update(sum(len(r) for r in batch))
        bar.close()
        return [o for o in outputs if o is not None]

    # ----------------------------------------------------------------------------------------
    def _simulate_batch(self, batch: list[FloatArray], rng: np.random.Generator) -> list[FloatArray]:
        cfg = self.config
        ax = self.axes
        lengths = np.array([len(r) for r in batch])
        n_max = int(lengths.max())
        b = len(batch)
        r = np.empty((n_max, b, 2))
        for k, traj in enumerate(batch):
            r[: len(traj), k] = traj
            r[len(traj) :, k] = traj[-1]

        m = _stack(ax, "mass")
        fmax = _stack(ax, "force_max")
        kp, ki, kd = _stack(ax, "kp"), _stack(ax, "ki"), _stack(ax, "kd")
        fc, fs = _stack(ax, "coulomb"), _stack(ax, "stiction")
        vs, visc = _stack(ax, "stribeck_velocity"), _stack(ax, "viscous")
        drag = _stack(ax, "drag")
        veps = _stack(ax, "friction_smoothing_velocity")
        cog_a = _stack(ax, "cogging_amplitude")
        cog_k = 2.0 * np.pi / _stack(ax, "cogging_pitch")
        cog_ph = _stack(ax, "cogging_phase")
        q = cfg.encoder_resolution_m
        dt = self.dt_control
        nsub = self.substeps
        # derivative (velocity) filter: first order at velocity_filter_hz
        alpha_v = 1.0 - np.exp(-2.0 * np.pi * cfg.velocity_filter_hz * dt)
        # disturbance: first-order low-pass white noise with stationary std force_noise_n
        alpha_d = np.exp(-2.0 * np.pi * cfg.noise.force_bandwidth_hz * dt)
        sigma_d = np.array([cfg.noise.force_sigma_x_n, cfg.noise.force_sigma_y_n])
        drive_d = sigma_d * np.sqrt(1.0 - alpha_d**2)

        # state: at rest at r_0, integrator holding the static friction-free force (zero)
        x = r[0].copy()
        v = np.zeros((b, 2))
        meas = np.round(x / q) * q
        meas_prev = meas.copy()
        v_est = np.zeros((b, 2))
        integ = np.zeros((b, 2))
        dist = sigma_d * rng.standard_normal((b, 2))
        fc_inv_eps = 1.0 / veps
        vs2 = vs**2

        n_log = n_max * nsub // self.log_every
        log = np.empty((n_log, b, 2))
        li = 0
        r_prev = r[0]
        step = 0
        for i in range(n_max):
            r_i = r[i]
            slope = (r_i - r_prev) / nsub
            noise = rng.standard_normal((nsub, b, 2)) * drive_d
            for j in range(nsub):
                if step % self.log_every == 0:
                    log[li] = meas
                    li += 1
                step += 1
                setpoint = r_prev + j * slope
                err = setpoint - meas
                v_est += alpha_v * ((meas - meas_prev) / dt - v_est)
                u = kp * err + ki * integ - kd * v_est
                sat = np.abs(u) >= fmax
                # conditional integration: freeze the integrator while it would deepen saturation
                integ += np.where(sat & (np.sign(u) == np.sign(err)), 0.0, err * dt)
                force = fmax * np.tanh(u / fmax)
                friction = (fc + (fs - fc) * np.exp(-(v * v) / vs2)) * np.tanh(v * fc_inv_eps) + (visc + drag * np.abs(v)) * v
                cogging = cog_a * np.sin(cog_k * x + cog_ph)
                dist = alpha_d * dist + noise[j]
                v += dt * (force - friction - cogging + dist) / m
                x += dt * v
                meas_prev = meas
                meas = np.round(x / q) * q
            r_prev = r_i
        out = []
        per_input = nsub // self.log_every
        for k, n in enumerate(lengths):
            out.append(log[: n * per_input, k].copy())
        return out


def settle_padding(trajectory: FloatArray, hold_s: float, input_rate_hz: float) -> FloatArray:
    """Append a hold of ``hold_s`` seconds at the last point, so the output can settle."""
    n = int(round(hold_s * input_rate_hz))
    if n <= 0:
        return trajectory
    return np.vstack([trajectory, np.repeat(trajectory[-1:], n, axis=0)])


