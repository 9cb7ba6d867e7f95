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
