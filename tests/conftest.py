"""Shared fixtures: the generated default model, its model file and random states."""

from __future__ import annotations

import numpy as np
import pytest

from biogait.codegen.model_file import load_model
from biogait.model import load, model_file


@pytest.fixture(scope="session")
def model_description():
    return load_model(model_file())


@pytest.fixture(scope="session")
def model():
    return load()


def random_states(n_coordinates: int, count: int, seed: int = 0):
    """``count`` random (q, qd) pairs: angles in ±1.5 rad, base heights near 1 m."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield rng.uniform(-1.5, 1.5, n_coordinates), rng.uniform(-3, 3, n_coordinates)
