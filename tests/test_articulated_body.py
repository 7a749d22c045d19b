"""The articulated-body forward dynamics (codegen/articulated.py) against the symbolic
LDLᵀ route and against Pinocchio's aba, on a humanoid tree with arms and a serial chain,
with joint torques and external point wrenches."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import random_states

from biogait.bench.scaling import chain_model, humanoid_model
from biogait.codegen.casadi_functions import build_functions
from biogait.codegen.derive import derive
from biogait.codegen.model_file import ModelFileError, load_model


def _functions(path, method):
    model = dataclasses.replace(load_model(path), forward_dynamics=method)
    return model, build_functions(derive(model))


@pytest.fixture(scope="module", params=["humanoid", "chain12"])
def tree(request, tmp_path_factory):
    text = humanoid_model() if request.param == "humanoid" else chain_model(12)
    path = tmp_path_factory.mktemp("models") / f"{request.param}.toml"
    path.write_text(text)
    model, articulated = _functions(path, "articulated-body")
    _, ldl = _functions(path, "mass-matrix-ldl")
    return model, articulated, ldl


def _inputs(model, seed):
    rng = np.random.default_rng(seed)
    n, k = len(model.coordinates), len(model.points)
    defaults = np.array([p.default for p in derive(model).parameters])
    for q, qd in random_states(n, 10, seed=seed):
        yield q, qd, rng.normal(0, 20, len(model.actuated)), rng.normal(0, 50, 3 * k), defaults


def test_articulated_body_equals_mass_matrix_ldl(tree):
    model, articulated, ldl = tree
    for q, qd, tau, f, p in _inputs(model, seed=11):
        a = np.array(articulated["forward_dynamics"](q, qd, tau, f, p)).ravel()
        b = np.array(ldl["forward_dynamics"](q, qd, tau, f, p)).ravel()
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-9 * np.abs(b).max())


def test_articulated_body_inverts_inverse_dynamics(tree):
    model, articulated, _ = tree
    for q, qd, tau, f, p in _inputs(model, seed=12):
        qdd = articulated["forward_dynamics"](q, qd, tau, f, p)
        Q = np.array(articulated["inverse_dynamics"](q, qd, qdd, f, p)).ravel()
        expected = np.zeros(len(model.coordinates))
        expected[[model.coordinates.index(c) for c in model.actuated]] = tau
        np.testing.assert_allclose(Q, expected, rtol=0, atol=1e-8 * np.abs(tau).max())


def test_articulated_body_matches_pinocchio_aba(tree):
    from oracles import PinocchioModel

    model, articulated, _ = tree
    oracle = PinocchioModel(model)
    for q, qd, tau, f, p in _inputs(model, seed=13):
        qdd = np.array(articulated["forward_dynamics"](q, qd, tau, f, p)).ravel()
        full = np.zeros(len(model.coordinates))
        full[[model.coordinates.index(c) for c in model.actuated]] = tau
        _, _, J = oracle.points(q, qd)
        expected = oracle.forward_dynamics(q, qd, full + J.T @ f)
        np.testing.assert_allclose(qdd, expected, rtol=0, atol=1e-9 * np.abs(expected).max())


def test_auto_picks_the_recursion_above_ten_coordinates(tmp_path):
    small, large = tmp_path / "small.toml", tmp_path / "large.toml"
    small.write_text(chain_model(8))  # 10 coordinates
    large.write_text(chain_model(9))  # 11 coordinates
    assert load_model(small).forward_dynamics_method == "mass-matrix-ldl"
    assert load_model(large).forward_dynamics_method == "articulated-body"


def test_unknown_forward_dynamics_method_names_file_field_and_value(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text(chain_model(3, method="newton"))
    with pytest.raises(ModelFileError) as err:
        load_model(path)
    message = str(err.value)
    assert str(path) in message and "model.forward_dynamics = 'newton'" in message
    assert "\n" not in message
