"""Config glue shared by the Chapter 3 stages: gradient models and the initial inputs."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ddtp.cli import config_keys
from ddtp.config.schema import Config
from ddtp.errors import DataError
from ddtp.ilc import ANNGradient, LiftedLinearGradient, SmoothedANNGradient
from ddtp.ilc.gradients import GradientModel
from ddtp.model.ann import AxisANN
from ddtp.sysid import LTIModel

INITS_FILE = "inits.npz"


def load_ann_pair(folder: Path, rate_hz: float) -> tuple[AxisANN, AxisANN]:
    """The x and y networks of a checkpoint folder, checked against the trajectory's rate."""
    return (
        AxisANN.load(folder / "x.pt", {"axis": "x", "rate_hz": rate_hz}),
        AxisANN.load(folder / "y.pt", {"axis": "y", "rate_hz": rate_hz}),
    )


def gradient_model(cfg: Config, root: Path, name: str) -> GradientModel:
    """The gradient model ``ilc.gradients.<name>``."""
    g = cfg.ilc.gradients[name]
    rate = float(cfg.plant.input_rate_hz)
    label = {"lm": "LM", "nl1": "NL1", "nl2": "NL2"}.get(name, name.upper().replace("_SMOOTH", "-smooth"))
    if g.kind == "linear":
        return LiftedLinearGradient(LTIModel.load(root / g.model), rate, rtol=g.rtol or 1e-6, name=label)
    models = load_ann_pair(root / g.model, rate)
    key = f"ilc.gradients.{name}"
    with config_keys(models=f"{key}.model", sigma_m=f"{key}.sigma_um", samples=f"{key}.samples"):
        if g.kind == "ann":
            return ANNGradient(models, name=label)
        assert g.sigma_um is not None and g.samples is not None
        return SmoothedANNGradient(models, g.sigma_um * 1e-6, g.samples, seed=g.seed or 0, name=label)


def needed_inits(cfg: Config) -> dict[str, list[str]]:
    """duration name -> the initialisations some campaign uses at it."""
    out: dict[str, list[str]] = {}
    for camp in cfg.ilc.campaigns.values():
        lst = out.setdefault(camp.duration, [])
        lst.extend(i for i in camp.inits if i not in lst)
    return out


def load_inits(path: Path) -> dict[str, Any]:
    if not path.is_file():
        raise DataError(path, "missing (expected the initial inputs written by the ilc_inits stage)")
    with np.load(path) as npz:
        return {k: npz[k] for k in npz.files}
