"""The high-fidelity nonlinear model (2.4): one causal feed-forward ANN per axis (Fig. 2.4).

    gamma_i = f_nlm(r_{i-h}, ..., r_{i-1}),   h = 200 (500 ms at 400 Hz)

Architecture exactly as Fig. 2.4: h inputs, hidden layers 200, 200, 100, 100, 50, 25, 12, 6
with LeakyReLU(0.01) and biases, one output: 117,322 weights for h = 200 (NL2) and 93,322 for
h = 80 (NL1, the 200 ms model of Chapter 3).

Inputs are offset-free and scaled: the window is taken relative to the latest input r_{i-1},
and the network predicts gamma_i - r_{i-1}, so the model does not depend on where in the
workspace a shape lies.  Before the first sample the stage rests at r_0 (r_{k<0} = r_0).
"""

from __future__ import annotations

import io
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numba
import numpy as np
import torch
from numpy.typing import NDArray
from torch import nn

from ddtp.errors import ModelFileError
from ddtp.model.architecture import ModelSpec


def select_device(name: str = "auto") -> torch.device:
    """``auto``: CUDA when present, CPU otherwise."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ModelFileError("cuda", "device 'cuda' requested but torch sees no CUDA device")
    return torch.device(name)


class CausalMLP(nn.Module):
    """Fully connected network h -> hidden... -> 1 with LeakyReLU activations (Fig. 2.4)."""

    def __init__(self, history: int, hidden: Sequence[int], negative_slope: float = 0.01) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        width = history
        for h in hidden:
            layers += [nn.Linear(width, h), nn.LeakyReLU(negative_slope)]
            width = h
        layers.append(nn.Linear(width, 1))
        self.net = nn.Sequential(*layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x: (batch, history) scaled windows -> (batch,) scaled predictions."""
        return self.net(x).squeeze(-1)


def count_weights(module: nn.Module) -> int:
    """Number of trainable parameters (weights and biases)."""
    return sum(p.numel() for p in module.parameters() if p.requires_grad)


@dataclass
class Scaling:
    """Affine scaling of windows and targets (metres -> network units).

    ``input_scale_m`` holds one scale per window position (the standard deviation of
    r_{i-h+k} - r_{i-1} over the training windows): recent samples differ from r_{i-1} by
    micrometres to millimetres, old ones by centimetres, and a common scale would squash the
    recent ones the prediction depends on most.
    """

    input_scale_m: list[float]
    output_mean_m: float
    output_scale_m: float


class AxisANN:
    """f_nlm for one axis, with its scaling; numpy in, numpy out (metres)."""

    def __init__(self, spec: ModelSpec, scaling: Scaling, net: CausalMLP | None = None) -> None:
        self.spec = spec
        self.scaling = scaling
        self.net = net if net is not None else CausalMLP(spec.history, spec.hidden, spec.negative_slope)
        self.info: dict[str, Any] = {}

    @property
    def device(self) -> torch.device:
        return next(self.net.parameters()).device

    def to(self, device: torch.device) -> AxisANN:
        self.net.to(device)
        return self

    # ----------------------------------------------------------------------------------------
    def predict(
        self, r_axis: Sequence[NDArray[np.float64]] | NDArray[np.float64], batch: int = 65536
    ) -> list[NDArray[np.float64]]:
        """Predicted gamma (one axis) for each input trajectory r (n,), metres."""
        if isinstance(r_axis, np.ndarray) and r_axis.ndim == 1:
            trajs = [np.asarray(r_axis, dtype=float)]
        else:
            trajs = [np.asarray(r, dtype=float) for r in r_axis]
        series, starts, last, _ = build_windows(trajs, None, self.spec.history)
        windows = WindowSource(series, self.scaling, self.spec.history, self.device)
        out = np.empty(len(starts))
        self.net.eval()
        with torch.no_grad():
            for lo in range(0, len(starts), batch):
                y = self.net(windows.batch(starts[lo : lo + batch])).double().cpu().numpy()
                out[lo : lo + batch] = y * self.scaling.output_scale_m + self.scaling.output_mean_m
        pred = out + last
        split = np.cumsum([len(r) for r in trajs])[:-1]
        return list(np.split(pred, split))

    # ----------------------------------------------------------------------------------------
    def save(self, path: str | Path, extra: dict[str, Any] | None = None) -> None:
        from ddtp.io import atomic_path

        payload = {
            "spec": asdict(self.spec),
            "scaling": asdict(self.scaling),
            "state_dict": {k: v.detach().cpu() for k, v in self.net.state_dict().items()},
            "info": {**self.info, **(extra or {})},
        }
        # through a buffer: torch.save names the archive's folder after the file, and the atomic
        # temporary file has a random name; so the same model always gives the same bytes (a rerun
        # of training leaves the stages below it nothing to redo)
        buf = io.BytesIO()
        torch.save(payload, buf)
        with atomic_path(path) as tmp:
            Path(tmp).write_bytes(buf.getvalue())

    @classmethod
    def load(cls, path: str | Path, expect: dict[str, Any] | None = None, device: str = "cpu") -> AxisANN:
        """Load a checkpoint; ``expect`` lists spec fields that must match (e.g. history, rate)."""
        p = Path(path)
        if not p.is_file():
            raise ModelFileError(p, "missing (expected an ANN checkpoint written by the train stage)")
        try:
            payload = torch.load(p, map_location=device, weights_only=True)
            spec = ModelSpec(**payload["spec"])
            scaling = Scaling(**payload["scaling"])
        except Exception as exc:
            raise ModelFileError(p, f"not a readable ANN checkpoint: {str(exc).strip().splitlines()[0]}") from exc
        for key, value in (expect or {}).items():
            have = getattr(spec, key)
            if have != value:
                raise ModelFileError(p, f"model has {key}={have!r}, expected {value!r}")
        model = cls(spec, scaling)
        model.net.load_state_dict(payload["state_dict"])
        model.info = dict(payload.get("info", {}))
        return model.to(torch.device(device))


def load_pair(folder: str | Path, device: str = "cpu", **expect: Any) -> tuple[AxisANN, AxisANN]:
    """The x and y networks of a checkpoint folder (``x.pt``, ``y.pt``, as the train stage writes
    them), each checked for its axis and the spec fields in ``expect`` (e.g. ``rate_hz=400.0``,
    ``history=200``), and the two for the same history and rate."""
    folder = Path(folder)
    pair = tuple(AxisANN.load(folder / f"{ax}.pt", {**expect, "axis": ax}, device) for ax in ("x", "y"))
    x, y = pair
    if (x.spec.history, x.spec.rate_hz) != (y.spec.history, y.spec.rate_hz):
        raise ModelFileError(
            folder,
            f"the x and y networks differ: history {x.spec.history} vs {y.spec.history}, "
            f"rate {x.spec.rate_hz} vs {y.spec.rate_hz} Hz",
        )
    return pair  # type: ignore[return-value]


def build_windows(
    inputs: Sequence[NDArray[np.float64]],
    outputs: Sequence[NDArray[np.float64]] | None,
    history: int,
) -> tuple[NDArray[np.float64], NDArray[np.int64], NDArray[np.float64], NDArray[np.float64] | None]:
    """Concatenate front-padded input series and index every prediction window.

    Returns
    -------
    series : (total,) array
        For each trajectory, ``history`` copies of r_0 followed by r_0 .. r_{n-1}.
    starts : (windows,) int array
        Window k is ``series[starts[k] : starts[k] + history]`` = r_{i-h} .. r_{i-1}.
    last : (windows,) array
        The latest input r_{i-1} of each window (r_0 for i = 0).
    targets : (windows,) array or None
        gamma_i - r_{i-1}.
    """
    parts, starts, last, targets = [], [], [], []
    offset = 0
    for k, r in enumerate(inputs):
        r = np.asarray(r, dtype=float)
        n = len(r)
        padded = np.concatenate([np.full(history, r[0]), r])
        parts.append(padded)
        st = offset + np.arange(n)
        starts.append(st)
        lst = padded[history - 1 : history - 1 + n]
        last.append(lst)
        if outputs is not None:
            targets.append(np.asarray(outputs[k], dtype=float) - lst)
        offset += len(padded)
    series = np.concatenate(parts)
    return (
        series,
        np.concatenate(starts).astype(np.int64),
        np.concatenate(last),
        np.concatenate(targets) if outputs is not None else None,
    )


def windows_at(series: torch.Tensor, starts: torch.Tensor, offs: torch.Tensor, inv_scale: torch.Tensor) -> torch.Tensor:
    """Scaled, offset-free float32 windows for the given start indices.

    ``inv_scale`` is 1 / ``Scaling.input_scale_m`` as a (history,) tensor on the device.
    """
    idx = starts[:, None] + offs[None, :]
    w = series[idx]
    return ((w - w[:, -1:]) * inv_scale).float()


def inverse_input_scale(scaling: Scaling, device: torch.device) -> torch.Tensor:
    """1 / input scale per window position, float64 on ``device``."""
    return 1.0 / torch.as_tensor(scaling.input_scale_m, dtype=torch.float64, device=device)


class WindowSource:
    """Scaled, offset-free float32 windows of one concatenated input series, gathered by start index.

    On the CPU a compiled loop reads each window as a contiguous slice of the series and writes
    the features straight into a reused buffer (10x the speed of torch's fancy indexing, which
    builds a (batch, h) index matrix and a float64 copy first; same values bit for bit).  On a
    GPU the series lives on the device and :func:`windows_at` gathers there.  A CPU batch is a
    view of the buffer, valid until the next call.
    """

    def __init__(self, series: NDArray[np.float64], scaling: Scaling, history: int, device: torch.device) -> None:
        self.device = device
        self.history = history
        self._inv = inverse_input_scale(scaling, device)
        if device.type == "cpu":
            self._series = np.ascontiguousarray(series, dtype=np.float64)
            self._inv_np = self._inv.numpy()
            self._buffer = np.empty((0, history), dtype=np.float32)
        else:
            self._series_t = torch.as_tensor(series, device=device)
            self._offs = torch.arange(history, device=device)

    def batch(self, starts: NDArray[np.int64] | torch.Tensor) -> torch.Tensor:
        """(len(starts), h) features of the windows starting at ``starts``."""
        if self.device.type != "cpu":
            st = torch.as_tensor(starts, device=self.device)
            return windows_at(self._series_t, st, self._offs, self._inv)
        st = np.asarray(starts, dtype=np.int64)
        if len(self._buffer) < len(st):
            self._buffer = np.empty((len(st), self.history), dtype=np.float32)
        out = self._buffer[: len(st)]
        _gather_windows(self._series, st, self._inv_np, out)
        return torch.from_numpy(out)


@numba.njit(cache=True)
def _gather_windows(series, starts, inv, out):  # pragma: no cover - compiled
    """out[k, j] = float32((series[s_k + j] - series[s_k + h - 1]) * inv[j]): :func:`windows_at` as a loop."""
    h = inv.shape[0]
    for k in range(starts.shape[0]):
        s = starts[k]
        last = series[s + h - 1]
        for j in range(h):
            out[k, j] = (series[s + j] - last) * inv[j]
