"""VEL: the joint vector itself, phi = q[idx], J = the matching rows of the identity.

Conditioned on a velocity (usually 0 with a low precision nu) it damps the motion; conditioned
on a posture with precision rho (e.g. the hand joints during a place) it holds that posture.
:class:`DistalPitch` is a linear map of q too, phi = C q. Both are joint-space tasks: AICO
evaluates them at all of a trajectory's slices at once (``compute_many``).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike

from pbi.control.tasks.base import JointSpaceTask
from pbi.robot.description import ARM_DOF, DOF, FINGERS, JOINTS

HAND_JOINT_INDICES = tuple(range(ARM_DOF, DOF))
ARM_JOINT_INDICES = tuple(range(ARM_DOF))


class JointVector(JointSpaceTask):
    """phi = q[indices] (all 14 joints by default)."""

    def __init__(self, indices: ArrayLike | None = None, rho: float = 0.0,
                 target: ArrayLike | None = None, nu: float = 0.0,
                 velocity_target: ArrayLike | None = None, name: str = "VEL") -> None:
        self.indices = np.arange(DOF) if indices is None else np.asarray(indices, int)
        self.dim = len(self.indices)
        super().__init__(rho, target, nu, velocity_target)
        self.name = name
        self._J = np.eye(DOF)[self.indices]

    def compute_at(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return q[self.indices].copy(), self._J

    def compute_many(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return Q[:, self.indices], np.broadcast_to(self._J, (len(Q), *self._J.shape))


class DistalPitch(JointSpaceTask):
    """phi_f = q_prox(f) + q_dist(f) for each finger: the distal segment's pitch in the hand.

    Held constant while the hand closes, the distal pads keep their orientation: they approach
    an object's side parallel to it instead of rolling onto their tips.
    """

    def __init__(self, fingers: Iterable[str] = FINGERS, rho: float = 0.0,
                 target: ArrayLike | None = None) -> None:
        self.fingers = tuple(fingers)
        self.dim = len(self.fingers)
        super().__init__(rho, target, 0.0, None)
        self.name = "distal_pitch"
        self._J = np.zeros((self.dim, DOF))
        for k, f in enumerate(self.fingers):
            self._J[k, JOINTS.index(f"{f}_prox")] = 1.0
            self._J[k, JOINTS.index(f"{f}_dist")] = 1.0

    def compute_at(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return self._J @ q, self._J
