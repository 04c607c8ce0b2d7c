"""Solver settings of the two stages: :class:`Stage1Settings` for (2.8), :class:`Stage2Settings`
for (2.10).

They are also the schemas of ``optim.stage1`` and ``optim.stage2`` (:mod:`ddtp.config.schema`):
each default is written here, once, and a YAML value overrides it.  This module imports nothing
heavy, so the config loads without CasADi, OSQP or torch.
"""

from __future__ import annotations

from dataclasses import dataclass

from ddtp.bounds import bounded


@dataclass
class Stage1Settings:
    """How (2.8) is transcribed and solved, whatever the contour.

    Attributes
    ----------
    tau_min_s
        Lower bound on each step (2.8d, kept strictly positive).
    rk4_substeps, rk4_max_h_lambda
        RK4 steps per interval Delta tau_k, and the bound h |lambda_max(A)| <= rk4_max_h_lambda on
        every substep h (so Delta tau_k has an upper bound): without it IPOPT can wander into step
        lengths where RK4 is inaccurate or unstable and the "model" no longer describes the stage.
    tolerance_penalty
        rho, seconds per millimetre of deviation beyond mu summed over the points: (2.8h) as an
        exact L1 penalty with slacks, so that the problem is feasible from any start (the
        identified model is non-minimum phase and cannot follow every corner within mu).
        ``None``: (2.8h) as a hard constraint.
    end_condition
        What happens after the last point, where the machine holds the last input r_N:
        ``"hold"``: the model's free response under the held r_N stays within mu of Xi_N (both
        local coordinates) at ``end_checks`` times over the problem's ``settle_s``: a linear
        constraint on (z_N, r_N), penalised like (2.8h);
        ``"rest"``: exact rest at the last point, z_N = -A^{-1} B r_N (over-demanding with a
        non-minimum-phase model);
        ``"free"``: nothing, as in (2.8): T then "ends" while the stage still moves, and it
        overshoots after the end.
    interval_checks
        Also constrain the output inside each interval (at 1/4, 1/2, 3/4 of it) to the chord's
        tolerance band.  Exact but slow for IPOPT; by default the step bound of
        :func:`ddtp.optim.stage1.max_step` keeps the output near the contour between the points.
    initial_guess
        The start of IPOPT (:func:`ddtp.optim.stage1.initial_guess`): ``"model_inverse"``, the
        linear model's inverse along the kinematic time law, so that its output starts on the
        contour; ``"constant_speed"``, the thesis's (Sec. 2.5): r the target geometry traversed at
        a constant speed, in the same time.
    initial_slowdown, initial_settle_s, initial_smoothing
        The initial guess: the kinematic time law slowed by this factor (both starts take its
        duration), the hold appended for the model inversion, and its input-smoothing weight.
    acceleration
        The discrete acceleration of (2.8j) (and of the input's limit): ``"thesis"``, its operator
        (gamma_{k+1} - 2 gamma_k + gamma_{k-1}) / (Delta tau_k Delta tau_{k+1}), which on the fixed spatial
        grid of (2.8) measures the path's turning, not the stage's acceleration (on a straight line it is
        0 whatever the time law, so a_max bounds only the centripetal part); ``"nonuniform"``, the second
        derivative on the uneven time grid, 2 (dgamma_{k+1} / Delta tau_{k+1} - dgamma_k / Delta tau_k) /
        (Delta tau_k + Delta tau_{k+1}), which bounds the tangential part too (the default: the thesis's
        letter r takes 0.807 / 0.473 s at a_max 1 / 3, 1.11-1.12 times the kinematic time law at those
        limits, which only a bound on the tangential acceleration gives; with its operator as written, a
        tenth of a_max changed T by a few per cent here).
    coarse_points
        A problem of more than 1.5 times this many points starts IPOPT from the solution of the same
        problem on this many (its time law and input interpolated in arc length, the model's states
        simulated along them: :func:`ddtp.optim.stage1.coarse_guess`), falling back to
        ``initial_guess`` if that solve fails; ``None``: never.  With the strictly causal model
        (D = 0) the fine problem from ``initial_guess`` wanders: letter r at a_max 1 converged at
        N = 250 and was infeasible after 784 iterations at N = 500, 3000 iterations at N = 1000.
    max_iterations
        IPOPT's iteration limit.
    """

    tau_min_s: float = bounded(1e-5, gt=0.0)
    rk4_substeps: int = bounded(8, ge=1)
    rk4_max_h_lambda: float = bounded(0.5, gt=0.0)
    tolerance_penalty: float | None = bounded(10.0, gt=0.0)
    end_condition: str = bounded("hold", choices=("hold", "rest", "free"))
    end_checks: int = bounded(10, ge=1)
    interval_checks: bool = False
    initial_guess: str = bounded("model_inverse", choices=("model_inverse", "constant_speed"))
    initial_slowdown: float = bounded(1.2, ge=1.0)
    initial_settle_s: float = bounded(0.2, ge=0.0)
    initial_smoothing: float = bounded(1e-2, ge=0.0)
    acceleration: str = bounded("nonuniform", choices=("thesis", "nonuniform"))
    coarse_points: int | None = bounded(300, ge=8)
    max_iterations: int = bounded(3000, ge=1)


@dataclass
class Stage2Settings:
    """Solver settings of the Gauss-Newton SQP of (2.10) (units: micrometres).

    Attributes
    ----------
    max_iterations
        SQP iterations at most.
    tolerance_penalty, limit_penalty
        rho of (2.10c) per um of excess over mu (objective in um^2), and of (2.10d-f) and the
        workspace per um of violation (much larger makes OSQP take far more iterations).
    trust_radius_um, min_trust_radius_um
        The initial trust radius Delta, and the radius below which the SQP stops.
    rel_tolerance, criticality_radius_um
        First-order optimal when chi <= rel_tolerance * phi, chi the decrease a step of at most
        Delta_c = criticality_radius_um achieves in the linearised problem.
    jacobian_smoothing_um, jacobian_samples
        The SQP's model takes the network's slope averaged over r + N(0, sigma^2) with sigma up to
        this (0: the exact slope, which holds only inside one linear region of the LeakyReLU
        network), over this many points (r and samples - 1 perturbations).
    accept_ratio
        A step is taken when the merit decreases by at least this fraction of the predicted decrease.
    osqp_eps_abs, osqp_eps_rel, osqp_max_iterations
        OSQP's tolerances (um and relative) and iteration limit.
    time_limit_s
        Wall time of one solve at most.
    input_smoothness
        w of + w ||D2 r||^2 (um^2 per um^2 of the input's second difference), not in (2.10) (0 is
        the thesis's problem): without it stage 2 exploits the ANN with chattering inputs.
    horizon_samples, horizon_commit_samples
        ``None``: the one-shot solve over all M input samples.  H: the thesis's receding horizon
        (Sec. 2.4, "a horizon of 11 steps"), H input samples optimised at a time, the window moving on
        by ``horizon_commit_samples`` (``None``: H // 2, at least 1) (:func:`ddtp.optim.stage2.solve_axis_receding`).
    """

    max_iterations: int = bounded(60, ge=1)
    tolerance_penalty: float = bounded(100.0, gt=0.0)
    limit_penalty: float = bounded(100.0, gt=0.0)
    trust_radius_um: float = bounded(100.0, gt=0.0)
    min_trust_radius_um: float = bounded(1.0e-3, gt=0.0)
    rel_tolerance: float = bounded(1.0e-3, gt=0.0)
    criticality_radius_um: float = bounded(0.1, gt=0.0)
    jacobian_smoothing_um: float = bounded(0.5, ge=0.0)
    jacobian_samples: int = bounded(4, ge=1)
    accept_ratio: float = bounded(0.1, gt=0.0, lt=1.0)
    osqp_eps_abs: float = bounded(1.0e-2, gt=0.0)
    osqp_eps_rel: float = bounded(1.0e-3, gt=0.0)
    osqp_max_iterations: int = bounded(10000, ge=1)
    time_limit_s: float = bounded(600.0, gt=0.0)
    input_smoothness: float = bounded(1.0, ge=0.0)
    horizon_samples: int | None = bounded(None, ge=1)
    horizon_commit_samples: int | None = bounded(None, ge=1)
