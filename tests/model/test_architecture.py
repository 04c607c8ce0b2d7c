"""ddtp.model.architecture: the model group's schema is the library's type, and names each axis's network."""

from __future__ import annotations

import dataclasses

import pytest

from conftest import smoke_config
from ddtp.errors import ConfigError
from ddtp.model.architecture import Architecture, ModelSpec


def test_spec_is_the_architecture_of_one_axis_and_generation():
    arch = Architecture("nl9", history=12, hidden=[8, 4], negative_slope=0.02, rate_hz=400.0)
    spec = arch.spec("y", 3)
    assert spec == ModelSpec("nl9", "y", 12, [8, 4], 0.02, 400.0, 3)
    spec.hidden.append(2)  # a copy: the architecture keeps its own list
    assert arch.hidden == [8, 4]


def test_conf_model_is_checked_against_the_architecture():
    cfg = smoke_config("model=nl1")
    assert isinstance(cfg.model, Architecture) and cfg.model.history == 80 and cfg.model.rate_hz == 400.0
    assert {f.name for f in dataclasses.fields(Architecture)} == set(dataclasses.asdict(cfg.model))
    with pytest.raises(ConfigError, match="model.negative_slope"):
        smoke_config("model.negative_slope=-1")
