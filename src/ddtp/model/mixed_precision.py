"""Training arithmetic for the MLP of Fig. 2.4: forward pass in float32, backward products in bfloat16.

The forward pass must stay float32: the FIR pair of :func:`ddtp.model.train.fir_warm_start`
carries the linear part of the stage's response, hundreds of micrometres, through every layer,
and bfloat16's 8-bit mantissa would blur it by about a micrometre per layer (measured: bf16
autocast left the validation sigma at 9.3 um after 7 epochs, against 4.6 um in float32).  The
gradients only steer Adam and tolerate the rounding (the float32 and the mixed validation
curves agree to within run-to-run scatter), and the two backward products of every layer
(input and weight gradient) are two thirds of the multiply work; with AVX-512 BF16 / AMX they
run about 3x faster than in float32.

torch has no such mode (autocast casts the forward and the backward alike), so the network's
pass is one :class:`torch.autograd.Function` written here, with the elementwise work of each
layer fused into one compiled pass: forward, LeakyReLU in place and the bfloat16 copy its
backward needs; backward, the LeakyReLU mask, the bias gradient and the bfloat16 gradient.
Unfused, those casts and activations took as long as the matrix products (measured: 150 ms a
step, against 93 ms fused, batch 16k, one core).  The values are exactly those of the plain
chain ``Linear -> LeakyReLU`` with each Linear's backward products rounded to bfloat16
(``tests/test_ann.py`` checks it against that chain written with torch ops).

bfloat16 values live in ``uint16`` arrays (numba has no bfloat16 type): the upper half of the
float32 bits, rounded to nearest even.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np
import torch
from numpy.typing import NDArray

from ddtp.model.ann import CausalMLP


@numba.njit(cache=True, inline="always")
def _bf16_bits(u):  # pragma: no cover - compiled
    """float32 bits -> bfloat16 bits, round to nearest even (finite values)."""
    return np.uint16((u + np.uint32(0x7FFF) + ((u >> np.uint32(16)) & np.uint32(1))) >> np.uint32(16))


@numba.njit(cache=True)
def _to_bf16(x, out):  # pragma: no cover - compiled
    bits = x.view(np.uint32)
    for i in range(x.shape[0]):
        for j in range(x.shape[1]):
            out[i, j] = _bf16_bits(bits[i, j])


@numba.njit(cache=True)
def _leaky_relu_to_bf16(z, slope, out):  # pragma: no cover - compiled
    """z <- LeakyReLU(z) in place (float32, (batch, width)); out <- its bfloat16 bits."""
    bits = z.view(np.uint32)
    for i in range(z.shape[0]):
        for j in range(z.shape[1]):
            if not z[i, j] > 0:
                z[i, j] = z[i, j] * slope
        for j in range(z.shape[1]):
            out[i, j] = _bf16_bits(bits[i, j])


@numba.njit(cache=True)
def _leaky_relu_backward_bf16(grad, act, slope, out, bias_grad):  # pragma: no cover - compiled
    """Through a LeakyReLU: g' = g where its output ``act`` > 0, else slope g (g, act, out: bfloat16
    bits, (batch, width)); out <- bfloat16 bits of g'; bias_grad <- sum over the batch of g'."""
    width = grad.shape[1]
    acc = np.zeros(width)
    row = np.empty(width, dtype=np.uint32)
    for i in range(grad.shape[0]):
        for j in range(width):
            row[j] = np.uint32(grad[i, j]) << np.uint32(16)
        g = row.view(np.float32)
        for j in range(width):
            a = act[i, j]
            if not (a != 0 and a < 0x8000):  # not positive: the sign bit set, or zero
                g[j] = g[j] * slope
            acc[j] += g[j]
        for j in range(width):
            out[i, j] = _bf16_bits(row[j])
    for j in range(width):
        bias_grad[j] = acc[j]


def _bf16(a: NDArray[np.uint16]) -> torch.Tensor:
    return torch.from_numpy(a.view(np.int16)).view(torch.bfloat16)


def _bits(t: torch.Tensor) -> NDArray[np.uint16]:
    return t.contiguous().view(torch.int16).numpy().view(np.uint16)


class _MixedMLP(torch.autograd.Function):
    """``Linear, LeakyReLU, ..., Linear`` on (batch, h) float32 windows; parameters as inputs."""

    @staticmethod
    def forward(ctx: Any, x: torch.Tensor, slope: np.float32, *params: torch.Tensor) -> torch.Tensor:
        weights, biases = params[0::2], params[1::2]
        x16 = np.empty(x.shape, dtype=np.uint16)
        _to_bf16(x.detach().contiguous().numpy(), x16)
        inputs16 = [x16]  # each layer's input in bfloat16, for its weight gradient
        h = x.detach()
        for k, (w, b) in enumerate(zip(weights, biases)):
            z = torch.addmm(b.detach(), h, w.detach().t())
            if k < len(weights) - 1:
                z16 = np.empty(z.shape, dtype=np.uint16)
                _leaky_relu_to_bf16(z.numpy(), slope, z16)
                inputs16.append(z16)
            h = z
        ctx.inputs16, ctx.slope = inputs16, slope
        ctx.save_for_backward(*weights)
        return h

    @staticmethod
    def backward(ctx: Any, grad: torch.Tensor) -> tuple[Any, ...]:
        weights = ctx.saved_tensors
        inputs16, slope = ctx.inputs16, ctx.slope
        n = len(weights)
        grads: list[torch.Tensor | None] = [None] * (2 * n)
        grads[2 * n - 1] = grad.sum(0)
        g16 = grad.to(torch.bfloat16)
        for k in range(n - 1, -1, -1):
            if k < n - 1:  # g16 is the gradient at layer k's LeakyReLU output
                width = weights[k].shape[0]
                out, bias = np.empty((g16.shape[0], width), dtype=np.uint16), np.empty(width, dtype=np.float32)
                _leaky_relu_backward_bf16(_bits(g16), inputs16[k + 1], slope, out, bias)
                grads[2 * k + 1] = torch.from_numpy(bias)
                g16 = _bf16(out)
            grads[2 * k] = torch.mm(g16.t(), _bf16(inputs16[k])).float()
            if k > 0:
                g16 = torch.mm(g16, weights[k].detach().to(torch.bfloat16))
        return (None, None, *grads)


def mixed_forward(net: CausalMLP, x: torch.Tensor) -> torch.Tensor:
    """``net(x)`` (CPU, float32 (batch, h) -> (batch,)) whose backward products are bfloat16.

    The module and its state dict are the network's own; only the arithmetic of its gradient
    differs (module docstring)."""
    linears = [m for m in net.net if isinstance(m, torch.nn.Linear)]
    slopes = {m.negative_slope for m in net.net if isinstance(m, torch.nn.LeakyReLU)}
    if len(slopes) != 1 or len(linears) != len(net.net) // 2 + 1:
        raise ValueError("mixed_forward expects Linear, LeakyReLU, ..., Linear with one negative slope")
    params = [p for m in linears for p in (m.weight, m.bias)]
    return _MixedMLP.apply(x, np.float32(slopes.pop()), *params).squeeze(-1)
