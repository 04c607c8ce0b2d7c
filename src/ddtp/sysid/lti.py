"""The linear time-invariant model (2.3): z' = A z + B r, gamma = C z + D r.

Identified in discrete time at the logging rate and returned in continuous time by the exact
inverse of the zero-order-hold discretisation (matrix logarithm of the ZOH block), so that the
first stage (2.8) can integrate it with RK4 at variable time steps, and :meth:`discretize`
recovers the identified discrete model exactly.

The model works on *offset-free* signals: input and output relative to the starting position,
where the machine rests (its DC gain is close to identity), see :meth:`LTIModel.predict`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from ddtp.errors import ModelFileError
from ddtp.io import read_json, write_json

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class DiscreteLTI:
    """x_{k+1} = Ad x_k + Bd u_k,  y_k = C x_k + D u_k, sample time ``dt`` seconds."""

    Ad: FloatArray
    Bd: FloatArray
    C: FloatArray
    D: FloatArray
    dt: float

    @property
    def order(self) -> int:
        return int(self.Ad.shape[0])

    def simulate(self, u: FloatArray, x0: FloatArray | None = None) -> FloatArray:
        """Output for input ``u`` (N, m) from state ``x0`` (zero by default), shape (N, l).

        Uses one IIR filter per input-output pair (``scipy.signal.lfilter``), which is exact for
        a zero initial state and much faster than a Python loop over samples.
        """
        import scipy.signal  # here, not at the top: it takes ~0.8 s to import, and every stage that loads a model paid it

        u = np.atleast_2d(np.asarray(u, dtype=float))
        n_out, n_in = self.C.shape[0], self.Bd.shape[1]
        y = u @ self.D.T
        for j in range(n_in):
            num, den = scipy.signal.ss2tf(self.Ad, self.Bd[:, j : j + 1], self.C, np.zeros((n_out, 1)))
            for c in range(n_out):
                y[:, c] += scipy.signal.lfilter(num[c], den, u[:, j])
        if x0 is not None and np.any(x0):
            x = np.asarray(x0, dtype=float)
            for k in range(len(u)):
                y[k] += self.C @ x
                x = self.Ad @ x
        return y

    def poles(self) -> NDArray[np.complex128]:
        return np.linalg.eigvals(self.Ad)

    def is_stable(self) -> bool:
        return bool(np.all(np.abs(self.poles()) < 1.0))

    def frequency_response(self, freqs_hz: FloatArray) -> NDArray[np.complex128]:
        """G(e^{j w dt}) at the given frequencies, shape (len(freqs), l, m)."""
        out = []
        n = self.order
        for f in np.asarray(freqs_hz, dtype=float):
            z = np.exp(2j * np.pi * f * self.dt)
            out.append(self.C @ np.linalg.solve(z * np.eye(n) - self.Ad, self.Bd) + self.D)
        return np.array(out)


@dataclass(frozen=True)
class LTIModel:
    """Continuous-time model (2.3) with hidden state z in R^n (n = 4 in the thesis)."""

    A: FloatArray
    B: FloatArray
    C: FloatArray
    D: FloatArray
    info: dict[str, Any]

    @property
    def order(self) -> int:
        return int(self.A.shape[0])

    @property
    def hold_delay_s(self) -> float:
        """delta = dt / 2 for a model identified at the period dt (``info["sample_rate_hz"]``; 0 when
        not recorded): how much later its output is than that of (2.3) driven by the input *linear*
        between the same samples.  The model is the ZOH inverse of the identified one, and a held input
        lags the linear one through the same samples by dt / 2 (exactly on a ramp; in general a phase
        of -w dt / 2 beside a gain sinc(w dt / 2) ~ 1), so a first-order hold of r, as stage 1's RK4
        (2.5) integrates it, has to be read delta later to be the identified model's hold."""
        rate = self.info.get("sample_rate_hz")
        return 0.5 / float(rate) if rate else 0.0

    def discretize(self, dt: float) -> DiscreteLTI:
        """Exact zero-order-hold discretisation via the matrix exponential."""
        n, m = self.B.shape
        block = np.zeros((n + m, n + m))
        block[:n, :n] = self.A
        block[:n, n:] = self.B
        e = scipy.linalg.expm(block * dt)
        return DiscreteLTI(e[:n, :n], e[:n, n:], self.C.copy(), self.D.copy(), dt)

    @classmethod
    def from_discrete(cls, d: DiscreteLTI, info: dict[str, Any] | None = None) -> LTIModel:
        """Invert the ZOH discretisation exactly with the matrix logarithm.

        Raises
        ------
        ValueError
            If Ad has an eigenvalue on the closed negative real axis (no real logarithm).
        """
        n, m = d.Bd.shape
        lam = np.linalg.eigvals(d.Ad)
        if np.any((np.abs(lam.imag) < 1e-12) & (lam.real <= 0)):
            raise ValueError("discrete model has a pole on the negative real axis; no continuous equivalent")
        block = np.eye(n + m)
        block[:n, :n] = d.Ad
        block[:n, n:] = d.Bd
        log = scipy.linalg.logm(block) / d.dt
        if np.max(np.abs(np.imag(log))) > 1e-8 * max(1.0, np.max(np.abs(log))):
            raise ValueError("matrix logarithm of the ZOH block is not real")
        log = np.real(log)
        return cls(log[:n, :n], log[:n, n:], d.C.copy(), d.D.copy(), dict(info or {}))

    def predict(self, r: FloatArray, dt: float) -> FloatArray:
        """Output gamma for an input r (N, 2) sampled at ``dt``, the stage at rest at r_0.

        Offset-free: the model sees r - r_0 from a zero state and r_0 is added back.
        """
        r = np.asarray(r, dtype=float)
        return r[0] + self.discretize(dt).simulate(r - r[0])

    def poles(self) -> NDArray[np.complex128]:
        return np.linalg.eigvals(self.A)

    def is_stable(self) -> bool:
        return bool(np.all(self.poles().real < 0.0))

    # ----------------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        return {
            "A": self.A.tolist(),
            "B": self.B.tolist(),
            "C": self.C.tolist(),
            "D": self.D.tolist(),
            "time": "continuous",
            "units": "SI (m, s); input r and output gamma offset-free",
            "info": self.info,
        }

    def save(self, path: str | Path) -> None:
        write_json(path, self.to_dict())

    @classmethod
    def load(cls, path: str | Path) -> LTIModel:
        p = Path(path)
        if not p.is_file():
            raise ModelFileError(p, "missing (expected the linear model written by the sysid stage)")
        data = read_json(p)
        try:
            mats = [np.asarray(data[k], dtype=float) for k in "ABCD"]
        except (KeyError, TypeError, ValueError) as exc:
            raise ModelFileError(p, f"not a linear model file (needs A, B, C, D): {exc}") from exc
        a, b, c, d = mats
        n = a.shape[0]
        if a.shape != (n, n) or b.shape[0] != n or c.shape[1] != n or d.shape != (c.shape[0], b.shape[1]):
            raise ModelFileError(p, f"inconsistent matrix shapes A{a.shape} B{b.shape} C{c.shape} D{d.shape}")
        return cls(a, b, c, d, dict(data.get("info", {})))
