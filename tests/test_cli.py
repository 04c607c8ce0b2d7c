"""ddtp.cli: the library's argument errors become config-key errors only where a stage says so."""

from __future__ import annotations

import pytest

from ddtp.cli import config_keys
from ddtp.errors import ArgumentError, ConfigError


def test_config_keys_names_the_key_of_a_mapped_argument():
    with pytest.raises(ConfigError) as info:
        with config_keys(rect="drone.planners.square_wave.rect"):
            raise ArgumentError("rect", "square wave leaves C_free")
    assert str(info.value) == "config key 'drone.planners.square_wave.rect': square wave leaves C_free"
    assert isinstance(info.value.__cause__, ArgumentError)


def test_config_keys_leaves_other_arguments_and_errors_alone():
    with pytest.raises(ArgumentError, match="argument 'y'"):
        with config_keys(rect="drone.planners.square_wave.rect"):
            raise ArgumentError("y", "the measured output must be finite")
    with pytest.raises(KeyError):
        with config_keys(rect="x"):
            raise KeyError("rect")
