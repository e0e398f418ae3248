"""Orientation task variables: uprightness UP1/UP2 and the alignment of opposing fingers.

For a unit axis a (local frame) of a body with rotation R, the world axis is u = R a and
du/dt = omega x u, omega = J_w qdot the body's angular velocity ((3, 14) rotation Jacobian J_w).

- :class:`AxisAlignment`: phi = w . u for a fixed world direction w; J = (w x u)^T J_w.
  UP1 and UP2 are the components of the hand's (or held object's) axis along world x and world
  y: both 0 means the axis is vertical, so an object held by a top grasp stands upright. Unlike
  1 - cos(angle), these components have a non-zero Jacobian at their target.
- :class:`FingerAlignment`: opposing pads face each other when their normals (the pad sites'
  local +x) cancel: phi = sum of the group's normals (3,) per group, target 0 (a pair for a
  parallel grip, the three fingertips for the centric grip); J = -sum_i [n_i]_x J_w(i).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike

from pbi.belief.configuration import Configuration
from pbi.control.tasks.base import TaskVariable
from pbi.robot.description import DOF

_AXES = {"x": 0, "y": 1, "z": 2}


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors (numpy.cross is slow for single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


class AxisAlignment(TaskVariable):
    """phi = w . (R a): a frame's local axis ``axis`` against the world direction ``world``."""

    dim = 1

    def __init__(self, frame: str = "hand_centre", axis: str = "z",
                 world: ArrayLike = (0.0, 0.0, 1.0), rho: float = 0.0,
                 target: ArrayLike | None = None, nu: float = 0.0,
                 velocity_target: ArrayLike | None = None, name: str | None = None) -> None:
        super().__init__(rho, target, nu, velocity_target)
        self.frame = frame
        self.axis = _AXES[axis]
        self.world = np.asarray(world, float)
        self.name = name or f"align({frame}.{axis})"

    def axis_of(self, configuration: Configuration) -> np.ndarray:
        """(3,) the frame's axis u = R a in the world at the configuration."""
        return configuration.frame_rotation(self.frame)[:, self.axis]

    def compute(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        u = self.axis_of(configuration)
        Jw = configuration.frame_rotation_jacobian(self.frame)
        return np.array([self.world @ u]), (_cross(u, self.world) @ Jw)[None, :]

    def compute_many(self, axes: np.ndarray, rotation_jacobians: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
        """(phi (S, 1), J (S, 1, 14)) from the frame's axes u (S, 3) and rotation Jacobians
        J_w (S, 3, 14) at S configurations (:meth:`axis_of`,
        ``Configuration.frame_rotation_jacobian``), stacked."""
        phi = axes @ self.world
        J = np.einsum("si,sij->sj", np.cross(axes, self.world), rotation_jacobians)
        return phi[:, None], J[:, None, :]


def up1(frame: str = "hand_centre", rho: float = 0.0) -> AxisAlignment:
    """UP1: the frame's z axis along world x (0 when the axis has no tilt toward x)."""
    return AxisAlignment(frame, "z", (1.0, 0.0, 0.0), rho, 0.0, name="UP1")


def up2(frame: str = "hand_centre", rho: float = 0.0) -> AxisAlignment:
    """UP2: the frame's z axis along world y (0 when the axis has no tilt toward y)."""
    return AxisAlignment(frame, "z", (0.0, 1.0, 0.0), rho, 0.0, name="UP2")


class FingerAlignment(TaskVariable):
    """phi = (sum of the pad normals of each group), target 0: the pads face each other.

    A group of two pads (a finger against the thumb: a parallel grip) is aligned when their
    normals are opposite; a group of three (the centric grip, fingers 120 degrees apart around
    a cylinder) when the normals sum to zero. J = -sum_i [n_i]_x J_w(i).
    """

    def __init__(self, pairs: Iterable[Iterable[str]] = (("f1_dist", "f2_dist", "f3_dist"),),
                 rho: float = 0.0, nu: float = 0.0) -> None:
        self.pairs = tuple(tuple(p) for p in pairs)
        self.dim = 3 * len(self.pairs)
        super().__init__(rho, None, nu, None)
        self.name = "fingers"

    def compute(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        phi = np.zeros(self.dim)
        J = np.zeros((self.dim, DOF))
        for k, group in enumerate(self.pairs):
            for pad in group:
                frame = f"{pad}_pad"
                n = configuration.frame_rotation(frame)[:, 0]
                phi[3 * k:3 * k + 3] += n
                J[3 * k:3 * k + 3] -= _skew(n) @ configuration.frame_rotation_jacobian(frame)
        return phi, J
