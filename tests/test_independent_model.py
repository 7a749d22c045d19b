"""An independently written model against Pinocchio and OpenSim: a two-body planar chain on
a floating base, written three times by hand, as a biogait model file, as a URDF that
Pinocchio parses itself, and as an OpenSim model (.osim) that OpenSim reads itself. The
other Pinocchio and OpenSim tests build those engines from biogait's own parse of the
model file, so a misreading of the file would pass them; these would not.

The URDF's plane is X–Z (its Z is our y, up); a counter-clockwise angle of ours turns
about −Y; the base is two prismatic joints and a revolute one, through massless links (revolute,
not continuous, joints: one number each). The .osim's plane is ours (X forward, Y up, Z out
of the plane): a planar joint for the base and a pin joint about Z for the hip."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest
from conftest import random_states

from biogait.codegen.casadi_functions import build_functions
from biogait.codegen.derive import derive
from biogait.codegen.model_file import load_model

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

[[points]]
name = "ankle"
body = "leg"
position = [0.03, -0.45]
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

OSIM = """<?xml version="1.0" encoding="UTF-8" ?>
<OpenSimDocument Version="40600">
  <Model name="two_links">
    <gravity>0 -9.81 0</gravity>
    <BodySet name="bodyset">
      <objects>
        <Body name="trunk">
          <mass>2.0</mass>
          <mass_center>0.05 -0.15 0</mass_center>
          <inertia>0.02 0.02 0.02 0 0 0</inertia>
        </Body>
        <Body name="leg">
          <mass>1.5</mass>
          <mass_center>0.02 -0.2 0</mass_center>
          <inertia>0.01 0.01 0.01 0 0 0</inertia>
        </Body>
      </objects>
    </BodySet>
    <JointSet name="jointset">
      <objects>
        <PlanarJoint name="base">
          <socket_parent_frame>/ground</socket_parent_frame>
          <socket_child_frame>/bodyset/trunk</socket_child_frame>
          <coordinates>
            <Coordinate name="tilt"><range>-10 10</range></Coordinate>
            <Coordinate name="forward"><range>-100 100</range></Coordinate>
            <Coordinate name="up"><range>-100 100</range></Coordinate>
          </coordinates>
        </PlanarJoint>
        <PinJoint name="hip_joint">
          <socket_parent_frame>trunk_hip</socket_parent_frame>
          <socket_child_frame>/bodyset/leg</socket_child_frame>
          <coordinates>
            <Coordinate name="hip"><range>-10 10</range></Coordinate>
          </coordinates>
          <frames>
            <PhysicalOffsetFrame name="trunk_hip">
              <socket_parent>/bodyset/trunk</socket_parent>
              <translation>0.1 -0.3 0</translation>
              <orientation>0 0 0</orientation>
            </PhysicalOffsetFrame>
          </frames>
        </PinJoint>
      </objects>
    </JointSet>
  </Model>
</OpenSimDocument>
"""


def _generated(tmp_path):
    """The model file's coordinates, its derived functions and default parameters."""
    path = tmp_path / "two_links.toml"
    path.write_text(MODEL_FILE)
    model = load_model(path)
    derived = derive(model)
    return (
        model.coordinates,
        build_functions(derived),
        np.array([parameter.default for parameter in derived.parameters]),
    )


def test_a_hand_written_model_matches_pinocchio_from_its_own_urdf(tmp_path):
    pinocchio = pytest.importorskip("pinocchio")
    coordinates, functions, p = _generated(tmp_path)
    oracle = pinocchio.buildModelFromXML(URDF)
    data = oracle.createData()
    names = list(oracle.names)[1:]  # joint 0 is the universe
    order = [names.index(c) for c in coordinates]  # ours -> Pinocchio's
    assert sorted(order) == list(range(4)) and oracle.nq == oracle.nv == 4
    for q, qd in random_states(4, 30, seed=31):
        q_pin, qd_pin = np.zeros(4), np.zeros(4)
        q_pin[order], qd_pin[order] = q, qd
        M_pin = pinocchio.crba(oracle, data, q_pin)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        h_pin = pinocchio.nonLinearEffects(oracle, data, q_pin, qd_pin)
        M = np.array(functions["mass_matrix"](q, p))
        h = np.array(functions["bias"](q, qd, p)).ravel()
        np.testing.assert_allclose(
            M, M_pin[np.ix_(order, order)], rtol=0, atol=1e-12 * np.abs(M_pin).max()
        )
        np.testing.assert_allclose(h, h_pin[order], rtol=0, atol=1e-12 * np.abs(h_pin).max())


# only the worker imports OpenSim (it cannot share a process with CasADi); CI installs it
@pytest.mark.skipif(importlib.util.find_spec("opensim") is None, reason="opensim is not installed")
def test_a_hand_written_model_matches_opensim_from_its_own_osim(tmp_path):
    """M, the bias h and the ankle point's position and velocity against Simbody's, from the
    hand-written .osim (OpenSim's own parse), at 30 random states."""
    from biogait.interop.opensim_worker import run_task

    coordinates, functions, p = _generated(tmp_path)
    osim = tmp_path / "two_links.osim"
    osim.write_text(OSIM)
    states = list(random_states(4, 30, seed=32))
    answer = run_task(
        "osim_dynamics",
        {
            "osim": str(osim),
            "coordinates": list(coordinates),
            "points": [{"body": "leg", "position": [0.03, -0.45]}],
            "states": [(q.tolist(), qd.tolist()) for q, qd in states],
        },
    )
    for (q, qd), theirs in zip(states, answer["states"]):
        M, M_osim = np.array(functions["mass_matrix"](q, p)), np.array(theirs["M"])
        h, h_osim = np.array(functions["bias"](q, qd, p)).ravel(), np.array(theirs["bias"])
        np.testing.assert_allclose(M, M_osim, rtol=0, atol=1e-12 * np.abs(M_osim).max())
        np.testing.assert_allclose(h, h_osim, rtol=0, atol=1e-10 * np.abs(h_osim).max())
        position, velocity = (np.array(v).ravel() for v in functions["points"](q, qd, p)[:2])
        np.testing.assert_allclose(position, theirs["positions"][0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(velocity, theirs["velocities"][0], rtol=0, atol=1e-12)
