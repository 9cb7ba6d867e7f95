"""Shared fixtures: the thesis bicycle, its model and a seeded generator (helpers: _helpers.py)."""

from __future__ import annotations

import numpy as np
import pytest

import robi


@pytest.fixture(scope="session")
def bicycle() -> robi.Bicycle:
    return robi.load("thesis-2006")


@pytest.fixture(scope="session")
def model(bicycle) -> robi.RobiModel:
    return robi.RobiModel(bicycle)


@pytest.fixture()
def rng() -> np.random.Generator:
    return np.random.default_rng(20061128)


def pytest_ignore_collect(collection_path, config):
    """Under ``-m "not slow"`` (``make check``), skip a file marked slow as a whole unread.

    Its tests would all be deselected anyway; not collecting it saves importing it (the fuzz
    file's schemathesis builds its cases at collection: 20 s).
    """
    if config.getoption("markexpr", "") != "not slow" or collection_path.suffix != ".py":
        return None
    try:
        text = collection_path.read_text(encoding="utf-8")
    except OSError:
        return None
    return True if "\npytestmark = pytest.mark.slow" in text else None
