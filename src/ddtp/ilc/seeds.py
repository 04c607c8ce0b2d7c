"""OB-ILC runs repeated over seeds of the process noise: mean +- sd, and the thesis's two findings tested.

A campaign repeats every run (gradient model x start x step-size rate c) once per seed of the
process's non-repeating noise, w in (3.1) for the simulations and the twin's own force noise for
its experiments.  Seed s is the same noise stream for every run of a campaign (common random
numbers), so two gradient models are compared on the same draws: the difference per seed is paired.

- :func:`summarise`: the rms curve of one run over its seeds (mean, sd; a run that stopped early,
  e.g. on a failed QP, counts up to its last trial).
- :func:`compare`: is ``a`` lower than ``b`` (the thesis's "LM gradients converge faster and lower
  than NL1", Sec. 3.6)?  The paired differences d_s = b_s - a_s, their mean d and the 95 %
  confidence interval d +- t_{0.975, n-1} sd(d) / sqrt(n) (Student's t); *lower* when the interval
  lies above 0, *higher* when below, otherwise *indistinguishable* (always so for one seed).
- :func:`best_rate`: is the best step-size rate c of eta_k = eta_0 k^-c (3.11) inside a range (the
  thesis's "c between 0.3 and 0.6", Fig. 3.9)?  The best c inside and the best c outside (lowest mean)
  compared as above.  Both are picked on the same seeds they are then compared on, so the interval is
  a little optimistic for whichever side is picked; and a claim tested in several comparisons
  (:func:`finding`) fails on any one of them, each at 5 %.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import stats

from ddtp.status import SolverStatus

FloatArray = NDArray[np.float64]

LOWER, HIGHER, TIE = "lower", "higher", "indistinguishable"


@dataclass(frozen=True)
class SeedSummary:
    """One run's rms per trial over its seeds [µm]: ``rms`` (seeds, trials), NaN past a seed's last trial.

    A seed that stopped early (a failed QP) counts with its last trial's rms from then on, in the mean
    and sd per trial as in :meth:`at`, so the curve's last point and the value after the last iteration
    are the same number."""

    rms: FloatArray

    @property
    def seeds(self) -> int:
        return int(self.rms.shape[0])

    @property
    def trials(self) -> FloatArray:
        """How many trials each seed ran."""
        return np.sum(np.isfinite(self.rms), axis=1)

    @property
    def filled(self) -> FloatArray:
        """``rms`` with each seed's last trial carried forward over the NaN after it."""
        out = self.rms.copy()
        for row, n in zip(out, self.trials):
            row[n:] = row[n - 1]
        return out

    @property
    def mean(self) -> FloatArray:
        return self.filled.mean(axis=0)

    @property
    def sd(self) -> FloatArray:
        """Sample standard deviation (ddof 1) over the seeds per trial; 0 for one seed."""
        return self.filled.std(axis=0, ddof=1) if self.seeds > 1 else np.zeros(self.rms.shape[1])

    def at(self, k: int | None) -> FloatArray:
        """Each seed's rms after ``k`` iterations (its last trial where it stopped before; ``None``: the last)."""
        f = self.filled
        return f[:, -1] if k is None else f[:, min(k, f.shape[1] - 1)]


def summarise(curves: Sequence[Sequence[float]]) -> SeedSummary:
    """Stack the rms curves of one run's seeds (lists of different lengths allowed) into a :class:`SeedSummary`."""
    if not curves or any(len(c) == 0 for c in curves):
        raise ValueError("every seed needs at least its first trial's rms")
    if any(not np.all(np.isfinite(c)) for c in curves):
        raise ValueError("an rms curve holds NaN or inf")
    width = max(len(c) for c in curves)
    rms = np.full((len(curves), width), np.nan)
    for s, c in enumerate(curves):
        rms[s, : len(c)] = np.asarray(c, dtype=float)
    return SeedSummary(rms)


def combined_status(statuses: Sequence[str]) -> SolverStatus:
    """One status for a run's seeds: the first that is not converged or out of iterations (a failure
    on any seed shows), else ``converged`` when every seed converged, else ``max_iterations``."""
    st = [SolverStatus(s) for s in statuses]
    for s in st:
        if s not in (SolverStatus.CONVERGED, SolverStatus.MAX_ITERATIONS):
            return s
    return (
        SolverStatus.CONVERGED if st and all(s is SolverStatus.CONVERGED for s in st) else SolverStatus.MAX_ITERATIONS
    )


@dataclass(frozen=True)
class Comparison:
    """``a`` against ``b`` on the same seeds: d = mean(b - a), its 95 % interval, the verdict for ``a``."""

    a_mean: float
    a_sd: float
    b_mean: float
    b_sd: float
    diff: float  # mean of b_s - a_s
    half_width: float  # of the 95 % confidence interval of diff (inf for one seed: nothing is known)
    seeds: int

    @property
    def verdict(self) -> str:
        """``a`` is *lower*, *higher* or *indistinguishable* (the interval contains 0)."""
        if self.diff - self.half_width > 0:
            return LOWER
        if self.diff + self.half_width < 0:
            return HIGHER
        return TIE


def sample_sd(v: Sequence[float] | FloatArray) -> float:
    """The sample standard deviation (ddof 1) of the seeds' values; 0 for one seed."""
    a = np.asarray(v, dtype=float)
    return float(np.std(a, ddof=1)) if len(a) > 1 else 0.0


def compare(a: Sequence[float], b: Sequence[float], confidence: float = 0.95) -> Comparison:
    """Paired comparison of two runs' values on the same seeds (see the module's docstring)."""
    av, bv = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if av.shape != bv.shape or av.ndim != 1 or len(av) == 0:
        raise ValueError(f"paired values need the same seeds: {av.shape} vs {bv.shape}")
    d = bv - av
    n = len(d)
    half = float(stats.t.ppf(0.5 + confidence / 2, n - 1) * np.std(d, ddof=1) / np.sqrt(n)) if n > 1 else float("inf")
    return Comparison(float(av.mean()), sample_sd(av), float(bv.mean()), sample_sd(bv), float(d.mean()), half, n)


HOLDS, FAILS, NOT_SHOWN = "holds", "does not hold", "not shown"


def finding(verdicts: Sequence[str]) -> str:
    """A claim tested in several comparisons (each *lower* where the claim's side is lower): *holds* when
    it is lower in every one, *does not hold* when the other side is lower in any, else *not shown*."""
    if not verdicts:
        raise ValueError("a finding needs at least one comparison")
    if any(v == HIGHER for v in verdicts):
        return FAILS
    return HOLDS if all(v == LOWER for v in verdicts) else NOT_SHOWN


@dataclass(frozen=True)
class RateVerdict:
    """The best step-size rate inside ``[lo, hi]`` against the best outside it, on the same seeds."""

    lo: float
    hi: float
    best_c: float  # the lowest mean over all rates
    inside_c: float
    outside_c: float | None  # None when every rate lies inside
    comparison: Comparison | None  # inside (a) vs outside (b)

    @property
    def verdict(self) -> str:
        """*lower* (the range holds the best rate), *higher* (a rate outside is better) or *indistinguishable*
        (also when every rate lies in the range: nothing to compare it with)."""
        return TIE if self.comparison is None else self.comparison.verdict


def best_rate(c: Sequence[float], values: Sequence[Sequence[float]], lo: float, hi: float) -> RateVerdict:
    """``values[i]``: the seeds' rms for rate ``c[i]`` (same seeds for every rate)."""
    cs = np.asarray(c, dtype=float)
    v = np.asarray(values, dtype=float)
    if v.ndim != 2 or len(cs) != v.shape[0]:
        raise ValueError(f"one row of seeds per rate: {len(cs)} rates, values {v.shape}")
    inside = (cs >= lo - 1e-12) & (cs <= hi + 1e-12)
    if not inside.any():
        raise ValueError(f"no rate in [{lo:g}, {hi:g}] among {cs.tolist()}")
    means = v.mean(axis=1)
    i_in = int(np.flatnonzero(inside)[np.argmin(means[inside])])
    best = float(cs[int(np.argmin(means))])
    if inside.all():
        return RateVerdict(lo, hi, best, float(cs[i_in]), None, None)
    i_out = int(np.flatnonzero(~inside)[np.argmin(means[~inside])])
    return RateVerdict(lo, hi, best, float(cs[i_in]), float(cs[i_out]), compare(v[i_in], v[i_out]))
