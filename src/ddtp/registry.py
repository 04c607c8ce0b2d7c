"""The trained models in MLflow's model registry: each generation's networks as one PyTorch model.

:class:`StageModel` holds the x and y networks of one checkpoint folder (``models/ann/nl2_gen3``)
as one ``torch.nn.Module``: ``model(r)`` maps an input trajectory r (n, 2) [m], sampled at the
model's rate, to the predicted output trajectory gamma-hat (n, 2) [m] (the two per-axis ANNs of
Sec. 2.3, each f_nlm of (2.5) on its own axis).  The ``register_models`` stage logs one with the
PyTorch flavour per folder and registers it as a version of ``nl2`` or ``nl1`` (one per
generation, alias ``gen<g>``), so that a user loads it without rerunning anything::

    model = mlflow.pytorch.load_model("models:/nl2@gen3")   # ddtp installed: the class lives here
    gamma = model(torch.as_tensor(r))

:func:`linear_poles` describes the linear model (2.3) by its poles, logged beside it.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from ddtp.model.ann import AxisANN, load_pair

_FOLDER = re.compile(r"^(?P<name>[a-z][a-z0-9]*)_gen(?P<generation>\d+)$")


class StageModel(nn.Module):
    """The x and y networks of one generation: input trajectory r (n, 2) -> predicted output (n, 2), metres."""

    def __init__(self, x: AxisANN, y: AxisANN) -> None:
        super().__init__()
        self.x_net, self.y_net = x.net, y.net  # registered submodules: state_dict, .to(), .eval()
        self.axes = (x, y)
        self.spec = {"x": vars(x.spec), "y": vars(y.spec)}

    @property
    def rate_hz(self) -> float:
        return float(self.axes[0].spec.rate_hz)

    def forward(self, r: torch.Tensor) -> torch.Tensor:
        """gamma-hat for the input trajectory ``r`` (n, 2), sampled at :attr:`rate_hz`, the stage at rest before it."""
        u = np.asarray(r.detach().cpu().double().numpy())
        if u.ndim != 2 or u.shape[1] != 2:
            raise ValueError(f"r must have shape (n, 2) (x and y, metres), got {tuple(u.shape)}")
        out = np.stack([ax.predict(u[:, k])[0] for k, ax in enumerate(self.axes)], axis=1)
        return torch.from_numpy(out)


def checkpoint_folders(ann_dir: str | Path) -> Iterator[tuple[str, int, Path]]:
    """(model name, generation, folder) for every ``<name>_gen<g>`` folder, by name then generation."""
    found = []
    for p in Path(ann_dir).iterdir() if Path(ann_dir).is_dir() else []:
        m = _FOLDER.match(p.name)
        if m and p.is_dir():
            found.append((m["name"], int(m["generation"]), p))
    yield from sorted(found)


def stage_model(folder: str | Path) -> StageModel:
    """The checkpoint folder's networks as one module (each checked for its axis, as :func:`load_pair` does)."""
    return StageModel(*load_pair(folder))


def linear_poles(poles: np.ndarray) -> list[dict[str, Any]]:
    """Each continuous-time pole s of (2.3) with its natural frequency |s| / 2 pi [Hz] and damping -Re s / |s|,
    slowest first."""
    out = []
    for s in sorted(np.asarray(poles, dtype=complex), key=lambda p: (abs(p), p.imag)):
        w = abs(s)
        out.append(
            {"real": float(s.real), "imag": float(s.imag), "hz": float(w / (2 * np.pi)), "damping": float(-s.real / w)}
        )
    return out


def pole_metrics(poles: list[dict[str, Any]]) -> dict[str, float]:
    """:func:`linear_poles`' frequencies and dampings as MLflow metrics ``linear_pole_<k>_hz``,
    ``linear_pole_<k>_damping`` (k in its order, slowest first)."""
    out = {f"linear_pole_{k}_hz": p["hz"] for k, p in enumerate(poles)}
    return out | {f"linear_pole_{k}_damping": p["damping"] for k, p in enumerate(poles)}
