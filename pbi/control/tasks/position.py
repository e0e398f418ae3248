"""Position task variables: the hand centre (EFF), fingertips, points relative to an object.

For a point p(q) fixed to a robot body (a site), phi = p (world frame, m) and J = dp/dq, the
(3, 14) point Jacobian. Relative to an object o at rest with position p_o and rotation R_o,
phi = R_o^T (p - p_o) (the point in the object's frame; with ``in_object_frame=False`` the world
axes, phi = p - p_o) and J = R_o^T J_p. A held object moves with the palm: its centre's
Jacobian is the palm's point Jacobian at that centre. :class:`AxisDistance` is a point's
horizontal distance from an upright object's axis and its height above the object's centre.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from pbi.belief.configuration import Configuration
from pbi.control.tasks.base import TaskVariable
from pbi.robot.description import DOF


class PointPosition(TaskVariable):
    """phi = world position (3,) of a site of the robot."""

    dim = 3

    def __init__(self, site: str, rho: float = 0.0, target: ArrayLike | None = None,
                 nu: float = 0.0, velocity_target: ArrayLike | None = None) -> None:
        super().__init__(rho, target, nu, velocity_target)
        self.site = site
        self.name = f"pos({site})"

    def compute(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        return (configuration.site_position(self.site),
                configuration.site_jacobian(self.site))


class EndEffectorPosition(PointPosition):
    """EFF: the hand centre (between the fingertips, on the hand axis), world frame."""

    def __init__(self, rho: float = 0.0, target: ArrayLike | None = None, nu: float = 0.0,
                 velocity_target: ArrayLike | None = None) -> None:
        super().__init__("hand_centre", rho, target, nu, velocity_target)
        self.name = "EFF"


class FingertipPosition(PointPosition):
    """The tip of finger ``f1``, ``f2`` (the thumb) or ``f3``, world frame."""

    def __init__(self, finger: str, rho: float = 0.0, target: ArrayLike | None = None,
                 nu: float = 0.0, velocity_target: ArrayLike | None = None) -> None:
        if finger not in ("f1", "f2", "f3"):
            raise ValueError(f"finger: expected f1, f2 or f3, got {finger!r}")
        super().__init__(f"{finger}_tip", rho, target, nu, velocity_target)
        self.name = f"tip({finger})"


class ObjectRelativePosition(PointPosition):
    """A robot site's position relative to an object at rest (object frame by default)."""

    def __init__(self, site: str, object_id: str, rho: float = 0.0, target: ArrayLike | None = None,
                 nu: float = 0.0, velocity_target: ArrayLike | None = None,
                 in_object_frame: bool = True) -> None:
        super().__init__(site, rho, target, nu, velocity_target)
        self.object_id = object_id
        self.in_object_frame = in_object_frame
        self.name = f"pos({site}|{object_id})"

    def compute(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        p, J = super().compute(configuration)
        po, Ro = configuration.object_pose(self.object_id)
        if not self.in_object_frame:
            return p - po, J
        return Ro.T @ (p - po), Ro.T @ J


class HeldObjectPosition(TaskVariable):
    """phi = a point of the held object (its centre plus ``offset`` in its frame), world frame.

    The held object moves rigidly with the palm, so J is the palm's point Jacobian there. For an
    object that is not held, J = 0 (nothing the robot does moves it).
    """

    dim = 3

    def __init__(self, object_id: str, offset: ArrayLike = (0.0, 0.0, 0.0), rho: float = 0.0,
                 target: ArrayLike | None = None, nu: float = 0.0,
                 velocity_target: ArrayLike | None = None) -> None:
        super().__init__(rho, target, nu, velocity_target)
        self.object_id = object_id
        self.offset = np.asarray(offset, float)
        self.name = f"pos({object_id})"

    def compute(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        po, Ro = configuration.object_pose(self.object_id)
        p = po + Ro @ self.offset
        if configuration.belief.held_object != self.object_id:
            return p, np.zeros((3, DOF))
        return p, configuration.point_jacobian(configuration.model.palm_body, p)


class HeldObjectAbove(HeldObjectPosition):
    """phi = the held object's centre's horizontal position (x, y), world frame: conditioned
    over a place's descent, the object is lowered vertically."""

    dim = 2

    def __init__(self, object_id: str, rho: float = 0.0, target: ArrayLike | None = None) -> None:
        super().__init__(object_id, rho=rho, target=target)
        self.name = f"above({object_id})"

    def compute(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        p, J = super().compute(configuration)
        return p[:2], J[:2]


class AxisDistance(TaskVariable):
    """phi = (horizontal distance of a robot site from an upright object's axis, the site's
    height above the object's centre) (2,).

    With u the unit horizontal vector from the axis to the site, J = (u^T J_p[x, y]; J_p[z]).
    Used by the pre-grasp: fingertips at the object's radius plus a clearance, at mid-height.
    """

    dim = 2

    def __init__(self, site: str, object_id: str, rho: float = 0.0,
                 target: ArrayLike | None = None) -> None:
        super().__init__(rho, target, 0.0, None)
        self.site = site
        self.object_id = object_id
        self.name = f"around({site}|{object_id})"

    def compute(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        p, J = configuration.site_position(self.site), configuration.site_jacobian(self.site)
        c = configuration.object_position(self.object_id)
        vx, vy = float(p[0] - c[0]), float(p[1] - c[1])
        d = math.hypot(vx, vy)
        out = np.empty((2, DOF))
        if d > 1e-9:
            np.add(J[0] * (vx / d), J[1] * (vy / d), out=out[0])
        else:
            out[0] = 0.0
        out[1] = J[2]
        return np.array([d, p[2] - c[2]]), out
