"""Gradient models F(u) ~ grad f(u) (3.9a) for the OB-ILC step, on the lifted input u = (u_x, u_y).

A trajectory of N samples of both axes is lifted into one vector, axis-major:
u = (u_x(0), ..., u_x(N-1), u_y(0), ..., u_y(N-1)), and likewise the output p.  Every model
returns F as a scipy CSC matrix (2N x 2N) with a *fixed sparsity pattern* for a given N, so that
the QP (3.10) can update its values in place (OSQP refactors without a new symbolic analysis).

- :class:`LiftedLinearGradient` (LM): the n4sid model (2.3) discretised at the input rate, in
  lifted form: the block lower-triangular Toeplitz matrix of its Markov parameters
  h_0 = D, h_k = C Ad^(k-1) Bd, both axes and their (small) coupling.  Constant in u.  Markov
  parameters below ``rtol`` times the largest are dropped (1e-6: 200 taps of 314 at 400 Hz).
- :class:`ANNGradient` (NL1, NL2): the per-axis networks' exact Jacobian at u_k
  (:func:`ddtp.model.sensitivity.output_and_jacobian`): block diagonal, each block banded with
  the network's history plus column 0 (the rest before the start repeats u(0)).
- :class:`SmoothedANNGradient` (beyond the thesis): the same networks' Jacobian averaged over
  Gaussian perturbations of the input (a Monte-Carlo smoothing of f, as in "SmoothGrad").  A
  LeakyReLU network is piecewise linear: its exact Jacobian is the slope of whichever linear
  region u_k falls in (the thesis blames NL1's poor ILC gradients on this, Fig. 3.10).  The
  average over a perturbation of standard deviation ``sigma_m`` is the Jacobian of f convolved
  with that Gaussian, a slope over the regions nearby.

All models check that their rate matches the trajectory's; NL1/NL2 also carry their history.
Second derivatives are zero for every model here (H = 0 in (3.9b), as in the thesis).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from ddtp.errors import ArgumentError, DdtpError
from ddtp.model.ann import AxisANN, load_pair
from ddtp.model.sensitivity import mean_jacobian, output_and_jacobian, window_index
from ddtp.sysid import LTIModel

FloatArray = NDArray[np.float64]


class GradientModel(Protocol):
    """What the OB-ILC step needs of a model: F(u) (2N x 2N, fixed pattern) and whether it is constant."""

    name: str
    rate_hz: float
    constant: bool

    def jacobian(self, u: FloatArray) -> sp.csc_matrix:
        """F at the input trajectory ``u`` (N, 2), metres; dimensionless."""
        ...


def markov_parameters(lti: LTIModel, rate_hz: float, n: int) -> FloatArray:
    """h_0 .. h_{n-1} (n, 2, 2) of the ZOH discretisation at ``rate_hz``: h_0 = D, h_k = C Ad^(k-1) Bd."""
    d = lti.discretize(1.0 / rate_hz)
    out = np.empty((n, d.C.shape[0], d.Bd.shape[1]))
    out[0] = d.D
    x = d.Bd.copy()
    for k in range(1, n):
        out[k] = d.C @ x
        x = d.Ad @ x
    return out


class LiftedLinearGradient:
    """LM: the lifted linear model, F = block Toeplitz of the Markov parameters (constant)."""

    constant = True

    def __init__(self, lti: LTIModel, rate_hz: float, rtol: float = 1e-6, name: str = "LM") -> None:
        self.name, self.rate_hz, self.lti, self.rtol = name, float(rate_hz), lti, rtol
        self._cache: dict[int, sp.csc_matrix] = {}

    @classmethod
    def load(cls, path: str | Path, rate_hz: float, **kw: Any) -> LiftedLinearGradient:
        """LM from a saved linear model (``LTIModel.save``)."""
        return cls(LTIModel.load(path), rate_hz, **kw)

    def matrix(self, n: int) -> sp.csc_matrix:
        """The lifted matrix G (2n x 2n) with y = y_rest + G (u - u(0)) for a stage at rest at u(0)."""
        if n in self._cache:
            return self._cache[n]
        h = markov_parameters(self.lti, self.rate_hz, n)
        big = np.abs(h).max(axis=(1, 2))
        taps = int(np.nonzero(big >= self.rtol * big.max())[0].max()) + 1
        # block (a, b) is lower-triangular Toeplitz, G_ab(i, j) = h_{i-j, a, b} for 0 <= i - j < taps;
        # offset-free (the stage rests at u(0) before the start): y_a(i) = u_a(0) + sum_b,j G_ab(i, j) (u_b(j) - u_b(0)),
        # so column 0 of each block becomes h_i + delta_ab - sum_{k <= min(i, taps-1)} h_k (built as triplets:
        # a sparse matrix indexed entry by entry took minutes for the validation set's long trajectories)
        i = np.arange(n)
        k = np.arange(taps)
        j = i[:, None] - k[None, :]
        inside = j >= 0
        bi, bj, bk = (
            np.broadcast_to(i[:, None], j.shape)[inside],
            j[inside],
            np.broadcast_to(k[None, :], j.shape)[inside],
        )
        band = bj >= 1
        rows, cols, vals = [], [], []
        for a in range(2):
            for b in range(2):
                toeplitz = sp.csr_matrix((h[bk, a, b], (bi, bj)), shape=(n, n))
                toeplitz.sort_indices()
                col0 = (
                    np.where(i < taps, h[np.minimum(i, taps - 1), a, b], 0.0) + (1.0 if a == b else 0.0)
                ) - np.asarray(toeplitz.sum(axis=1)).ravel()
                rows += [a * n + bi[band], a * n + i]
                cols += [b * n + bj[band], np.full(n, b * n)]
                vals += [h[bk[band], a, b], col0]
        g = sp.csc_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(2 * n, 2 * n))
        g.eliminate_zeros()
        g = g.tocsc()
        g.sort_indices()
        self._cache[n] = g
        return g

    def jacobian(self, u: FloatArray) -> sp.csc_matrix:
        return self.matrix(len(u))

    def predict(self, u: FloatArray) -> FloatArray:
        """The model's output (N, 2) for ``u`` (N, 2), the stage at rest at u(0) (offset-free)."""
        return self.lti.predict(u, 1.0 / self.rate_hz)

    def predict_lifted(self, u: FloatArray) -> FloatArray:
        """The same output through the lifted form the ILC uses, y = u(0) + G (u - u(0)) (G with the
        Markov parameters below ``rtol`` of the largest dropped): equal to :meth:`predict` but for them."""
        n = len(u)
        y = self.matrix(n) @ np.concatenate([u[:, 0] - u[0, 0], u[:, 1] - u[0, 1]])
        return np.column_stack([y[:n], y[n:]]) + u[0]


class ANNGradient:
    """NL1 / NL2: the exact Jacobian of the per-axis networks at u_k (block diagonal, banded)."""

    constant = False

    def __init__(self, models: tuple[AxisANN, AxisANN], name: str | None = None) -> None:
        hist = {m.spec.history for m in models}
        rates = {m.spec.rate_hz for m in models}
        if len(hist) != 1 or len(rates) != 1:
            raise ArgumentError(
                "models", f"the x and y networks differ in history {sorted(hist)} or rate {sorted(rates)}"
            )
        self.models = models
        self.history = hist.pop()
        self.rate_hz = float(rates.pop())
        self.name = name or models[0].spec.name.upper()
        self._pattern: dict[int, tuple[sp.csc_matrix, NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]] = {}

    @classmethod
    def load(cls, path: str | Path, rate_hz: float, **kw: Any) -> ANNGradient:
        """From a checkpoint folder of the x and y networks (``ddtp.model.ann.load_pair``), checked
        against the trajectory's rate; ``kw`` as the constructor's."""
        return cls(load_pair(path, rate_hz=float(rate_hz)), **kw)

    def pattern(self, n: int) -> tuple[sp.csc_matrix, NDArray[np.int64], NDArray[np.int64], NDArray[np.int64]]:
        """The fixed structural pattern for N = n: (matrix, block, row, col) of its stored entries."""
        if n not in self._pattern:
            idx = window_index(n, n, self.history)
            rows = np.broadcast_to(np.arange(n)[:, None], idx.shape).ravel()
            cols = idx.ravel()
            one = sp.coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n)).tocsc()
            one.sum_duplicates()
            one.sort_indices()
            pat = sp.block_diag([one, one], format="csc")
            pat.sort_indices()
            coo = pat.tocoo()
            # CSC order of the entries: column-major, rows sorted
            order = np.lexsort((coo.row, coo.col))
            r, c = coo.row[order], coo.col[order]
            block = (c >= n).astype(np.int64)
            self._pattern[n] = (pat, block, r - block * n, c - block * n)
        return self._pattern[n]

    def axis_jacobians(self, u: FloatArray) -> list[FloatArray]:
        return [output_and_jacobian(m, u[:, k])[1] for k, m in enumerate(self.models)]  # type: ignore[misc]

    def _assemble(self, jacs: list[FloatArray], n: int) -> sp.csc_matrix:
        pat, block, r, c = self.pattern(n)
        vals = np.where(block == 0, jacs[0][r, c], jacs[1][r, c])
        out = pat.copy()
        out.data = vals.astype(float)
        return out

    def jacobian(self, u: FloatArray) -> sp.csc_matrix:
        u = np.asarray(u, dtype=float)
        return self._assemble(self.axis_jacobians(u), len(u))

    def predict(self, u: FloatArray) -> FloatArray:
        return np.column_stack([m.predict([u[:, k]])[0] for k, m in enumerate(self.models)])


class SmoothedANNGradient(ANNGradient):
    """The networks' Jacobian averaged over u + e, e ~ N(0, sigma^2 I): grad of f smoothed by a Gaussian.

    A fixed seed gives the same perturbations at every iteration (a deterministic model)."""

    def __init__(
        self, models: tuple[AxisANN, AxisANN], sigma_m: float, samples: int, seed: int = 0, name: str | None = None
    ) -> None:
        super().__init__(models, name=name or f"{models[0].spec.name.upper()}-smooth")
        if not sigma_m > 0:
            raise ArgumentError("sigma_m", f"the smoothing needs sigma_m > 0, got {sigma_m}")
        if samples < 1:
            raise ArgumentError("samples", f"the smoothing needs samples >= 1, got {samples}")
        self.sigma_m, self.samples, self.seed = float(sigma_m), int(samples), int(seed)

    def jacobian(self, u: FloatArray) -> sp.csc_matrix:
        u = np.asarray(u, dtype=float)
        rng = np.random.default_rng(self.seed)
        pts = np.stack([u + rng.normal(0.0, self.sigma_m, size=u.shape) for _ in range(self.samples)])  # (S, N, 2)
        # all samples of an axis in one batched pass (ddtp.model.sensitivity.mean_jacobian)
        return self._assemble([mean_jacobian(m, pts[:, :, k]) for k, m in enumerate(self.models)], len(u))


def check_rate(model: GradientModel, rate_hz: float) -> None:
    """Refuse a model whose rate differs from the trajectory's (one line)."""
    if abs(model.rate_hz - rate_hz) > 1e-9:
        raise ArgumentError(
            "rate_hz",
            f"the gradient model {model.name} runs at {model.rate_hz:g} Hz, the trajectory at {rate_hz:g} Hz",
        )


def from_spec(spec: Mapping[str, Any], rate_hz: float, root: str | Path = ".") -> GradientModel:
    """A gradient model from its spec: ``_target_``, a loader of this module (``LiftedLinearGradient.load``,
    ``ANNGradient.load``, ``SmoothedANNGradient.load``, as a dotted path), ``path``, its saved model
    (relative to ``root``), and the loader's other keyword arguments (``rtol``, ``sigma_m``, ``name``, ...);
    built by ``hydra.utils.instantiate`` at the trajectory's rate ``rate_hz``.

    Raises
    ------
    ArgumentError
        Naming the spec's field: ``_target_`` (missing, or not a loader that builds with these
        arguments), ``path`` (missing), or the loader's own argument (``sigma_m``, ...).
    """
    from hydra.errors import InstantiationException
    from hydra.utils import instantiate

    for field in ("_target_", "path"):
        if field not in spec:
            raise ArgumentError(field, f"a gradient model's spec needs {field} (it has {sorted(spec)})")
    try:
        return instantiate(dict(spec), path=str(Path(root) / spec["path"]), rate_hz=float(rate_hz))
    except InstantiationException as exc:
        if isinstance(exc.__cause__, DdtpError):
            raise exc.__cause__ from None
        raise ArgumentError("_target_", " ".join(str(exc).split())) from exc


def from_specs(
    specs: Mapping[str, Mapping[str, Any]], names: Sequence[str], rate_hz: float, root: str | Path = "."
) -> dict[str, GradientModel]:
    """The gradient models ``names`` (each once, in order) from ``specs`` (name -> spec): :func:`from_spec`
    of each.

    Raises
    ------
    ArgumentError
        Naming ``<name>`` (no spec of that name) or ``<name>.<field>`` (:func:`from_spec`'s field).
    """
    out: dict[str, GradientModel] = {}
    for name in names:
        if name not in specs:
            raise ArgumentError(name, f"no gradient model of that name (there are {sorted(specs)})")
        try:
            out[name] = from_spec(specs[name], rate_hz, root)
        except ArgumentError as exc:
            raise ArgumentError(f"{name}.{exc.argument}", exc.message) from exc
    return out
