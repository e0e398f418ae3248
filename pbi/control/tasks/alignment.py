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

import mujoco
import numpy as np

from pbi.belief.internal_model import InternalModel
from pbi.control.tasks.base import TaskVariable

_AXES = {"x": 0, "y": 1, "z": 2}


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b for 3-vectors (numpy.cross is slow for single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _skew(v: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _frame(model: InternalModel, frame: str) -> tuple[np.ndarray, int]:
    """(rotation (3, 3), body that moves it) of a site or of an object ("object:ID")."""
    if frame.startswith("object:"):
        oid = frame.split(":", 1)[1]
        _, R = model.object_pose(oid)
        body = model.palm_body if model.held_object == oid else 0
        return R, body
    key = (id(model.model), frame)
    sid = _SITE_IDS.get(key)
    if sid is None:
        sid = mujoco.mj_name2id(model.model, mujoco.mjtObj.mjOBJ_SITE, frame)
        if sid < 0:
            raise ValueError(f"no site named {frame!r} in the internal model")
        _SITE_IDS[key] = sid
    return model.data.site_xmat[sid].reshape(3, 3), int(model.model.site_bodyid[sid])


#: (model id, site name) -> site id
_SITE_IDS: dict[tuple[int, str], int] = {}


def _rot_jacobian(model: InternalModel, body: int) -> np.ndarray:
    """The body's rotation Jacobian at the model's configuration (read-only: UP1 and UP2 of
    one frame share it; kept while the model's q is the same object, which set_q replaces)."""
    if body == 0:
        return np.zeros((3, model.nq))
    cached = _ROT_JACOBIANS.get(id(model))
    if cached is not None and cached[0] is model.q and cached[1] == body:
        return cached[2]
    Jw = model.body_rot_jacobian(body)
    _ROT_JACOBIANS[id(model)] = (model.q, body, Jw)
    return Jw


#: id(model) -> (the model's q when computed, body, rotation Jacobian); holding q keeps its
#: identity unique while cached
_ROT_JACOBIANS: dict[int, tuple] = {}


class AxisAlignment(TaskVariable):
    """phi = w . (R a): a frame's local axis ``axis`` against the world direction ``world``."""

    dim = 1

    def __init__(self, frame: str = "hand_centre", axis: str = "z", world=(0.0, 0.0, 1.0),
                 rho: float = 0.0, target=None, nu: float = 0.0, velocity_target=None,
                 name: str | None = None):
        super().__init__(rho, target, nu, velocity_target)
        self.frame = frame
        self.axis = _AXES[axis]
        self.world = np.asarray(world, float)
        self.name = name or f"align({frame}.{axis})"

    def evaluate(self, model: InternalModel) -> tuple[np.ndarray, np.ndarray]:
        R, body = _frame(model, self.frame)
        u = R[:, self.axis]
        Jw = _rot_jacobian(model, body)
        return np.array([self.world @ u]), (_cross(u, self.world) @ Jw)[None, :]

    def gather(self, model: InternalModel):
        """The frame's axis u and its rotation Jacobian J_w."""
        R, body = _frame(model, self.frame)
        return R[:, self.axis].copy(), _rot_jacobian(model, body)

    def evaluate_gathered(self, model: InternalModel, gathered: list, redo) -> list:
        """:meth:`evaluate` of every gathered (u, J_w) at once."""
        if not gathered:
            return []
        U = np.array([g[0] for g in gathered])
        Jw = np.array([g[1] for g in gathered])
        phi = U @ self.world
        J = np.einsum("si,sij->sj", np.cross(U, self.world), Jw)
        return [(phi[i:i + 1], J[i:i + 1]) for i in range(len(U))]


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

    def __init__(self, pairs=(("f1_dist", "f2_dist", "f3_dist"),), rho: float = 0.0,
                 nu: float = 0.0):
        self.pairs = tuple(tuple(p) for p in pairs)
        self.dim = 3 * len(self.pairs)
        super().__init__(rho, None, nu, None)
        self.name = "fingers"

    def evaluate(self, model: InternalModel) -> tuple[np.ndarray, np.ndarray]:
        phi = np.zeros(self.dim)
        J = np.zeros((self.dim, model.nq))
        for k, group in enumerate(self.pairs):
            for pad in group:
                R, body = _frame(model, f"{pad}_pad")
                n = R[:, 0]
                phi[3 * k:3 * k + 3] += n
                J[3 * k:3 * k + 3] -= _skew(n) @ _rot_jacobian(model, body)
        return phi, J
