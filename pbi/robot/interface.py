"""The robot interface: what every layer above the hardware talks to.

It mirrors the protocols of the paper's hardware (Schunk LWA arm, SDH hand, Bumblebee stereo
camera), so that a real robot driver could implement it:

- ``send_arm_positions(q_ref)`` (7,) rad, at 100 Hz; an on-board PID follows the reference like
  a position smoothing with a half-decay time of about 20 ms;
- ``send_hand_velocities(qdot_ref)`` (7,) rad/s, at about 10 Hz; each joint reaches the
  commanded velocity with constant acceleration;
- ``send_ptu_positions(angles)`` (2,) rad: (pan, tilt) of the stereo rig's pan-tilt unit,
  reached with the unit's own speed, acceleration and latency
  (:class:`pbi.robot.workcell.PanTiltUnit`); ``read_ptu()`` its encoder positions;
- ``read_joints()``, ``read_tactile()`` (six 6 x 14 arrays and their scalars),
  ``capture_stereo()`` (at 2–4 Hz; each frame's calibration is the rig's pose at the pan-tilt
  unit's reading when the frame was taken), and a clock ``time_s()``;
- ``step()`` advances the robot by one control period (on hardware: waits for the next tick).

Commands outside the joint limits are clipped and counted; commands with NaN or the wrong shape
are refused with :class:`CommandError` and the robot holds its last safe command.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from pbi.errors import PbiError

CONTROL_PERIOD_S = 0.01  # 100 Hz arm command rate
HAND_PERIOD_S = 0.1  # 10 Hz hand command rate


class CommandError(PbiError):
    """A command was refused (NaN, wrong shape); the robot holds its last safe command."""


@dataclass(frozen=True)
class JointState:
    """Joint readings at ``time_s``: q (14,) rad and qdot (14,) rad/s, robot joint order."""

    time_s: float
    q: np.ndarray
    qdot: np.ndarray

    @property
    def arm(self) -> np.ndarray:
        return self.q[:7]

    @property
    def hand(self) -> np.ndarray:
        return self.q[7:]


@dataclass(frozen=True)
class PanTiltState:
    """Pan-tilt unit readings at ``time_s``: ``angles`` (2,) (pan, tilt) rad, ``velocities``
    (2,) rad/s, and whether the unit is still moving toward its last command."""

    time_s: float
    angles: np.ndarray
    velocities: np.ndarray
    moving: bool


@dataclass(frozen=True)
class TactileReading:
    """Tactile readings at ``time_s``.

    ``cells`` (6, 6, 14): per segment (f1_prox, f1_dist, f2_prox, f2_dist, f3_prox, f3_dist),
    the mean normal pressure of each cell in MPa. ``scalars`` (6,): y_i = (sum of cells)^0.7.
    """

    time_s: float
    cells: np.ndarray
    scalars: np.ndarray

    @property
    def fingertips(self) -> np.ndarray:
        """(3,) scalars of the three distal (fingertip) arrays."""
        return self.scalars[[1, 3, 5]]


@dataclass(frozen=True)
class CameraCalibration:
    """Pinhole calibration of one eye in OpenCV conventions (x right, y down, z forward).

    ``K`` (3, 3) intrinsics in pixels, pixel (0, 0) the centre of the top-left pixel;
    ``R`` (3, 3), ``t`` (3,) map world points to camera coordinates: x_cam = R x_world + t.
    """
    width: int
    height: int
    K: np.ndarray
    R: np.ndarray
    t: np.ndarray

    @property
    def P(self) -> np.ndarray:
        """(3, 4) projection matrix K [R | t]."""
        return self.K @ np.hstack([self.R, self.t[:, None]])

    @property
    def position(self) -> np.ndarray:
        """(3,) optical centre in world coordinates."""
        return -self.R.T @ self.t

    def project(self, points: np.ndarray) -> np.ndarray:
        """World points (N, 3) -> pixel coordinates (N, 2)."""
        pc = np.asarray(points, float) @ self.R.T + self.t
        uv = pc @ self.K.T
        return uv[:, :2] / uv[:, 2:3]


@dataclass(frozen=True)
class StereoCalibration:
    left: CameraCalibration
    right: CameraCalibration
    baseline_m: float

    def triangulate(self, uv_left: np.ndarray, uv_right: np.ndarray) -> np.ndarray:
        """Linear (DLT) triangulation of matched pixels (N, 2) -> world points (N, 3)."""
        uv_left = np.atleast_2d(np.asarray(uv_left, float))
        uv_right = np.atleast_2d(np.asarray(uv_right, float))
        Pl, Pr = self.left.P, self.right.P
        out = np.empty((len(uv_left), 3))
        for k, ((ul, vl), (ur, vr)) in enumerate(zip(uv_left, uv_right, strict=True)):
            A = np.stack([ul * Pl[2] - Pl[0], vl * Pl[2] - Pl[1],
                          ur * Pr[2] - Pr[0], vr * Pr[2] - Pr[1]])
            _, _, vt = np.linalg.svd(A)
            X = vt[-1]
            out[k] = X[:3] / X[3]
        return out


@dataclass(frozen=True)
class StereoFrame:
    """One stereo pair captured at ``time_s``: RGB images (H, W, 3) uint8 and calibration."""
    time_s: float
    left: np.ndarray
    right: np.ndarray
    calibration: StereoCalibration


@runtime_checkable
class Robot(Protocol):
    """The hardware-like interface that pbi's control, grasping and perception use."""

    def send_arm_positions(self, q_ref: np.ndarray) -> None: ...

    def send_hand_velocities(self, qdot_ref: np.ndarray) -> None: ...

    def send_ptu_positions(self, angles: np.ndarray) -> None: ...

    def read_ptu(self) -> PanTiltState: ...

    def read_joints(self) -> JointState: ...

    def read_tactile(self) -> TactileReading: ...

    def capture_stereo(self) -> StereoFrame: ...

    def time_s(self) -> float: ...

    def step(self) -> None: ...

    @property
    def camera_period_s(self) -> float:
        """Time between two new stereo frames, s."""
        ...

    @property
    def joint_limits(self) -> np.ndarray:
        """(14, 2) lower and upper limits, rad."""
        ...

    @property
    def ptu_limits(self) -> np.ndarray:
        """(2, 2) lower and upper limits of the pan-tilt unit's (pan, tilt), rad."""
        ...
