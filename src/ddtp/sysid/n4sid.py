"""N4SID subspace identification, MIMO, from many experiments, in bounded memory.

Written by hand (the thesis used MATLAB's ``n4sid``) because the available Python package,
``nfoursid``, builds the full block-Hankel matrices in memory, which does not scale to the
thesis's 6e6 samples.  Here the Gram matrix H H^T of the stacked block-Hankel matrix

    H = [U_p; U_f; Y_p; Y_f]       (2 i block rows of inputs, then of outputs)

is accumulated over experiments and column chunks, and its Cholesky factor L (H = L Q with
orthonormal Q) stands in for the LQ factorisation of Van Overschee & De Moor (1996): every
projection of row spaces is computed on rows of L.  Steps:

1. oblique projection O_i = Y_f /_{U_f} W_p, W_p = [U_p; Y_p];
2. SVD of O_i Pi_{U_f^perp} (MOESP-type weighting); its singular values guide the order n,
   the extended observability matrix is Gamma_i = U_1 S_1^{1/2};
3. C from the first block row of Gamma_i, A from its shift invariance;
4. B and D: with ``focus='simulation'`` (MATLAB's ``Focus`` option) by linear least squares on
   the simulation error of all experiments, each starting from rest (zero state, offset-free
   data); with ``focus='prediction'`` from the state sequences X_i, X_{i+1}.  D is fixed to zero
   by default (``feedthrough=False``, as MATLAB's ``Feedthrough`` option): the output y_k then
   depends on u_0 .. u_{k-1} only, as the stage's does (2.4); ``feedthrough=True`` estimates it.

The test suite checks it against ``nfoursid`` and against a known system's frequency response.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from numpy.typing import NDArray

from ddtp.sysid.lti import DiscreteLTI

FloatArray = NDArray[np.float64]

_COLUMN_CHUNK = 50_000


class N4SID:
    """Subspace identification of x_{k+1} = A x_k + B u_k, y_k = C x_k + D u_k.

    Parameters
    ----------
    order
        State dimension n.
    block_rows
        Number i of block rows of the past and future Hankel matrices (i > n).
    focus
        ``'simulation'`` (B, D by simulation-error least squares) or ``'prediction'``.
    dt
        Sample time in seconds, stored with the model.
    feedthrough
        ``False`` (the default, as MATLAB ``n4sid``'s): D = 0, a strictly causal model; ``True``:
        D estimated.

    Attributes
    ----------
    singular_values_ : (i l,) array
        Singular values of the weighted oblique projection (order selection).
    model_ : DiscreteLTI
        The identified model.
    n_samples_ : int
        Number of samples used.
    """

    def __init__(
        self,
        order: int = 4,
        block_rows: int = 20,
        focus: str = "simulation",
        dt: float = 1.0,
        feedthrough: bool = False,
    ) -> None:
        self.order = order
        self.block_rows = block_rows
        self.focus = focus
        self.dt = dt
        self.feedthrough = feedthrough

    # ----------------------------------------------------------------------------------------
    def fit(self, experiments: Sequence[tuple[FloatArray, FloatArray]]) -> N4SID:
        """Identify from experiments [(u (N, m), y (N, l)), ...]; returns ``self``."""
        if self.block_rows <= self.order:
            raise ValueError(f"block_rows ({self.block_rows}) must exceed the order ({self.order})")
        if self.focus not in ("simulation", "prediction"):
            raise ValueError(f"focus must be 'simulation' or 'prediction', got {self.focus!r}")
        exps = [(np.atleast_2d(np.asarray(u, float)), np.atleast_2d(np.asarray(y, float))) for u, y in experiments]
        i = self.block_rows
        exps = [(u, y) for u, y in exps if len(u) >= 2 * i + 1]
        if not exps:
            raise ValueError(f"no experiment is longer than 2 * block_rows = {2 * i} samples")
        m, l = exps[0][0].shape[1], exps[0][1].shape[1]
        self.n_inputs_, self.n_outputs_ = m, l
        gram = self._gram(exps, i, m, l)
        self.n_samples_ = int(sum(len(u) for u, _ in exps))
        k = gram.shape[0]
        jitter = 1e-12 * np.trace(gram) / k
        lower = np.linalg.cholesky(gram + jitter * np.eye(k))
        # row blocks of H (and of L)
        up = slice(0, i * m)
        uf = slice(i * m, 2 * i * m)
        yp = slice(2 * i * m, 2 * i * m + i * l)
        yf = slice(2 * i * m + i * l, 2 * i * (m + l))
        rows = lambda s: lower[s]  # noqa: E731 - coefficient rows of a block in Q coordinates
        w_p = np.vstack([rows(up), rows(yp)])
        o_i = _oblique(rows(yf), rows(uf), w_p)
        o_perp = o_i - _orth_proj(o_i, rows(uf))
        u_svd, s_svd, _ = np.linalg.svd(o_perp, full_matrices=False)
        self.singular_values_ = s_svd
        n = self.order
        gamma = u_svd[:, :n] * np.sqrt(s_svd[:n])
        c = gamma[:l]
        a = np.linalg.lstsq(gamma[:-l], gamma[l:], rcond=None)[0]
        if self.focus == "prediction":
            # state sequences X_i and X_{i+1} from the oblique projections (Van Overschee & De Moor, Algorithm 1)
            u_ii = lower[i * m : (i + 1) * m]
            y_ii = lower[2 * i * m + i * l : 2 * i * m + (i + 1) * l]
            wp_plus = np.vstack([lower[: (i + 1) * m], lower[2 * i * m : 2 * i * m + (i + 1) * l]])
            o_next = _oblique(lower[2 * i * m + (i + 1) * l :], lower[(i + 1) * m : 2 * i * m], wp_plus)
            x_i = np.linalg.pinv(gamma) @ o_i
            x_next = np.linalg.pinv(gamma[:-l]) @ o_next
            rhs = np.vstack([x_i, u_ii])
            ab = np.linalg.lstsq(rhs.T, x_next.T, rcond=None)[0].T
            a, b = ab[:, :n], ab[:, n:]
            if self.feedthrough:
                cd = np.linalg.lstsq(rhs.T, y_ii.T, rcond=None)[0].T
                c, d = cd[:, :n], cd[:, n:]
            else:
                c, d = np.linalg.lstsq(x_i.T, y_ii.T, rcond=None)[0].T, np.zeros((l, m))
        else:
            b, d = _fit_b_d(a, c, exps, self.feedthrough)
        self.model_ = DiscreteLTI(a, b, c, d, self.dt)
        return self

    # ----------------------------------------------------------------------------------------
    @staticmethod
    def _gram(exps: Sequence[tuple[FloatArray, FloatArray]], i: int, m: int, l: int) -> FloatArray:
        k = 2 * i * (m + l)
        gram = np.zeros((k, k))
        for u, y in exps:
            # windows of 2i consecutive samples: (j, channels, 2i)
            uw = sliding_window_view(u, 2 * i, axis=0)
            yw = sliding_window_view(y, 2 * i, axis=0)
            j = uw.shape[0]
            for lo in range(0, j, _COLUMN_CHUNK):
                hi = min(j, lo + _COLUMN_CHUNK)
                # rows ordered (block row, channel): U_{0|2i-1} then Y_{0|2i-1}
                hu = uw[lo:hi].transpose(2, 1, 0).reshape(2 * i * m, hi - lo)
                hy = yw[lo:hi].transpose(2, 1, 0).reshape(2 * i * l, hi - lo)
                h = np.vstack([hu, hy])
                gram += h @ h.T
        return gram


def _orth_proj(a: FloatArray, b: FloatArray) -> FloatArray:
    """A / B: orthogonal projection of the row space of A onto that of B (Q coordinates)."""
    coef = np.linalg.lstsq(b.T, a.T, rcond=None)[0]
    return (b.T @ coef).T


def _oblique(a: FloatArray, b: FloatArray, c: FloatArray) -> FloatArray:
    """A /_B C: oblique projection of A along B onto C (Q coordinates)."""
    m = np.vstack([c, b])
    coef = np.linalg.lstsq(m.T, a.T, rcond=None)[0].T  # a ~ coef @ m
    return coef[:, : c.shape[0]] @ c


def _fit_b_d(
    a: FloatArray, c: FloatArray, exps: Sequence[tuple[FloatArray, FloatArray]], feedthrough: bool
) -> tuple[FloatArray, FloatArray]:
    """Least-squares B (and D if ``feedthrough``, else D = 0) minimising the simulation error from
    rest, over all experiments."""
    n, l = a.shape[0], c.shape[0]
    m = exps[0][0].shape[1]
    p = n * m + (l * m if feedthrough else 0)
    import scipy.signal  # here, not at the top: it takes ~0.8 s to import, and every stage that loads a model paid it

    ata = np.zeros((p, p))
    atb = np.zeros(p)
    # transfer functions C (qI - A)^{-1} e_k, one denominator shared by all
    tfs = []
    for kk in range(n):
        e = np.zeros((n, 1))
        e[kk] = 1.0
        num, den = scipy.signal.ss2tf(a, e, c, np.zeros((l, 1)))
        tfs.append((num, den))
    for u, y in exps:
        cols = []
        for kk in range(n):
            num, den = tfs[kk]
            for j in range(m):
                resp = np.stack([scipy.signal.lfilter(num[o], den, u[:, j]) for o in range(l)], axis=1)
                cols.append(resp.ravel())
        for o in range(l if feedthrough else 0):
            for j in range(m):
                col = np.zeros_like(y)
                col[:, o] = u[:, j]
                cols.append(col.ravel())
        phi = np.stack(cols, axis=1)
        ata += phi.T @ phi
        atb += phi.T @ y.ravel()
    theta = scipy.linalg.solve(ata + 1e-14 * np.trace(ata) / p * np.eye(p), atb, assume_a="pos")
    b = theta[: n * m].reshape(n, m)
    d = theta[n * m :].reshape(l, m) if feedthrough else np.zeros((l, m))
    return b, d
