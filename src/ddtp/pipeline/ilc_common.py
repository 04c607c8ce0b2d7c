"""Config glue shared by the Chapter 3 stages: gradient models and the initial inputs."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ddtp.cli import config_keys
from ddtp.config.schema import Config
from ddtp.errors import ConfigError, DataError, DdtpError
from ddtp.ilc.gradients import GradientModel

INITS_FILE = "inits.npz"


def gradient_model(cfg: Config, root: Path, name: str) -> GradientModel:
    """The gradient model ``ilc.gradients.<name>``, instantiated at the machine's input rate."""
    from hydra.errors import InstantiationException
    from hydra.utils import instantiate

    g = dict(cfg.ilc.gradients[name])
    key = f"ilc.gradients.{name}"
    with config_keys(**{k: f"{key}.{k}" for k in ("models", "sigma_m", "samples", "rtol", "rate_hz")}):
        try:
            return instantiate(g, path=str(root / g["path"]), rate_hz=float(cfg.plant.input_rate_hz))
        except InstantiationException as exc:
            if isinstance(exc.__cause__, DdtpError):
                raise exc.__cause__ from None
            raise ConfigError(key, str(exc).strip().splitlines()[0]) from exc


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
