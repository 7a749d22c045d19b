"""The generated equations of motion against MuJoCo, a second independent engine: the MJCF
that the simulation benchmark runs (biogait/interop/mujoco_model.py) gives the same mass matrix and
bias forces at random states. MuJoCo's x-z plane is ours (its z our y), its hinges turn
about −y, so its coordinates are ours, joint for joint."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_states

from biogait.interop.mujoco_model import mjcf

mujoco = pytest.importorskip("mujoco")


@pytest.fixture(scope="module")
def engine(model_description):
    mj = mujoco.MjModel.from_xml_string(mjcf(model_description))
    return mj, mujoco.MjData(mj)


def test_mass_matrix_and_bias_match_mujoco(model, engine):
    mj, data = engine
    order = [mj.joint(name).dofadr[0] for name in model.coordinates]
    assert sorted(order) == list(range(mj.nv)) and mj.nq == mj.nv  # one number per joint
    assert order == [mj.joint(name).qposadr[0] for name in model.coordinates]
    p = model.default_parameters
    worst_M = worst_h = 0.0
    for q, qd in random_states(model.n_coordinates, 50, seed=7):
        data.qpos[order], data.qvel[order] = q, qd
        mujoco.mj_forward(mj, data)
        full, column = np.zeros((mj.nv, mj.nv)), np.zeros(mj.nv)
        for j, unit in enumerate(np.eye(mj.nv)):  # M column by column: M times unit vectors
            mujoco.mj_mulM(mj, data, column, unit)
            full[:, j] = column
        M_mujoco = full[np.ix_(order, order)]
        h_mujoco = data.qfrc_bias[order]
        M, h = np.array(model["mass_matrix"](q, p)), np.array(model["bias"](q, qd, p)).ravel()
        worst_M = max(worst_M, np.abs(M - M_mujoco).max() / np.abs(M_mujoco).max())
        worst_h = max(worst_h, np.abs(h - h_mujoco).max() / np.abs(h_mujoco).max())
    assert worst_M <= 1e-10 and worst_h <= 1e-10
