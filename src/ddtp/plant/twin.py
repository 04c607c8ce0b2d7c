"""The stage twin: a simulated two-axis linear-motor stage under its built-in controller.

It plays the part of the experimental apparatus of Sec. 1.2 (ETEL DXL-LM325, Table 1.1).  The
Y axis carries the X axis, so it moves more mass.  Per axis, at the control rate (10 kHz):

- setpoint: the input trajectory r, sampled at the input rate (400 Hz), reaches the controller
  ``setpoint_delay_s`` late (communication and trajectory generation: :func:`delayed`) and is
  linearly interpolated by the machine's trajectory interpolator with a one-sample delay, so the
  output logged at t_i depends only on r_0 .. r_{i-1}, the causal structure of (2.4);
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
Batches of trajectories are simulated together: every (trajectory, axis) pair is an independent
loop, compiled with numba and split over the cores.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numba
import numpy as np
from numpy.typing import NDArray
from tqdm.auto import tqdm

from ddtp.config.schema import AxisConfig, PlantConfig
from ddtp.plant import fastmath
from ddtp.plant.limits import InputGuard

FloatArray = NDArray[np.float64]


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
        self.guard = InputGuard(config.workspace, config.limits)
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
        # the kernel's columns in order of length, so that the trajectories that have ended are the
        # first columns and each chunk of input samples simulates only the ones still running (a batch
        # of the random excitation padded to its longest spent a third of its loop on held inputs);
        # every random draw is made in the batch's order and permuted, so the logs do not depend on it
        perm = np.argsort(lengths, kind="stable")
        permuted = not np.array_equal(perm, np.arange(b))
        ends = lengths[perm]
        r = np.empty((n_max, b, 2))
        for k, j in enumerate(perm):
            traj = delayed(batch[j], cfg.setpoint_delay_s * cfg.input_rate_hz)
            r[: len(traj), k] = traj
            r[len(traj) :, k] = traj[-1]

        dt = self.dt_control
        nsub = self.substeps
        q = cfg.encoder_resolution_m
        # derivative (velocity) filter: first order at velocity_filter_hz
        alpha_v = 1.0 - np.exp(-2.0 * np.pi * cfg.velocity_filter_hz * dt)
        # disturbance: first-order low-pass white noise with stationary std force_noise_n
        alpha_d = np.exp(-2.0 * np.pi * cfg.noise.force_bandwidth_hz * dt)
        sigma_d = np.array([cfg.noise.force_sigma_x_n, cfg.noise.force_sigma_y_n])
        drive_d = sigma_d * np.sqrt(1.0 - alpha_d**2)
        # per (trajectory, axis) pair, flattened to b * 2 columns (the kernel's layout)
        per_axis = np.array([_stack(ax, name) for name in _KERNEL_PARAMETERS])
        per_axis[_KERNEL_PARAMETERS.index("stribeck_velocity")] **= 2
        per_axis[_KERNEL_PARAMETERS.index("friction_smoothing_velocity")] **= -1
        per_axis[_KERNEL_PARAMETERS.index("cogging_pitch")] = (
            2.0 * np.pi / per_axis[_KERNEL_PARAMETERS.index("cogging_pitch")]
        )
        params = np.ascontiguousarray(np.broadcast_to(per_axis[:, None, :], (len(per_axis), b, 2)).reshape(-1, 2 * b))

        # state: at rest at r_0, integrator holding the static friction-free force (zero)
        state = np.zeros((_N_STATE, b, 2))
        state[_X] = r[0]
        state[_MEAS] = state[_MEAS_PREV] = np.round(r[0] / q) * q
        state[_DIST] = (sigma_d * rng.standard_normal((b, 2)))[perm]
        state[_R_PREV] = r[0]
        state = state.reshape(_N_STATE, 2 * b)

        every = self.log_every
        log = np.empty((-(-n_max * nsub // every), 2 * b))
        flat_r = r.reshape(n_max, 2 * b)
        threads = max(1, numba.get_num_threads())
        # the noise is drawn in chunks of input samples, in the order of one draw per sample; the next
        # chunk is drawn in a second thread while the compiled loop runs this one (numpy's generator and
        # the loop both release the GIL; one thread draws, in order, so the stream is the same)
        chunk = max(1, _NOISE_CHUNK // (nsub * 2 * b))

        def draw(lo: int) -> FloatArray:
            hi = min(lo + chunk, n_max)
            noise = rng.standard_normal((hi - lo, nsub, b, 2)) * drive_d
            if permuted:
                noise = noise[:, :, perm]
            return noise.reshape(hi - lo, nsub, 2 * b)

        starts = range(0, n_max, chunk)
        with ThreadPoolExecutor(max_workers=1) as pool:
            ahead = pool.submit(draw, 0)
            for lo in starts:
                noise = ahead.result()
                if lo + chunk < n_max:
                    ahead = pool.submit(draw, lo + chunk)
                hi = lo + len(noise)
                first = int(np.searchsorted(ends, lo, side="right"))  # the trajectories that have not ended
                blocks = 1 if b - first < _PARALLEL_MIN_BATCH else threads
                _control_loop(
                    flat_r[lo:hi],
                    noise,
                    state,
                    params,
                    dt,
                    q,
                    alpha_v,
                    alpha_d,
                    every,
                    lo * nsub,
                    log,
                    blocks,
                    2 * first,
                )
        log = log.reshape(-1, b, 2)
        per_input = nsub // every
        out: list[FloatArray] = [np.empty(0)] * b
        for k, j in enumerate(perm):
            out[j] = log[: lengths[j] * per_input, k].copy()
        return out


# Row order of the kernel's per-pair parameter array (AxisParameters fields; three are
# transformed before the call: v_s -> v_s^2, v_eps -> 1 / v_eps, pitch -> 2 pi / pitch).
_KERNEL_PARAMETERS = (
    "mass",
    "force_max",
    "kp",
    "ki",
    "kd",
    "coulomb",
    "stiction",
    "stribeck_velocity",
    "viscous",
    "drag",
    "friction_smoothing_velocity",
    "cogging_amplitude",
    "cogging_pitch",
    "cogging_phase",
)
_X, _V, _MEAS, _MEAS_PREV, _V_EST, _INTEG, _DIST, _R_PREV = range(8)
_N_STATE = 8
_PARALLEL_MIN_BATCH = 8  # below this many trajectories one thread beats two
_NOISE_CHUNK = 1 << 20  # noise samples drawn per call (8 MiB)


@numba.njit(parallel=True, cache=True, error_model="numpy", nogil=True)
def _control_loop(
    r, noise, state, params, dt, q, alpha_v, alpha_d, log_every, step0, log, blocks, first
):  # pragma: no cover
    """The 10 kHz loop of the (trajectory, axis) pairs ``first`` .. P-1 over ``len(r)`` input samples, in place.

    r: (n, P) input samples; noise: (n, substeps, P) disturbance drive; state: (8, P) (rows
    ``_X`` .. ``_R_PREV``), updated; params: (14, P) (``_KERNEL_PARAMETERS``); log: (n_log, P),
    written at every ``log_every``-th control step, counting from ``step0``.  The pairs are split
    into ``blocks`` contiguous blocks run in parallel; the columns before ``first`` are left as they are.

    Operation for operation the equations of the module docstring, in numpy's order
    (``tests/test_twin.py`` checks the logs against the former numpy loop).  Each control step is
    three passes over a block's pairs, each vectorised by the compiler: the controller and the
    arguments of the transcendental functions, those functions (:mod:`ddtp.plant.fastmath`, within
    2 ulp of the C library's), the mechanics and the encoder.  Compiled with numba because the
    loop is sequential in time: numpy over a (b, 2) array per control step spent its time in
    per-call overhead (117 us per step at b = 256).
    """
    n, npairs = r.shape
    nsub = noise.shape[1]
    size = (npairs - first + blocks - 1) // blocks
    for blk in numba.prange(blocks):
        lo, hi = min(npairs, first + blk * size), min(npairs, first + (blk + 1) * size)  # a last block may be empty
        m = hi - lo
        x, v, meas, meas_prev = (
            state[0, lo:hi].copy(),
            state[1, lo:hi].copy(),
            state[2, lo:hi].copy(),
            state[3, lo:hi].copy(),
        )
        v_est, integ, dist, r_prev = (
            state[4, lo:hi].copy(),
            state[5, lo:hi].copy(),
            state[6, lo:hi].copy(),
            state[7, lo:hi].copy(),
        )
        mass, fmax, kp, ki, kd = (
            params[0, lo:hi].copy(),
            params[1, lo:hi].copy(),
            params[2, lo:hi].copy(),
            params[3, lo:hi].copy(),
            params[4, lo:hi].copy(),
        )
        fc, fs, vs2, visc, drag = (
            params[5, lo:hi].copy(),
            params[6, lo:hi].copy(),
            params[7, lo:hi].copy(),
            params[8, lo:hi].copy(),
            params[9, lo:hi].copy(),
        )
        inv_eps, cog_a, cog_k, cog_ph = (
            params[10, lo:hi].copy(),
            params[11, lo:hi].copy(),
            params[12, lo:hi].copy(),
            params[13, lo:hi].copy(),
        )
        slope, f_u, f_stribeck, f_sign, f_cog = np.empty(m), np.empty(m), np.empty(m), np.empty(m), np.empty(m)
        step = step0
        li = (step0 + log_every - 1) // log_every
        for i in range(n):
            for p in range(m):
                slope[p] = (r[i, lo + p] - r_prev[p]) / nsub
            for j in range(nsub):
                if step % log_every == 0:
                    for p in range(m):
                        log[li, lo + p] = meas[p]
                    li += 1
                step += 1
                for p in range(m):  # controller: PID on the quantised measurement
                    err = (r_prev[p] + j * slope[p]) - meas[p]
                    ve = v_est[p] + alpha_v * ((meas[p] - meas_prev[p]) / dt - v_est[p])
                    v_est[p] = ve
                    u = kp[p] * err + ki[p] * integ[p] - kd[p] * ve
                    # conditional integration: freeze the integrator while it would deepen saturation
                    frozen = (abs(u) >= fmax[p]) and (np.sign(u) == np.sign(err))
                    integ[p] = integ[p] + (0.0 if frozen else err * dt)
                    f_u[p] = u / fmax[p]
                    f_stribeck[p] = -(v[p] * v[p]) / vs2[p]
                    f_sign[p] = v[p] * inv_eps[p]
                    f_cog[p] = cog_k[p] * x[p] + cog_ph[p]
                for p in range(m):  # saturation, friction, cogging (ddtp.plant.fastmath: vectorised)
                    f_u[p] = fastmath.tanh(f_u[p])
                    f_stribeck[p] = fastmath.exp(f_stribeck[p])
                    f_sign[p] = fastmath.tanh(f_sign[p])
                    f_cog[p] = fastmath.sin(f_cog[p])
                for p in range(m):  # mechanics and encoder
                    vp = v[p]
                    force = fmax[p] * f_u[p]
                    friction = (fc[p] + (fs[p] - fc[p]) * f_stribeck[p]) * f_sign[p] + (
                        visc[p] + drag[p] * abs(vp)
                    ) * vp
                    d = alpha_d * dist[p] + noise[i, j, lo + p]
                    dist[p] = d
                    vp = vp + dt * (force - friction - cog_a[p] * f_cog[p] + d) / mass[p]
                    v[p] = vp
                    xp = x[p] + dt * vp
                    x[p] = xp
                    meas_prev[p] = meas[p]
                    meas[p] = np.round(xp / q) * q
            for p in range(m):
                r_prev[p] = r[i, lo + p]
        state[0, lo:hi], state[1, lo:hi], state[2, lo:hi], state[3, lo:hi] = x, v, meas, meas_prev
        state[4, lo:hi], state[5, lo:hi], state[6, lo:hi], state[7, lo:hi] = v_est, integ, dist, r_prev


def delayed(r: FloatArray, samples: float) -> FloatArray:
    """r delayed by ``samples`` input periods (fractional: linear interpolation between the samples), r_0
    before its start, as long as r: the setpoint latency of the machine's controller."""
    if samples <= 0.0:
        return r
    t = np.arange(len(r)) - samples
    k = np.clip(np.floor(t).astype(np.intp), 0, len(r) - 1)
    f = np.clip(t - np.floor(t), 0.0, 1.0)[:, None]
    f[t < 0] = 0.0
    return (1.0 - f) * r[k] + f * r[np.minimum(k + 1, len(r) - 1)]


def settle_padding(trajectory: FloatArray, hold_s: float, input_rate_hz: float) -> FloatArray:
    """Append a hold of ``hold_s`` seconds at the last point, so the output can settle."""
    n = int(round(hold_s * input_rate_hz))
    if n <= 0:
        return trajectory
    return np.vstack([trajectory, np.repeat(trajectory[-1:], n, axis=0)])
