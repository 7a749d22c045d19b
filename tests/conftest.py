"""Shared fixtures: the generated default model, its model file and random states."""

from __future__ import annotations

import numpy as np
import pytest

from biogait.codegen.model_file import load_model
from biogait.model import load, model_file

pytest_plugins = ["no_skips"]  # BIOGAIT_NO_SKIPS: a skip fails (CI)


@pytest.fixture(scope="session")
def model_description():
    return load_model(model_file())


@pytest.fixture(scope="session")
def model():
    return load()


@pytest.fixture(scope="session")
def shipped_optimum(model):
    """The shipped optimum (controller/data/optimized.toml): its ``controller``, vector
    ``c``, ``reference`` and ``start`` state, and ``walk``, one simulated cycle (+2 ms) of
    it in continuous mode by ``loop``."""
    from types import SimpleNamespace

    from biogait.controller.parameters import controller_path, load_controller
    from biogait.controller.simulation import ClosedLoop

    shipped = load_controller(controller_path("optimized"), model)
    c, reference = shipped.vector(), shipped.reference
    start = shipped.start_state(model.coordinates)
    loop = ClosedLoop(model, mode="continuous")
    walk = loop.run(start, reference.period + 0.002, c, reference, model.default_parameters)
    return SimpleNamespace(
        controller=shipped, c=c, reference=reference, start=start, loop=loop, walk=walk
    )


def random_states(n_coordinates: int, count: int, seed: int = 0):
    """``count`` random (q, qd) pairs: angles in ±1.5 rad, base heights near 1 m."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        yield rng.uniform(-1.5, 1.5, n_coordinates), rng.uniform(-3, 3, n_coordinates)


# The longest test files, started first so that the two workers (pytest-xdist, a file per
# worker) end together instead of one waiting on a long file picked up last (with an
# empty compile cache test_stability.py also builds the stability derivatives).
LONGEST_FIRST = (
    "test_stability.py",
    "test_reference_fit.py",
    "test_optimize_cli.py",
    "test_readme.py",
    "test_examples.py",
)
# A test that spends more than about 10 s solving, fitting, compiling or waiting carries
# `@pytest.mark.slow` in its file; `pytest -m "not slow"` runs the rest.


def pytest_collection_modifyitems(items):
    def rank(item):
        name = item.path.name
        return LONGEST_FIRST.index(name) if name in LONGEST_FIRST else len(LONGEST_FIRST)

    items.sort(key=rank)  # stable: each file's own order is kept
