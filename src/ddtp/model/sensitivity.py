"""The ANN's output and its exact input sensitivity dgamma/dr, for optimisation (2.10) and ILC.

The model (2.4) is causal with a window of h inputs: gamma_i = f(r_{i-h}, ..., r_{i-1}), with
r_{k<0} = r_0 (the stage waits at rest at r_0).  The Jacobian J = dgamma/dr is therefore banded
lower triangular (row i has non-zeros in columns i-h .. i-1, plus column 0 where the front
padding repeats r_0).  It is computed with one batched backward pass of torch autograd over all
windows at once: every window is an independent row of the batch, so the gradient of the sum of
the outputs with respect to the batch of windows is the stack of the per-window gradients.

A held tail (the input kept at r_{n-1} for ``tail`` samples after the end, as the machine does)
adds ``tail`` output rows whose windows repeat r_{n-1}; their sensitivities collect in column
n-1.  Nothing here is specific to one axis; each axis has its own network.
"""

from __future__ import annotations

import numpy as np
import torch
from numpy.typing import NDArray

from ddtp.model.ann import AxisANN, inverse_input_scale

FloatArray = NDArray[np.float64]


def window_index(n_inputs: int, n_outputs: int, history: int) -> NDArray[np.int64]:
    """(n_outputs, h) column of r feeding each window position: clip(i + j - h, 0, n_inputs - 1)."""
    i = np.arange(n_outputs)[:, None]
    j = np.arange(history)[None, :]
    return np.clip(i + j - history, 0, n_inputs - 1).astype(np.int64)


def output_and_jacobian(
    model: AxisANN, r: FloatArray, tail: int = 0, jacobian: bool = True
) -> tuple[FloatArray, FloatArray | None]:
    """gamma and dgamma/dr of one axis for the input trajectory ``r`` (n,), metres.

    Parameters
    ----------
    model
        The axis's network.
    r
        Input samples r_0 .. r_{n-1}.
    tail
        Extra output samples with the input held at r_{n-1}.
    jacobian
        Whether to compute J (otherwise only gamma, without autograd).

    Returns
    -------
    gamma : (n + tail,) array
        Predicted outputs gamma_0 .. gamma_{n+tail-1}, metres.
    J : (n + tail, n) array or None
        dgamma_i / dr_k (dimensionless).
    """
    r = np.asarray(r, dtype=float)
    n, h = len(r), model.spec.history
    n_out = n + tail
    idx = window_index(n, n_out, h)
    device = model.device
    inv = inverse_input_scale(model.scaling, device)
    w = torch.as_tensor(r, device=device)[torch.as_tensor(idx, device=device)]  # (n_out, h) float64
    last = w[:, -1]
    feats = ((w - last[:, None]) * inv).float()
    scale = model.scaling.output_scale_m
    model.net.eval()
    if not jacobian:
        with torch.no_grad():
            y = model.net(feats).double()
        gamma = (y * scale + model.scaling.output_mean_m + last).cpu().numpy()
        return gamma, None
    feats = feats.detach().requires_grad_(True)
    with torch.enable_grad():
        y = model.net(feats)
        (g,) = torch.autograd.grad(y.sum(), feats)
    gamma = (y.detach().double() * scale + model.scaling.output_mean_m + last).cpu().numpy()
    # d gamma_i / d w_ij = scale * g_ij * inv_j, and the offset-free window adds, at the latest
    # position j = h-1, 1 - scale * sum_j g_ij * inv_j
    gw = g.double() * inv[None, :] * scale
    gw[:, -1] += 1.0 - gw.sum(dim=1)
    jac = np.zeros((n_out, n))
    rows = np.broadcast_to(np.arange(n_out)[:, None], idx.shape)
    np.add.at(jac, (rows, idx), gw.cpu().numpy())
    return gamma, jac


def mean_jacobian(model: AxisANN, points: FloatArray, tail: int = 0) -> FloatArray:
    """The mean of dgamma/dr over the input trajectories in the rows of ``points`` (S, n), metres:
    (n + tail, n).  All S n_out windows go through the network in one batched pass, and since every
    trajectory has the same window pattern, their window gradients are averaged before they are
    scattered into J (one scatter instead of S)."""
    pts = np.atleast_2d(np.asarray(points, dtype=float))
    s_count, n = pts.shape
    h = model.spec.history
    n_out = n + tail
    idx = window_index(n, n_out, h)
    device = model.device
    inv = inverse_input_scale(model.scaling, device)
    w = torch.as_tensor(pts, device=device)[:, torch.as_tensor(idx, device=device)].reshape(-1, h)  # (S n_out, h)
    feats = ((w - w[:, -1:]) * inv).float().detach().requires_grad_(True)
    model.net.eval()
    with torch.enable_grad():
        (g,) = torch.autograd.grad(model.net(feats).sum(), feats)
    gw = g.double() * inv[None, :] * model.scaling.output_scale_m
    gw[:, -1] += 1.0 - gw.sum(dim=1)
    gw = gw.reshape(s_count, n_out, h).mean(dim=0).cpu().numpy()
    jac = np.zeros((n_out, n))
    rows = np.broadcast_to(np.arange(n_out)[:, None], idx.shape)
    np.add.at(jac, (rows, idx), gw)
    return jac


def smoothed_jacobian(
    model: AxisANN, r: FloatArray, tail: int, sigma_m: float, samples: int, rng: np.random.Generator
) -> FloatArray:
    """The mean of dgamma/dr at r and at ``samples - 1`` perturbations r + e, e ~ N(0, sigma^2 I):
    the slope of the network over a neighbourhood of r rather than inside the one linear region
    of the LeakyReLU network that r falls in (a Monte-Carlo estimate of the Jacobian of the
    network smoothed by a Gaussian), by :func:`mean_jacobian`.
    """
    r = np.asarray(r, dtype=float)
    pts = np.vstack([r, r + rng.normal(0.0, sigma_m, size=(samples - 1, len(r)))]) if samples > 1 else r[None, :]
    return mean_jacobian(model, pts, tail)


def staircase(
    model: AxisANN, l0: float, relative: float, points: int, float32_inputs: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """Fig. 3.10: x = h l and the network's output minus its least-squares line, for the ramp
    u = {l, 2l, ..., h l} (its h-sample window) over l in [l0, l0 (1 + relative)], ``points`` values.

    A piecewise-linear (LeakyReLU) network's kinks show as steps of the residual.

    ``float32_inputs`` rounds the absolute input positions to float32 first, as a network fed
    absolute positions in single precision sees them (at 80 m the float32 spacing is 7.6 um)."""
    h = model.spec.history
    ls = l0 * (1.0 + relative * np.linspace(0.0, 1.0, points))
    k = np.arange(1, h + 1)
    # one window per l: the output after the window u = {l, 2l, ..., h l}, i.e. at sample h
    trajs = [np.concatenate([l * k, [l * h]]) for l in ls]
    if float32_inputs:
        trajs = [t.astype(np.float32).astype(np.float64) for t in trajs]
    out = np.array([p[h] for p in model.predict(trajs)])
    x = ls * h
    fit = np.polyval(np.polyfit(x - x[0], out, 1), x - x[0])
    return x, out - fit


def count_steps(dev: np.ndarray, tol: float) -> int:
    """Jumps of the residual larger than ``tol`` between neighbouring points."""
    return int(np.sum(np.abs(np.diff(dev)) > tol))
