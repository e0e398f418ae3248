"""VEL: the joint vector itself, phi = q[idx], J = the matching rows of the identity.

Conditioned on a velocity (usually 0 with a low precision nu) it damps the motion; conditioned
on a posture with precision rho (e.g. the hand joints during a place) it holds that posture.
"""

from __future__ import annotations

import numpy as np

from pbi.belief.internal_model import InternalModel
from pbi.control.tasks.base import TaskVariable
from pbi.world import robot_model as rm

HAND_JOINT_INDICES = tuple(range(rm.ARM_DOF, rm.DOF))
ARM_JOINT_INDICES = tuple(range(rm.ARM_DOF))


class JointVector(TaskVariable):
    """phi = q[indices] (all 14 joints by default)."""

    def __init__(self, indices=None, rho: float = 0.0, target=None, nu: float = 0.0,
                 velocity_target=None, name: str = "VEL"):
        self.indices = np.arange(rm.DOF) if indices is None else np.asarray(indices, int)
        self.dim = len(self.indices)
        super().__init__(rho, target, nu, velocity_target)
        self.name = name
        self._J = np.eye(rm.DOF)[self.indices]

    def evaluate(self, model: InternalModel) -> tuple[np.ndarray, np.ndarray]:
        return model.q[self.indices].copy(), self._J
