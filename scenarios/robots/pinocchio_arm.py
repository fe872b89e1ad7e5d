"""A serial arm whose frames and Jacobians Pinocchio computes (URDF and DH robots alike).

One call per configuration, ``pinocchio.computeJointJacobians`` (forward kinematics and
every joint's Jacobian column in the world frame), then the end-effector frame's
placement and Jacobian (``LOCAL_WORLD_ALIGNED``: linear rows are the velocity of the
end-effector point, angular rows the world angular velocity). The joint axes are the
angular parts of those columns, so the capsules' point Jacobians
(``Kinematics.point_jacobian``) hold for any revolute axis.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..errors import ModelError
from .base import Capsules, Kinematics


@dataclass(eq=False)
class PinocchioArm:
    """A chain of ``n`` revolute joints held as a ``pinocchio.Model``.

    Parameters
    ----------
    name : str
        The robot's name (``panda``, ``pa10``...).
    model : pinocchio.Model
        Every joint a 1-DOF revolute joint (nq == nv == njoints - 1), in chain order.
    ee_frame : str
        The end effector's frame in ``model``.
    capsules : Capsules
        The link capsules.
    """

    name: str
    model: Any
    ee_frame: str
    capsules: Capsules
    _data: Any = field(init=False, repr=False)
    _ee_id: int = field(init=False, repr=False)

    def __post_init__(self) -> None:
        import pinocchio as pin

        m = self.model
        if not (m.nq == m.nv == m.njoints - 1):
            raise ModelError(
                f"PinocchioArm {self.name}",
                "(nq, nv, joints)",
                (m.nq, m.nv, m.njoints - 1),
                "equal: every joint 1-DOF revolute",
            )
        if not m.existFrame(self.ee_frame):
            raise ModelError(
                f"PinocchioArm {self.name}", "ee_frame", self.ee_frame, "a frame of the model"
            )
        self._ee_id = m.getFrameId(self.ee_frame)
        self._data = m.createData()
        self._pin = pin

    @property
    def n(self) -> int:
        return int(self.model.nq)

    @property
    def q_min(self) -> np.ndarray:
        """Joint position lower limits of the model (rad, (n,))."""
        return np.array(self.model.lowerPositionLimit, dtype=float)

    @property
    def q_max(self) -> np.ndarray:
        """Joint position upper limits (rad, (n,))."""
        return np.array(self.model.upperPositionLimit, dtype=float)

    @property
    def v_max(self) -> np.ndarray:
        """Joint velocity limits (rad/s, (n,))."""
        return np.array(self.model.velocityLimit, dtype=float)

    def kinematics(self, q: np.ndarray) -> Kinematics:
        """Frames, end effector and capsules at q (rad, (n,)); see ``base.Kinematics``."""
        pin, m, d = self._pin, self.model, self._data
        q = np.asarray(q, dtype=float)
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacement(m, d, self._ee_id)
        n = self.n
        origins = np.empty((n + 1, 3))
        rotations = np.empty((n + 1, 3, 3))
        for i in range(n + 1):
            origins[i] = d.oMi[i].translation
            rotations[i] = d.oMi[i].rotation
        axes = np.array(d.J[3:, :]).T  # (n, 3), world frame
        ee = d.oMf[self._ee_id]
        jac = np.array(
            pin.getFrameJacobian(m, d, self._ee_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        )
        c = self.capsules
        ends = np.stack(
            [
                origins[c.joint_a] + np.einsum("kij,kj->ki", rotations[c.joint_a], c.a),
                origins[c.joint_b] + np.einsum("kij,kj->ki", rotations[c.joint_b], c.b),
            ],
            axis=1,
        )
        return Kinematics(
            origins, rotations, axes, np.array(ee.translation), np.array(ee.rotation), jac, ends
        )

    def forward(self, q: np.ndarray) -> np.ndarray:
        """End-effector position (m, (3,))."""
        pin, m, d = self._pin, self.model, self._data
        pin.framesForwardKinematics(m, d, np.asarray(q, dtype=float))
        return np.array(d.oMf[self._ee_id].translation)
