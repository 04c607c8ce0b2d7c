"""Shared fixtures: the composed smoke-profile config and a quiet MLflow."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
os.environ.setdefault("MLFLOW_SUPPRESS_PRINTING_URL_TO_STDOUT", "true")


def smoke_config(*overrides: str):
    from ddtp.config import load

    return load(ROOT, ["profile=smoke", *overrides])


@pytest.fixture(scope="session")
def cfg():
    return smoke_config()
