"""Training of the per-axis ANN (Sec. 2.3): 80/20 split by trajectory, MSE, Adam, decaying LR.

Windows are gathered on the fly from the concatenated input series (a batch of 16k windows is one
indexing operation), so memory holds the series, not the (windows x history) matrix.  Training
is resumable: a previous generation's checkpoint seeds the weights and keeps its scaling, as the
retraining cycle (generation k -> k+1) needs.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch
from numpy.typing import NDArray
from tqdm.auto import tqdm

from ddtp.config.schema import TrainConfig
from ddtp.model.ann import AxisANN, ModelSpec, Scaling, WindowSource, build_windows, count_weights
from ddtp.model.mixed_precision import mixed_forward
from ddtp.names import AXES
from ddtp.parallel import process_map

if TYPE_CHECKING:
    from ddtp.experiments.dataset import TrajectorySet

EpochCallback = Callable[[int, dict[str, float]], None]


@dataclass
class TrainResult:
    """A trained axis model and how training went."""

    model: AxisANN
    epochs: list[dict[str, float]] = field(default_factory=list)
    samples_per_s: float = 0.0
    epoch_s: float = 0.0
    train_windows: int = 0
    best_epoch: int = 0
    roofline_samples_per_s: float = 0.0  # :func:`matmul_roofline`, measured beside the training


def prediction_errors(
    model: AxisANN, inputs: Sequence[NDArray[np.float64]], outputs: Sequence[NDArray[np.float64]]
) -> NDArray[np.float64]:
    """gamma - gamma_hat over all samples of all trajectories (one axis), metres."""
    pred = model.predict(list(inputs))
    return np.concatenate([np.asarray(g) - p for g, p in zip(outputs, pred)])


def fir_warm_start(
    model: AxisANN, series: NDArray[np.float64], starts: NDArray[np.int64], targets: NDArray[np.float64]
) -> float:
    """Initialise the network so that it starts as the least-squares linear FIR predictor.

    The windows are linear in r, and most of the stage's response is linear: a randomly
    initialised deep LeakyReLU net spends many epochs rediscovering that linear part.  Instead
    two units of every hidden layer carry the least-squares FIR fit z = w^T x + b of the scaled
    window x and its negative: with LeakyReLU slope a, phi(z) - phi(-z) = (1 + a) z exactly, so
    the pair passes z through every layer linearly, with values of order one.  The other units
    keep their random initialisation, cut off from the pair, and their output weights are shrunk
    by 0.01.  The architecture and weight count of Fig. 2.4 are unchanged; training then learns
    the nonlinear remainder.  (Written by hand: it is an initialisation, not a library feature.)
    Returns the RMS of the FIR fit in scaled output units.
    """
    h = model.spec.history
    sc = model.scaling
    inv = 1.0 / np.asarray(sc.input_scale_m)
    w = series[starts[:, None] + np.arange(h)[None, :]]
    x = (w - w[:, -1:]) * inv
    y = (targets - sc.output_mean_m) / sc.output_scale_m
    a = np.column_stack([x[:, :-1], np.ones(len(x))])  # the last position is always 0
    sol = np.linalg.lstsq(a, y, rcond=None)[0]
    coef = np.append(sol[:-1], 0.0)
    intercept = float(sol[-1])
    fit = x @ coef + intercept
    g = 1.0 / (1.0 + model.spec.negative_slope)
    linears = [m for m in model.net.modules() if isinstance(m, torch.nn.Linear)]
    with torch.no_grad():
        first = linears[0]
        first.weight[0] = torch.as_tensor(coef, dtype=first.weight.dtype)
        first.weight[1] = -first.weight[0]
        first.bias[0], first.bias[1] = intercept, -intercept
        for layer in linears[1:-1]:
            layer.weight[:, :2] = 0.0
            layer.weight[:2] = 0.0
            layer.weight[0, 0], layer.weight[0, 1] = g, -g
            layer.weight[1, 0], layer.weight[1, 1] = -g, g
            layer.bias[:2] = 0.0
        last = linears[-1]
        last.weight.mul_(0.01)
        last.weight[0, 0], last.weight[0, 1] = g, -g
        last.bias[0] = 0.0
    return float(np.sqrt(np.mean((fit - y) ** 2)))


def train_axis(
    spec: ModelSpec,
    train_inputs: Sequence[NDArray[np.float64]],
    train_outputs: Sequence[NDArray[np.float64]],
    val_inputs: Sequence[NDArray[np.float64]],
    val_outputs: Sequence[NDArray[np.float64]],
    cfg: TrainConfig,
    device: torch.device,
    init: AxisANN | None = None,
    on_epoch: EpochCallback | None = None,
    progress: bool = False,
) -> TrainResult:
    """Train one axis's network.

    Parameters
    ----------
    spec
        Architecture and metadata of the model to train.
    train_inputs, train_outputs, val_inputs, val_outputs
        Per-trajectory arrays of this axis (metres).
    cfg
        Training settings.
    device
        Torch device.
    init
        A previous generation's model to continue from (its scaling is kept).
    on_epoch
        Called with (epoch, metrics) after every epoch (MLflow logging).
    """
    rng = np.random.default_rng(cfg.seed)
    gen = torch.Generator(device="cpu").manual_seed(cfg.seed)
    series, starts, _, targets = build_windows(train_inputs, train_outputs, spec.history)
    assert targets is not None
    if len(starts) > cfg.max_windows:
        keep = np.sort(rng.choice(len(starts), cfg.max_windows, replace=False))
        starts, targets = starts[keep], targets[keep]
    if init is not None:
        scaling = init.scaling
        model = AxisANN(spec, scaling)
        model.net.load_state_dict(init.net.state_dict())
    else:
        sample = rng.choice(len(starts), min(len(starts), 50_000), replace=False)
        offs_np = np.arange(spec.history)
        w = series[starts[sample, None] + offs_np[None, :]]
        w = w - w[:, -1:]
        scale = np.maximum(w.std(axis=0), 1e-9)
        scale[-1] = max(float(scale[:-1].min()) if len(scale) > 1 else 1.0, 1e-9)  # always 0: any scale
        scaling = Scaling(
            input_scale_m=[float(x) for x in scale],
            output_mean_m=float(targets.mean()),
            output_scale_m=float(max(targets.std(), 1e-9)),
        )
        with torch.random.fork_rng(devices=[]):  # seeded initial weights, global RNG untouched
            torch.manual_seed(cfg.seed)
            model = AxisANN(spec, scaling)
        if cfg.init == "linear_fir":
            fir_warm_start(model, series, starts[sample], targets[sample])
    model.to(device)

    vs, vstarts, _, vtargets = build_windows(val_inputs, val_outputs, spec.history)
    assert vtargets is not None
    if len(vstarts) > cfg.eval_windows:
        vkeep = np.sort(rng.choice(len(vstarts), cfg.eval_windows, replace=False))
        vstarts, vtargets = vstarts[vkeep], vtargets[vkeep]

    windows = WindowSource(series, scaling, spec.history, device)
    val_windows = WindowSource(vs, scaling, spec.history, device)
    y_t = torch.as_tensor(
        (targets - scaling.output_mean_m) / scaling.output_scale_m, dtype=torch.float32, device=device
    )
    starts_t = torch.as_tensor(starts)

    opt = torch.optim.Adam(model.net.parameters(), lr=cfg.learning_rate)
    sched = torch.optim.lr_scheduler.ExponentialLR(opt, gamma=cfg.lr_decay)
    loss_fn = torch.nn.MSELoss()
    net = model.net
    # bfloat16 backward products on the CPU (ddtp.model.mixed_precision); on a GPU float32 throughout
    mixed = cfg.backward_precision == "bf16" and device.type == "cpu"
    forward = (lambda x: mixed_forward(net, x)) if mixed else net  # noqa: E731
    result = TrainResult(
        model=model,
        train_windows=len(starts),
        roofline_samples_per_s=matmul_roofline(spec, cfg.batch_size, "bf16" if mixed else "fp32", device),
    )
    best = (np.inf, None)
    n = len(starts)
    total_time = 0.0
    bar = tqdm(range(1, cfg.epochs + 1), desc=f"train {spec.name} {spec.axis}", disable=not progress, leave=False)
    for epoch in bar:
        model.net.train()
        t0 = time.perf_counter()
        perm = torch.randperm(n, generator=gen)
        running, batches = 0.0, 0
        for lo in range(0, n, cfg.batch_size):
            bi = perm[lo : lo + cfg.batch_size]
            x = windows.batch(starts_t[bi].numpy())
            opt.zero_grad(set_to_none=True)
            loss = loss_fn(forward(x), y_t[bi.to(device)])
            loss.backward()
            if cfg.grad_clip > 0:
                torch.nn.utils.clip_grad_norm_(model.net.parameters(), cfg.grad_clip)
            opt.step()
            running += float(loss.detach())
            batches += 1
        if device.type == "cuda":
            torch.cuda.synchronize()
        dt = time.perf_counter() - t0
        total_time += dt
        sched.step()
        val_err = _errors(model, val_windows, vstarts, vtargets, scaling)
        metrics = {
            "train_loss": running / max(batches, 1),
            "val_mu_um": float(val_err.mean() * 1e6),
            "val_sigma_um": float(val_err.std() * 1e6),
            "lr": float(opt.param_groups[0]["lr"]),
            "epoch_s": dt,
            "samples_per_s": n / dt,
        }
        result.epochs.append(metrics)
        if on_epoch is not None:
            on_epoch(epoch, metrics)
        bar.set_postfix(val_sigma_um=f"{metrics['val_sigma_um']:.2f}")
        if metrics["val_sigma_um"] < best[0]:
            best = (metrics["val_sigma_um"], {k: v.detach().clone() for k, v in model.net.state_dict().items()})
            result.best_epoch = epoch
    if best[1] is not None:
        model.net.load_state_dict(best[1])
    result.epoch_s = total_time / cfg.epochs
    result.samples_per_s = n * cfg.epochs / total_time
    return result


def matmul_roofline(
    spec: ModelSpec, batch_size: int, backward_precision: str, device: torch.device, repeats: int = 5
) -> float:
    """Samples per second if a training step took only its matrix products (the roofline).

    Times, for one batch, what :func:`train_axis` must multiply: every layer's forward product
    in float32 and its two backward products (input gradient, none for the first layer, and
    weight gradient) in ``backward_precision``, on operands already in that precision, with
    torch's current threads.  Everything else a step does (activations, casts, the loss, Adam,
    gradient clipping, gathering windows) is overhead against it.  Best of ``repeats``.
    """
    dims = [spec.history, *spec.hidden, 1]
    bdt = torch.bfloat16 if backward_precision == "bf16" else torch.float32
    gen = torch.Generator().manual_seed(0)
    acts = [torch.randn(batch_size, d, generator=gen).to(device) for d in dims]
    weights = [torch.randn(dims[i + 1], dims[i], generator=gen).to(device) for i in range(len(dims) - 1)]
    bias = [torch.zeros(d, device=device) for d in dims[1:]]
    acts16, weights16 = [a.to(bdt) for a in acts], [w.to(bdt) for w in weights]

    def products() -> None:
        for i, w in enumerate(weights):
            torch.addmm(bias[i], acts[i], w.t())
            torch.mm(acts16[i + 1].t(), acts16[i])
            if i > 0:
                torch.mm(acts16[i + 1], weights16[i])
        if device.type == "cuda":
            torch.cuda.synchronize()

    products()
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        products()
        best = min(best, time.perf_counter() - t0)
    return batch_size / best


@dataclass
class AxisJob:
    """One axis's training run for :func:`train_axes` (the arguments of :func:`train_axis`)."""

    spec: ModelSpec
    train_inputs: list[NDArray[np.float64]]
    train_outputs: list[NDArray[np.float64]]
    val_inputs: list[NDArray[np.float64]]
    val_outputs: list[NDArray[np.float64]]
    init: AxisANN | None = None


def axis_jobs(
    spec: ModelSpec,
    train: TrajectorySet,
    val: TrajectorySet,
    init: Sequence[AxisANN] | None = None,
) -> list[AxisJob]:
    """One :class:`AxisJob` per axis of :data:`ddtp.names.AXES` (``spec`` with that axis): axis ``k``
    learns column ``k`` of r and gamma of the ``train`` trajectories, is validated on ``val``'s, and
    continues from ``init[k]`` where ``init`` is given."""
    return [
        AxisJob(
            dataclasses.replace(spec, axis=ax),
            [t.r[:, k] for t in train],
            [t.gamma[:, k] for t in train],  # type: ignore[index]
            [t.r[:, k] for t in val],
            [t.gamma[:, k] for t in val],  # type: ignore[index]
            init=None if init is None else init[k],
        )
        for k, ax in enumerate(AXES)
    ]


def epoch_metrics(log_metrics: Callable[..., None]) -> Callable[[str, int, dict[str, float]], None]:
    """An ``on_epoch`` for :func:`train_axes` that passes each epoch's metrics of an axis to
    ``log_metrics(values, step=epoch)`` as ``<axis>_<name>`` (``x_val_sigma_um`` at step 2)."""

    def on_epoch(axis: str, epoch: int, values: dict[str, float]) -> None:
        log_metrics({f"{axis}_{key}": v for key, v in values.items()}, step=epoch)

    return on_epoch


def train_axes(
    jobs: Sequence[AxisJob],
    cfg: TrainConfig,
    device: torch.device,
    on_epoch: Callable[[str, int, dict[str, float]], None] | None = None,
    workers: int = 0,
) -> list[TrainResult]:
    """Train several axes; on the CPU each in its own process, the cores shared out among them.

    The axes' networks are independent, so on a 2-core CPU two single-threaded processes keep
    both cores busy with whole batches (one process of two threads leaves the second idle
    through every elementwise op and optimiser step), and a fixed thread count per network makes
    its training repeatable.  ``workers``: processes at once (0: one per core,
    :func:`ddtp.parallel.process_map`).  On a GPU the axes train one after the other.
    ``on_epoch(axis, epoch, metrics)`` is called for every epoch, in order, once an axis is done.
    """
    if device.type != "cpu":
        workers = 1
    results = process_map(_train_job, [(job, cfg, device) for job in jobs], workers)
    if on_epoch is not None:
        for job, res in zip(jobs, results):
            for e, m in enumerate(res.epochs, start=1):
                on_epoch(job.spec.axis, e, m)
    return results


def _train_job(args: tuple[AxisJob, TrainConfig, torch.device]) -> TrainResult:
    job, cfg, device = args
    return train_axis(
        job.spec,
        job.train_inputs,
        job.train_outputs,
        job.val_inputs,
        job.val_outputs,
        cfg,
        device,
        init=job.init,
        progress=True,
    )


def _errors(
    model: AxisANN,
    windows: WindowSource,
    starts: NDArray[np.int64],
    targets: NDArray[np.float64],
    scaling: Scaling,
    batch: int = 65536,
) -> NDArray[np.float64]:
    model.net.eval()
    out = np.empty(len(starts))
    with torch.no_grad():
        for lo in range(0, len(starts), batch):
            out[lo : lo + batch] = model.net(windows.batch(starts[lo : lo + batch])).double().cpu().numpy()
    pred = out * scaling.output_scale_m + scaling.output_mean_m
    return np.asarray(targets - pred)


CLOCK_KEYS = ("samples_per_s", "roofline_samples_per_s", "epoch_s")  # the entries of describe() a rerun changes


def describe(result: TrainResult) -> dict[str, Any]:
    """Summary numbers of a training run (those in :data:`CLOCK_KEYS` are timings, the rest repeat)."""
    last = result.epochs[-1] if result.epochs else {}
    return {
        "epochs": len(result.epochs),
        "best_epoch": result.best_epoch,
        "train_windows": result.train_windows,
        "samples_per_s": result.samples_per_s,
        "roofline_samples_per_s": result.roofline_samples_per_s,
        "epoch_s": result.epoch_s,
        "final_train_loss": last.get("train_loss"),
        "best_val_sigma_um": min((e["val_sigma_um"] for e in result.epochs), default=None),
    }


def training_summary(result: TrainResult) -> dict[str, Any]:
    """:func:`describe`, the network's weight count and the validation sigma of every epoch (µm)."""
    return {
        **describe(result),
        "weights": count_weights(result.model.net),
        "val_sigma_um_per_epoch": [e["val_sigma_um"] for e in result.epochs],
    }


def save_checkpoints(
    models: Mapping[str, AxisANN], summaries: Mapping[str, dict[str, Any]], folder: Path
) -> list[Path]:
    """Each axis's network to ``<folder>/<axis>.pt`` (moved to the CPU first), with its summary as
    ``extra["training"]``, less the clock's entries (:data:`CLOCK_KEYS`): a rerun writes the same
    bytes, so the stages below it are skipped (``ddtp.repro``, ``dvc repro``).  Returns the files."""
    files = []
    for ax, model in models.items():
        training = {k: v for k, v in summaries[ax].items() if k not in CLOCK_KEYS}
        files.append(Path(folder) / f"{ax}.pt")
        model.to(torch.device("cpu")).save(files[-1], extra={"training": training})
    return files
