"""The ANN of Fig. 2.4: structure, offset-freedom, warm start, training, checkpoints."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.signal
import torch

from ddtp.errors import ModelFileError
from ddtp.model.ann import AxisANN, CausalMLP, ModelSpec, Scaling, count_weights
from ddtp.model.sensitivity import count_steps, staircase
from ddtp.model.train import train_axis

HIDDEN = [200, 200, 100, 100, 50, 25, 12, 6]


def spec(history=200, generation=1):
    return ModelSpec("nl2" if history == 200 else "nl1", "x", history, HIDDEN, 0.01, 400.0, generation)


def test_weight_counts_match_fig_2_4():
    assert count_weights(CausalMLP(200, HIDDEN)) == 117_322
    assert count_weights(CausalMLP(80, HIDDEN)) == 93_322
    acts = [m for m in CausalMLP(200, HIDDEN).modules() if isinstance(m, torch.nn.LeakyReLU)]
    assert len(acts) == 8 and all(a.negative_slope == 0.01 for a in acts)


def test_prediction_is_offset_free():
    torch.manual_seed(0)
    m = AxisANN(spec(), Scaling([1e-3] * 200, 0.0, 1e-4))
    r = 0.1 + 0.01 * np.sin(np.linspace(0, 6, 600))
    a = m.predict(r)[0]
    b = m.predict(r + 0.05)[0]
    np.testing.assert_allclose(b - a, 0.05, atol=1e-9)


def plant(r, nonlinear):
    """A toy 'stage': low-pass response, plus a velocity-dependent (friction-like) lag."""
    y = scipy.signal.lfilter([0.1], [1, -0.9], r - r[0]) + r[0]
    if nonlinear:
        v = np.gradient(r) * 400
        y = y - 20e-6 * np.tanh(v / 0.01)
    return y


def toy_data(count, nonlinear, seed):
    rng = np.random.default_rng(seed)
    ins, outs = [], []
    for _ in range(count):
        r = np.cumsum(scipy.signal.lfilter([0.02], [1, -0.98], rng.standard_normal(1500))) * 2e-4 + 0.1
        ins.append(r)
        outs.append(plant(r, nonlinear))
    return ins, outs


def train_cfg(cfg, **kw):
    return dataclasses.replace(cfg.train, **{"epochs": 3, "max_windows": 20_000, "eval_windows": 5_000, **kw})


def test_fir_warm_start_is_the_linear_least_squares_fit(cfg):
    ins, outs = toy_data(12, nonlinear=False, seed=1)
    res = train_axis(
        spec(),
        ins[:10],
        outs[:10],
        ins[10:],
        outs[10:],
        train_cfg(cfg, epochs=1, learning_rate=1e-9),
        torch.device("cpu"),
    )
    # a linear plant: the warm start alone predicts it almost exactly (sub-micrometre)
    assert res.epochs[0]["val_sigma_um"] < 0.5
    rand = train_axis(
        spec(),
        ins[:10],
        outs[:10],
        ins[10:],
        outs[10:],
        train_cfg(cfg, epochs=1, learning_rate=1e-9, init="random"),
        torch.device("cpu"),
    )
    assert rand.epochs[0]["val_sigma_um"] > 10 * res.epochs[0]["val_sigma_um"]


def test_training_learns_the_nonlinearity_and_resumes(cfg, tmp_path):
    ins, outs = toy_data(14, nonlinear=True, seed=2)
    tr, va = (ins[:11], outs[:11]), (ins[11:], outs[11:])
    first = train_axis(spec(), *tr, *va, train_cfg(cfg, epochs=1, learning_rate=1e-9), torch.device("cpu"))
    trained = train_axis(
        spec(), *tr, *va, train_cfg(cfg, epochs=8, batch_size=1024, learning_rate=3e-4), torch.device("cpu")
    )
    # the warm start is the best linear FIR; training must beat it on held-out data
    assert min(e["val_sigma_um"] for e in trained.epochs) < 0.85 * first.epochs[0]["val_sigma_um"]
    path = tmp_path / "x.pt"
    trained.model.save(path)
    loaded = AxisANN.load(path, expect={"history": 200, "rate_hz": 400.0})
    np.testing.assert_allclose(loaded.predict(va[0])[0], trained.model.predict(va[0])[0], atol=1e-12)
    resumed = train_axis(
        spec(generation=2), *tr, *va, train_cfg(cfg, epochs=1, learning_rate=1e-9), torch.device("cpu"), init=loaded
    )
    assert resumed.epochs[0]["val_sigma_um"] == pytest.approx(min(e["val_sigma_um"] for e in trained.epochs), rel=1e-3)


def test_the_same_model_saved_twice_gives_the_same_bytes(tmp_path):
    """So that a rerun of training leaves the stages below it nothing to redo (DVC compares hashes)."""
    torch.manual_seed(0)
    m = AxisANN(spec(), Scaling([1e-3] * 200, 0.0, 1e-4))
    m.save(tmp_path / "a.pt", extra={"training": {"best_val_sigma_um": 3.7}})
    m.save(tmp_path / "b.pt", extra={"training": {"best_val_sigma_um": 3.7}})
    assert (tmp_path / "a.pt").read_bytes() == (tmp_path / "b.pt").read_bytes()
    assert AxisANN.load(tmp_path / "b.pt").info == {"training": {"best_val_sigma_um": 3.7}}


def test_missing_or_mismatched_checkpoint_is_refused(tmp_path):
    with pytest.raises(ModelFileError, match="missing"):
        AxisANN.load(tmp_path / "nope.pt")
    m = AxisANN(spec(history=80), Scaling([1.0] * 80, 0.0, 1.0))
    m.save(tmp_path / "nl1.pt")
    with pytest.raises(ModelFileError, match="history=80"):
        AxisANN.load(tmp_path / "nl1.pt", expect={"history": 200})
    (tmp_path / "junk.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ModelFileError, match="not a readable"):
        AxisANN.load(tmp_path / "junk.pt")


class _Bf16BackwardLinear(torch.autograd.Function):
    """Reference: y = x W' + b in float32, its backward products rounded to bfloat16 (torch ops)."""

    @staticmethod
    def forward(ctx, x, w, b):
        ctx.save_for_backward(x.to(torch.bfloat16), w)
        return torch.addmm(b, x, w.t())

    @staticmethod
    def backward(ctx, g):
        x16, w = ctx.saved_tensors
        g16 = g.to(torch.bfloat16)
        return torch.mm(g16, w.to(torch.bfloat16)).float(), torch.mm(g16.t(), x16).float(), g.sum(0)


def test_mixed_precision_pass_is_the_torch_chain_with_bf16_backward_products():
    from ddtp.model.mixed_precision import mixed_forward

    torch.manual_seed(3)
    net = CausalMLP(80, HIDDEN)
    x, y = torch.randn(512, 80), torch.randn(512)
    grads = {}
    for name in ("mixed", "reference", "float32"):
        net.zero_grad()
        if name == "mixed":
            out = mixed_forward(net, x)
        elif name == "reference":
            h = x
            for layer in net.net:
                h = (
                    _Bf16BackwardLinear.apply(h, layer.weight, layer.bias)
                    if isinstance(layer, torch.nn.Linear)
                    else layer(h)
                )
            out = h.squeeze(-1)
        else:
            out = net(x)
        torch.nn.functional.mse_loss(out, y).backward()
        grads[name] = (out.detach(), [p.grad.clone() for p in net.parameters()])
    out_m, g_m = grads["mixed"]
    out_r, g_r = grads["reference"]
    out_f, g_f = grads["float32"]
    assert torch.equal(out_m, out_f)  # the forward pass is float32, bit for bit
    for a, b in zip(g_m, g_r):  # the same rounding as the reference chain
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-7)
    for a, b in zip(g_m, g_f):  # and within bfloat16's rounding of float32's gradients
        assert float((a - b).norm() / b.norm()) < 0.03


def test_staircase_of_a_linear_network_is_flat_and_a_kinked_one_is_not():
    """Fig. 3.10's residual: zero (to float32) for a network whose LeakyReLU slope is 1, i.e. affine."""
    torch.manual_seed(1)
    spec_lin = ModelSpec("nl1", "x", 80, [16, 8], 1.0, 400.0, 1)
    lin = AxisANN(spec_lin, Scaling([1e-4] * 80, 0.0, 1e-4))
    x, dev = staircase(lin, 1e-7, 100.0, 60)
    assert len(x) == 60 and x[0] == pytest.approx(80 * 1e-7) and x[-1] == pytest.approx(80 * 101e-7)
    assert np.abs(dev).max() < 1e-9 and count_steps(dev, 1e-9) == 0
    kinked = AxisANN(ModelSpec("nl1", "x", 80, [16, 8], 0.0, 400.0, 1), Scaling([1e-4] * 80, 0.0, 1e-4))
    _, dev = staircase(kinked, 1e-7, 100.0, 60)  # ReLU: as l grows, units switch and the output bends
    assert np.abs(dev).max() > 1e-7


def test_count_steps_counts_jumps_above_the_tolerance():
    dev = np.array([0.0, 0.0, 1.0, 1.0, 1.05, 3.0])
    assert count_steps(dev, 0.5) == 2 and count_steps(dev, 0.01) == 3 and count_steps(dev, 5.0) == 0


def train_toy(train_settings) -> np.ndarray:
    """The weights of the toy problem trained with ``train_settings`` (module level: a worker runs it)."""
    ins, outs = toy_data(14, nonlinear=True, seed=2)
    res = train_axis(spec(), ins[:11], outs[:11], ins[11:], outs[11:], train_settings, torch.device("cpu"))
    return torch.cat([p.detach().flatten() for p in res.model.net.parameters()]).numpy()


def test_training_gives_the_same_weights_in_the_stage_process_and_in_a_worker(cfg, monkeypatch):
    """ddtp.parallel.set_threads (``threads: 1``, what ddtp.cli sets for a stage): one axis trained in
    the stage's process, started on 4 torch threads, and two in worker processes (the axes side by
    side) give the same weights bit for bit; with the count left to each process they do not."""
    from threadpoolctl import threadpool_info, threadpool_limits

    from ddtp.parallel import BLAS_VARIABLES, process_map, set_threads

    for name in BLAS_VARIABLES:
        monkeypatch.delenv(name, raising=False)
    tc = train_cfg(cfg, batch_size=1024, learning_rate=3e-4)
    saved = torch.get_num_threads(), max(p["num_threads"] for p in threadpool_info() if p["user_api"] == "blas")
    try:
        torch.set_num_threads(4)
        set_threads(1)
        here = train_toy(tc)
        there = process_map(train_toy, [tc, tc], workers=2)
    finally:
        set_threads(0)
        torch.set_num_threads(saved[0])
        threadpool_limits(saved[1], user_api="blas")
    assert np.array_equal(here, there[0]) and np.array_equal(here, there[1])
