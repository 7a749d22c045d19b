"""The compiled C model, called from Python (ctypes) and from C (the example program),
against the CasADi functions."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from biogait.cli import main
from biogait.clib import CLibrary
from conftest import random_states


@pytest.fixture(scope="module")
def clib(model):
    return CLibrary(model)


def inputs_for(model, name, q, qd, rng):
    n, k = model.n_coordinates, len(model.point_names)
    values = {"q": q, "qd": qd, "qdd": rng.normal(0, 5, n), "p": model.default_parameters,
              "tau": rng.normal(0, 50, len(model.actuated)), "f": rng.normal(0, 100, 3 * k)}
    return [values[io["name"]] for io in model.manifest["functions"][name]["inputs"]]


def test_ctypes_matches_casadi_for_every_function(model, clib):
    rng = np.random.default_rng(21)
    for name in model.manifest["functions"]:
        for q, qd in random_states(model.n_coordinates, 10, seed=22):
            args = inputs_for(model, name, q, qd, rng)
            expected = model[name].call(args)
            got = clib(name, *args)
            assert len(got) == len(expected)
            for g, e in zip(got, expected):
                e = np.array(e)
                assert g.shape == e.shape
                np.testing.assert_allclose(g, e, rtol=0, atol=1e-12 * max(1, np.abs(e).max()))


def test_c_example_prints_casadi_values(model, capfd):
    q, qd = next(random_states(model.n_coordinates, 1, seed=23))
    state = [repr(float(v)) for v in np.concatenate([q, qd])]
    assert main(["example", "--state", *state]) == 0
    out = capfd.readouterr().out.splitlines()
    n = model.n_coordinates
    m_at = out.index("M")
    M = np.array([[float(v) for v in line.split()] for line in out[m_at + 1:m_at + 1 + n]])
    qdd = np.array([float(v) for v in out[out.index("qdd") + 1].split()])
    p = model.default_parameters
    M_expected = np.array(model["mass_matrix"](q, p))
    qdd_expected = np.array(model["forward_dynamics"](
        q, qd, np.zeros(len(model.actuated)), np.zeros(3 * len(model.point_names)), p)).ravel()
    np.testing.assert_allclose(M, M_expected, rtol=0, atol=1e-12 * np.abs(M_expected).max())
    np.testing.assert_allclose(qdd, qdd_expected, rtol=0,
                               atol=1e-12 * np.abs(qdd_expected).max())


def test_c_example_rejects_wrong_argument_count(model):
    from biogait.clib import cache_dir

    executables = sorted(cache_dir().glob(f"*/{model.name}_example"))
    assert executables, "the example was built by the previous test"
    result = subprocess.run([str(executables[-1]), "1", "2"], capture_output=True, text=True)
    assert result.returncode == 2 and "usage" in result.stderr
