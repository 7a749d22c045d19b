"""Pinocchio, built independently from a model file: the oracle the tests check the
generated equations against, and the peer the benchmarks time.

The Pinocchio model is assembled from the validated model description alone (not from
anything the generator derived): a prismatic x, a prismatic y and a revolute z joint for
the floating planar base, then one revolute z joint per body at its offset in the parent.
Pinocchio's z axis is ours; its q and v follow its joint order, mapped to ours here.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..codegen.model_file import Model


def build_pinocchio(model: Model, overrides: dict[str, float] | None = None) -> pin.Model:
    """A Pinocchio model of ``model``; ``overrides`` replaces parameters by their biogait
    parameter-vector names (e.g. ``{"thigh_r.mass": 9.0}``)."""
    over = overrides or {}

    def value(name, default):
        return over.get(name, default)

    pm = pin.Model()
    joint = pm.addJoint(0, pin.JointModelPX(), pin.SE3.Identity(), model.base.x)
    joint = pm.addJoint(joint, pin.JointModelPY(), pin.SE3.Identity(), model.base.y)
    joint = pm.addJoint(joint, pin.JointModelRZ(), pin.SE3.Identity(), model.base.rotation)
    joint_of = {model.base.body: joint}
    for b in model.bodies:
        if b.parent is not None:
            offset = np.array(
                [
                    value(f"{b.name}.joint_x", b.joint_in_parent[0]),
                    value(f"{b.name}.joint_y", b.joint_in_parent[1]),
                    0.0,
                ]
            )
            joint_of[b.name] = pm.addJoint(
                joint_of[b.parent], pin.JointModelRZ(), pin.SE3(np.eye(3), offset), b.joint
            )
        com = np.array(
            [value(f"{b.name}.com_x", b.com[0]), value(f"{b.name}.com_y", b.com[1]), 0.0]
        )
        inertia = value(f"{b.name}.inertia", b.inertia)
        pm.appendBodyToJoint(
            joint_of[b.name],
            pin.Inertia(value(f"{b.name}.mass", b.mass), com, np.eye(3) * inertia),
            pin.SE3.Identity(),
        )
    for pt in model.points:
        position = np.array(
            [value(f"{pt.name}.x", pt.position[0]), value(f"{pt.name}.y", pt.position[1]), 0.0]
        )
        pm.addFrame(
            pin.Frame(
                pt.name, joint_of[pt.body], 0, pin.SE3(np.eye(3), position), pin.FrameType.OP_FRAME
            )
        )
    pm.gravity.linear = np.array([0.0, -value("gravity", model.gravity), 0.0])
    return pm


class PinocchioModel:
    """Pinocchio's algorithms on a biogait model, with vectors in biogait's coordinate order."""

    def __init__(self, model: Model, overrides: dict[str, float] | None = None):
        self.model = model
        self.pm = build_pinocchio(model, overrides)
        self.data = self.pm.createData()
        # position of each biogait coordinate in Pinocchio's q
        self.perm = np.array(
            [self.pm.joints[self.pm.getJointId(c)].idx_q for c in model.coordinates]
        )

    def _to_pin(self, x):
        out = np.zeros(len(self.perm))
        out[self.perm] = x
        return out

    def mass_matrix(self, q):
        M = pin.crba(self.pm, self.data, self._to_pin(q))
        M = np.triu(M) + np.triu(M, 1).T
        return M[np.ix_(self.perm, self.perm)]

    def bias(self, q, qd):
        return pin.nonLinearEffects(self.pm, self.data, self._to_pin(q), self._to_pin(qd))[
            self.perm
        ]

    def gravity(self, q):
        return pin.computeGeneralizedGravity(self.pm, self.data, self._to_pin(q))[self.perm]

    def forward_dynamics(self, q, qd, tau_full):
        return pin.aba(
            self.pm, self.data, self._to_pin(q), self._to_pin(qd), self._to_pin(tau_full)
        )[self.perm]

    def points(self, q, qd):
        """Positions (2×k), velocities (2×k) and Jacobians (3k×n: rows ẋ, ẏ, ω)."""
        qp, vp = self._to_pin(q), self._to_pin(qd)
        pin.forwardKinematics(self.pm, self.data, qp, vp)
        pin.updateFramePlacements(self.pm, self.data)
        pin.computeJointJacobians(self.pm, self.data, qp)
        pos, vel, rows = [], [], []
        for pt in self.model.points:
            fid = self.pm.getFrameId(pt.name)
            pos.append(self.data.oMf[fid].translation[:2])
            v = pin.getFrameVelocity(self.pm, self.data, fid, pin.LOCAL_WORLD_ALIGNED)
            vel.append(v.linear[:2])
            J = pin.getFrameJacobian(self.pm, self.data, fid, pin.LOCAL_WORLD_ALIGNED)
            rows += [J[0, self.perm], J[1, self.perm], J[5, self.perm]]
        return np.array(pos).T, np.array(vel).T, np.array(rows)

    def com(self, q, qd):
        pin.centerOfMass(self.pm, self.data, self._to_pin(q), self._to_pin(qd))
        return self.data.com[0][:2], self.data.vcom[0][:2]

    def energy(self, q, qd):
        qp, vp = self._to_pin(q), self._to_pin(qd)
        kinetic = pin.computeKineticEnergy(self.pm, self.data, qp, vp)
        potential = pin.computePotentialEnergy(self.pm, self.data, qp)
        return kinetic, potential
