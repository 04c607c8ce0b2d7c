"""Running OB-ILC against a process: the trial loop of Algorithm 1, and two stand-in processes.

A *process* is any callable u (N, 2) -> y (N, 2), metres: the stage twin, a model with a
non-repeating disturbance (the thesis's simulations use NL2), a real machine, or a replay of
logged files.  :func:`run_trials` runs ``iterations`` SQP steps, i.e. ``iterations + 1``
trials (the last one measures the final input), and never loses what it has measured: a QP that
fails ends the run with its status, the trials so far kept.

A *campaign* (Sec. 3.5, 3.6) is a plan of runs, gradient model x initialisation x step-size rate c
(:func:`campaign_plan`), each once per seed of the process noise (:func:`noise_stream`: seed s is the
same stream for every run, so runs compare on the same draws): :func:`campaign_jobs` from the starts of
:func:`read_starts`, run side by side by :func:`run_jobs`, summarised by :mod:`ddtp.ilc.summary`.
"""

from __future__ import annotations

import dataclasses
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ddtp.errors import DataError
from ddtp.ilc.obilc import OBILC, ILCSolveError, IterationRecord, rms_error_um
from ddtp.ilc.settings import ILCSettings
from ddtp.io import read_npz
from ddtp.status import SolverStatus

FloatArray = NDArray[np.float64]
Process = Callable[[FloatArray], FloatArray]


@dataclass
class TrialRun:
    """What one ILC run measured: rms per trial (trial 0 is the initial input) and the QP records."""

    rms_um: list[float] = field(default_factory=list)
    records: list[IterationRecord] = field(default_factory=list)
    first: tuple[FloatArray, FloatArray] | None = None  # (u, y) of trial 0
    last: tuple[FloatArray, FloatArray] | None = None  # (u, y) of the last trial
    status: SolverStatus = SolverStatus.MAX_ITERATIONS
    message: str = ""  # why it stopped, in words (the QP's error when one failed)
    wall_s: float = 0.0  # the whole run: trials and SQP steps

    @property
    def reduction(self) -> float:
        """rms of trial 0 over rms of the last trial."""
        return self.rms_um[0] / self.rms_um[-1]

    def metrics(self) -> dict[str, float]:
        """rms of trial 0 and of the last trial [um] and their ratio, as a run logs them."""
        return {"rms_before_um": self.rms_um[0], "rms_after_um": self.rms_um[-1], "reduction": self.reduction}


def run_trials(
    ilc: OBILC, process: Process, iterations: int, on_trial: Callable[[int, float], None] | None = None
) -> TrialRun:
    """Trial, SQP step, trial, ... (Algorithm 1) for ``iterations`` steps or until ``ilc.done``."""
    out = TrialRun()
    for k in range(iterations + 1):
        u = ilc.input
        y = np.asarray(process(u), dtype=float)
        rms = rms_error_um(y, ilc.target)
        out.rms_um.append(rms)
        if on_trial is not None:
            on_trial(k, rms)
        if k == 0:
            out.first = (u, y)
        out.last = (u, y)
        if k == iterations:
            break
        if ilc.done:
            out.status = SolverStatus.CONVERGED if ilc.converged else SolverStatus.MAX_ITERATIONS
            break
        try:
            ilc.step(y)
        except ILCSolveError as exc:
            out.status, out.message = SolverStatus.QP_FAILED, str(exc)
            break
    out.records = list(ilc.history)
    if ilc.converged:
        out.status = SolverStatus.CONVERGED
    return out


@dataclass
class ILCJob:
    """One OB-ILC run: start :func:`ddtp.ilc.init` from ``u0`` and take ``iterations`` steps on
    ``process`` (which carries its own random generator, so a job gives the same run wherever it runs)."""

    target: FloatArray
    u0: FloatArray | None
    model: object  # a GradientModel
    settings: object  # ILCSettings
    process: Process
    iterations: int


def run_job(job: ILCJob) -> TrialRun:
    """:func:`run_trials` for one job."""
    from ddtp.ilc.obilc import init

    t0 = time.perf_counter()
    ilc = init(job.target, job.model, job.settings, u0=job.u0)  # type: ignore[arg-type]
    out = run_trials(ilc, job.process, job.iterations)
    out.wall_s = time.perf_counter() - t0
    return out


def run_jobs(jobs: list[ILCJob], workers: int = 0) -> list[TrialRun]:
    """The runs of a campaign side by side (:func:`ddtp.parallel.process_map`), results in order."""
    from ddtp.parallel import process_map

    return process_map(run_job, jobs, workers)


class ModelProcess:
    """A model as the true process, y = f(u) + w with w iid N(0, sigma^2) per sample and axis (3.1)."""

    def __init__(self, predict: Process, disturbance_m: float, rng: np.random.Generator) -> None:
        self.predict, self.sigma, self.rng = predict, float(disturbance_m), rng

    def __call__(self, u: FloatArray) -> FloatArray:
        y = self.predict(u)
        return y + self.rng.normal(0.0, self.sigma, size=y.shape) if self.sigma > 0 else y


class TwinProcess:
    """The stage twin as the true process (the thesis's experiments): one run per trial."""

    def __init__(self, twin: object, rng: np.random.Generator) -> None:
        self.twin, self.rng = twin, rng

    def __call__(self, u: FloatArray) -> FloatArray:
        import warnings

        with warnings.catch_warnings():
            # the start from rest uses the machine's limit, above its recommended one: expected here
            warnings.filterwarnings("ignore", message=".*exceed the recommended limits.*")
            return self.twin.run([u], self.rng)[0]  # type: ignore[attr-defined]


def campaign_plan(gradients: Sequence[str], inits: Sequence[str], c: Sequence[float]) -> list[tuple[str, str, float]]:
    """The runs of a campaign: every (gradient model, initialisation, step-size rate c), in that nesting."""
    return [(g, i, rate) for g in gradients for i in inits for rate in c]


def noise_stream(seed: int, s: int) -> np.random.Generator:
    """Noise stream ``s`` of a process seeded ``seed``: the child ``s`` of its seed sequence, the same for
    every run of a campaign, so that its runs compare on the same draws (:mod:`ddtp.ilc.seeds`)."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(s,)))


def read_starts(
    path: str | os.PathLike[str], duration: str, inits: Sequence[str], writer: str = "the stage that writes it"
) -> dict[str, tuple[FloatArray, FloatArray]]:
    """Initialisation -> (target Xi, initial input u_0), (N, 2) each [m], of each of ``inits`` at the
    duration named ``duration``, from a file of initial inputs (``<duration>/<init>/target`` and ``/u0``,
    :func:`ddtp.ilc.inits.campaign_inits`).

    Raises
    ------
    DataError
        No such file, or one without an initialisation of ``inits``; ``writer`` (what writes the file) is
        named in the message.
    """
    arrays = read_npz(path, f"missing (expected the initial inputs written by {writer})")
    for i in inits:
        if f"{duration}/{i}/u0" not in arrays:
            raise DataError(path, f"holds no initial input {duration}/{i} (rerun {writer} for this campaign)")
    return {i: (arrays[f"{duration}/{i}/target"], arrays[f"{duration}/{i}/u0"]) for i in inits}


def campaign_jobs(
    plan: Sequence[tuple[str, str, float]],
    seeds: Sequence[int],
    starts: Mapping[str, tuple[FloatArray, FloatArray]],
    models: Mapping[str, object],
    settings: ILCSettings,
    iterations: int,
    make_process: Callable[[np.random.Generator], Process],
    process_seed: int,
) -> list[ILCJob]:
    """Every run of ``plan`` once per seed, seed-major (job ``k * len(plan) + j``: run ``j`` on ``seeds[k]``).

    Parameters
    ----------
    starts
        Initialisation -> (target Xi, initial input u_0), (N, 2) each [m].
    models
        Gradient key of the plan -> its gradient model.
    settings
        Algorithm 1's settings; each run takes its c, and ``iterations`` as ``max_iterations``.
    make_process
        The true process on a noise stream (:func:`noise_stream` of ``process_seed``).
    """
    return [
        ILCJob(
            starts[i][0],
            starts[i][1],
            models[g],
            dataclasses.replace(settings, c=c, max_iterations=iterations),
            make_process(noise_stream(process_seed, s)),
            iterations,
        )
        for s in seeds
        for (g, i, c) in plan
    ]
