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


def pytest_collection_modifyitems(items):
    """The tests on the smoke DAG (the ``project`` fixture, minutes of `dvc repro`) first: under
    ``pytest -n`` (the Makefile's ``make test``) one worker then runs the DAG while the others take
    the unit tests, instead of the DAG starting after them."""
    items.sort(key=lambda item: "project" not in getattr(item, "fixturenames", ()))
