"""An independently written model against Pinocchio: a two-body planar chain on a floating
base, written twice by hand, once as a biogait model file and once as a URDF that
Pinocchio parses itself. The other Pinocchio tests build Pinocchio from biogait's own parse
of the model file, so a misreading of the file would pass them; this one would not.

The URDF's plane is X–Z (its Z is our y, up); a counter-clockwise angle of ours turns
about −Y; the base is two prismatic joints and a revolute one, through massless links (revolute,
not continuous, joints: one number each)."""

from __future__ import annotations

import numpy as np
import pytest

from biogait.codegen.casadi_functions import build_functions
from biogait.codegen.derive import derive
from biogait.codegen.model_file import load_model
from conftest import random_states

pinocchio = pytest.importorskip("pinocchio")

MODEL_FILE = """
[model]
name = "two_links"
gravity = 9.81
coordinates = ["hip", "tilt", "forward", "up"]

[base]
body = "trunk"
rotation = "tilt"
x = "forward"
y = "up"

[[bodies]]
name = "trunk"
mass = 2.0
com = [0.05, -0.15]
inertia = 0.02

[[bodies]]
name = "leg"
parent = "trunk"
joint = "hip"
joint_in_parent = [0.1, -0.3]
mass = 1.5
com = [0.02, -0.2]
inertia = 0.01
"""

URDF = """<?xml version="1.0"?>
<robot name="two_links">
  <link name="world"/>
  <link name="slider_x"/>
  <link name="slider_z"/>
  <link name="trunk">
    <inertial><origin xyz="0.05 0 -0.15"/><mass value="2.0"/>
      <inertia ixx="0.02" iyy="0.02" izz="0.02" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="leg">
    <inertial><origin xyz="0.02 0 -0.2"/><mass value="1.5"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <joint name="forward" type="prismatic"><parent link="world"/><child link="slider_x"/>
    <axis xyz="1 0 0"/><limit lower="-100" upper="100" effort="0" velocity="100"/></joint>
  <joint name="up" type="prismatic"><parent link="slider_x"/><child link="slider_z"/>
    <axis xyz="0 0 1"/><limit lower="-100" upper="100" effort="0" velocity="100"/></joint>
  <joint name="tilt" type="revolute"><parent link="slider_z"/><child link="trunk"/>
    <axis xyz="0 -1 0"/><limit lower="-10" upper="10" effort="0" velocity="100"/></joint>
  <joint name="hip" type="revolute"><parent link="trunk"/><child link="leg"/>
    <origin xyz="0.1 0 -0.3"/><axis xyz="0 -1 0"/>
    <limit lower="-10" upper="10" effort="0" velocity="100"/></joint>
</robot>
"""


def test_a_hand_written_model_matches_pinocchio_from_its_own_urdf(tmp_path):
    path = tmp_path / "two_links.toml"
    path.write_text(MODEL_FILE)
    model = load_model(path)
    derived = derive(model)
    functions = build_functions(derived)
    p = np.array([parameter.default for parameter in derived.parameters])
    oracle = pinocchio.buildModelFromXML(URDF)
    data = oracle.createData()
    names = list(oracle.names)[1:]  # joint 0 is the universe
    order = [names.index(c) for c in model.coordinates]  # ours -> Pinocchio's
    assert sorted(order) == list(range(4)) and oracle.nq == oracle.nv == 4
    for q, qd in random_states(4, 30, seed=31):
        q_pin, qd_pin = np.zeros(4), np.zeros(4)
        q_pin[order], qd_pin[order] = q, qd
        M_pin = pinocchio.crba(oracle, data, q_pin)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        h_pin = pinocchio.nonLinearEffects(oracle, data, q_pin, qd_pin)
        M = np.array(functions["mass_matrix"](q, p))
        h = np.array(functions["bias"](q, qd, p)).ravel()
        np.testing.assert_allclose(M, M_pin[np.ix_(order, order)], rtol=0,
                                   atol=1e-12 * np.abs(M_pin).max())
        np.testing.assert_allclose(h, h_pin[order], rtol=0, atol=1e-12 * np.abs(h_pin).max())
