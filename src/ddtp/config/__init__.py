"""Typed configuration: schemas (:mod:`ddtp.config.schema`) and validation (:mod:`ddtp.config.load`)."""

from ddtp.config.load import compose, load, read_profile, validate
from ddtp.config.schema import Config

__all__ = ["Config", "compose", "load", "read_profile", "validate"]
