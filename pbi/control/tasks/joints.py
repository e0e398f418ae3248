"""VEL: the joint vector itself, phi = q[idx], J = the matching rows of the identity.

Conditioned on a velocity (usually 0 with a low precision nu) it damps the motion; conditioned
on a posture with precision rho (e.g. the hand joints during a place) it holds that posture.
"""

from __future__ import annotations

import numpy as np

from pbi.belief.internal_model import InternalModel
from pbi.control.tasks.base import TaskVariable
from pbi.robot.description import ARM_DOF, DOF, FINGERS, JOINTS

HAND_JOINT_INDICES = tuple(range(ARM_DOF, DOF))
ARM_JOINT_INDICES = tuple(range(ARM_DOF))


class JointVector(TaskVariable):
    """phi = q[indices] (all 14 joints by default)."""

    def __init__(self, indices=None, rho: float = 0.0, target=None, nu: float = 0.0,
                 velocity_target=None, name: str = "VEL"):
        self.indices = np.arange(DOF) if indices is None else np.asarray(indices, int)
        self.dim = len(self.indices)
        super().__init__(rho, target, nu, velocity_target)
        self.name = name
        self._J = np.eye(DOF)[self.indices]

    def evaluate(self, model: InternalModel) -> tuple[np.ndarray, np.ndarray]:
        return model.q[self.indices].copy(), self._J


class DistalPitch(TaskVariable):
    """phi_f = q_prox(f) + q_dist(f) for each finger: the distal segment's pitch in the hand.

    Held constant while the hand closes, the distal pads keep their orientation: they approach
    an object's side parallel to it instead of rolling onto their tips.
    """

    def __init__(self, fingers=FINGERS, rho: float = 0.0, target=None):
        self.fingers = tuple(fingers)
        self.dim = len(self.fingers)
        super().__init__(rho, target, 0.0, None)
        self.name = "distal_pitch"
        self._J = np.zeros((self.dim, DOF))
        for k, f in enumerate(self.fingers):
            self._J[k, JOINTS.index(f"{f}_prox")] = 1.0
            self._J[k, JOINTS.index(f"{f}_dist")] = 1.0

    def evaluate(self, model: InternalModel) -> tuple[np.ndarray, np.ndarray]:
        return self._J @ model.q, self._J
