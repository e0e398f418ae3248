"""The robot's work cell as it is set up and calibrated: the table, where piles may stand, and
the stereo camera's mount and optics.

Frames: world x points from the robot's base across the table, z up; the table top is z = 0.
These are facts of the cell that a real lab measures once (the table's extent, the camera's
calibrated pose, the pan-tilt unit's kinematics); every layer may use them. The simulator
builds its world from them, and the robot plans with them.

Pan-tilt unit. The stereo rig sits on a pan-tilt unit (:class:`PanTiltUnit`): the pan axis is
vertical through the mount point M, the tilt axis horizontal through M, perpendicular to the
look direction. With the rig's neutral look direction at azimuth alpha_0 and elevation beta_0
(:meth:`StereoRig.axes`), the head at pan psi and tilt theta (tilt > 0 looks up) looks along

    f = (cos b cos a, cos b sin a, sin b),   a = alpha_0 + psi,  b = beta_0 + theta,

with right = (sin a, -cos a, 0), up = right x f, and the rig's optical centre at
c = M + d_f f + d_u u (``centre_offset_m`` = (d_f, d_u) ahead of and above the axes); M is
chosen so that c is :attr:`StereoRig.centre` at pan = tilt = 0. Each eye is c -+ right b / 2
and :meth:`PanTiltUnit.calibration` gives the pair's calibration for any (psi, theta): the
robot computes it from the unit's readings, as a real driver does from its encoders.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from pbi.robot.interface import CameraCalibration, StereoCalibration

#: the table top (x range, y range, m); its surface is z = 0
TABLE_EXTENT = ((0.15, 1.05), (-0.70, 0.70))
#: the floor lies this far below the table top (m)
TABLE_HEIGHT_M = 0.75
#: where piles may stand (world x, y ranges, m): the part of the table the arm reaches well
PILE_REGION = ((0.35, 0.75), (-0.38, 0.38))
#: and no farther than this from the robot's base axis (the world's z axis), m: a vertical top
#: grasp of a pile's top, or a place on it, needs the wrist 0.37 m above the hand centre, and
#: beyond about 0.64 m the arm reaches that only fully stretched (or not at all for high piles)
PILE_REACH_M = 0.64
#: the highest pile (m) a scene may hold, and a benchmark may build
MAX_PILE_HEIGHT_M = 0.35
#: free space between the rims of neighbouring piles (m)
MIN_PILE_GAP_M = 0.10


def in_pile_region(xy: Sequence[float] | np.ndarray) -> bool:
    """Whether a pile may stand at ``xy``: inside :data:`PILE_REGION` and within
    :data:`PILE_REACH_M` of the robot's base axis."""
    (x0, x1), (y0, y1) = PILE_REGION
    return bool(x0 <= xy[0] <= x1 and y0 <= xy[1] <= y1 and math.hypot(*xy) <= PILE_REACH_M)


@dataclass(frozen=True)
class StereoRig:
    """Placement and optics of the stereo camera (the paper's Bumblebee, downscaled by 2).

    ``centre`` the midpoint of the two eyes and ``target`` the point the rig looks at (world,
    m); ``baseline_m`` between the eyes; images of ``width`` x ``height`` pixels with a
    vertical field of view of ``fovy_deg``.
    """

    centre: tuple[float, float, float] = (0.18, 0.56, 0.66)
    target: tuple[float, float, float] = (0.56, -0.02, 0.05)
    baseline_m: float = 0.12
    width: int = 512
    height: int = 384
    fovy_deg: float = 42.0

    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unit vectors (right, up, forward) of the rig in world coordinates."""
        f = np.asarray(self.target, float) - np.asarray(self.centre, float)
        f /= np.linalg.norm(f)
        x = np.cross(f, [0.0, 0.0, 1.0])
        x /= np.linalg.norm(x)
        y = np.cross(x, f)
        return x, y, f

    def eye_positions(self) -> tuple[np.ndarray, np.ndarray]:
        """World positions (3,) of the left and the right eye."""
        x, _, _ = self.axes()
        c = np.asarray(self.centre, float)
        return c - x * self.baseline_m / 2, c + x * self.baseline_m / 2


#: the views (pan, tilt) rad of the pan-tilt unit that together show every place a pile may
#: stand (:func:`in_pile_region`, piles up to :data:`MAX_PILE_HEIGHT_M`) fully in both eyes:
#: ``centre`` is the rig's neutral view (the paper's fixed camera), ``near`` looks down at the
#: part of the region closest to the camera, ``far`` at the far side (tests/test_world_ptu.py)
VIEWS: Mapping[str, tuple[float, float]] = MappingProxyType(
    {"centre": (0.0, 0.0), "near": (0.1, -0.2), "far": (-0.35, 0.1)})


@dataclass(frozen=True)
class PanTiltUnit:
    """The stereo rig's pan-tilt unit: kinematics (module docstring), limits and drive.

    Modelled on a small stepper-driven unit of the FLIR PTU-D46 class: each axis moves toward
    its commanded position with a trapezoidal velocity profile (``max_speed_rad_s``,
    ``acceleration_rad_s2``), a command takes effect ``command_latency_s`` after it is sent,
    a position reading is ``reading_latency_s`` old, and positions are whole steps of
    ``resolution_rad``. Angles are (pan, tilt), rad, relative to the rig's neutral view.
    """

    centre_offset_m: tuple[float, float] = (0.03, 0.05)
    pan_limits_rad: tuple[float, float] = (-1.2, 1.2)
    tilt_limits_rad: tuple[float, float] = (-0.9, 0.6)
    max_speed_rad_s: float = 1.0
    acceleration_rad_s2: float = 4.0
    command_latency_s: float = 0.03
    reading_latency_s: float = 0.01
    resolution_rad: float = 2.2e-4

    def limits(self) -> np.ndarray:
        """(2, 2) lower and upper limits of (pan, tilt), rad."""
        return np.array([self.pan_limits_rad, self.tilt_limits_rad], float)

    def head_axes(self, rig: StereoRig, angles: Sequence[float] | np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unit vectors (right, up, forward) of the rig at ``angles`` (pan, tilt)."""
        _, _, f0 = rig.axes()
        a = math.atan2(f0[1], f0[0]) + float(angles[0])
        b = math.asin(float(np.clip(f0[2], -1.0, 1.0))) + float(angles[1])
        f = np.array([math.cos(b) * math.cos(a), math.cos(b) * math.sin(a), math.sin(b)])
        x = np.array([math.sin(a), -math.cos(a), 0.0])
        return x, np.cross(x, f), f

    def mount(self, rig: StereoRig) -> np.ndarray:
        """(3,) the point M where the pan and tilt axes meet (world, m)."""
        _, u0, f0 = rig.axes()
        df, du = self.centre_offset_m
        return np.asarray(rig.centre, float) - df * f0 - du * u0

    def head_frame(self, rig: StereoRig,
                   angles: Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The head's frame at ``angles``: its origin M (3,) and rotation (3, 3) whose columns
        are forward, left and up (world)."""
        x, u, f = self.head_axes(rig, angles)
        return self.mount(rig), np.stack([f, -x, u], axis=1)

    def eye_positions(self, rig: StereoRig,
                      angles: Sequence[float] | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World positions (3,) of the left and the right eye at ``angles``."""
        x, u, f = self.head_axes(rig, angles)
        df, du = self.centre_offset_m
        c = self.mount(rig) + df * f + du * u
        return c - x * rig.baseline_m / 2, c + x * rig.baseline_m / 2

    def calibration(self, rig: StereoRig,
                    angles: Sequence[float] | np.ndarray) -> StereoCalibration:
        """The stereo pair's calibration (OpenCV conventions) with the head at ``angles``."""
        x, u, f = self.head_axes(rig, angles)
        R = np.stack([x, -u, f])  # camera x right, y down, z forward
        fpx = (rig.height / 2) / math.tan(math.radians(rig.fovy_deg) / 2)
        K = np.array([[fpx, 0.0, (rig.width - 1) / 2], [0.0, fpx, (rig.height - 1) / 2],
                      [0.0, 0.0, 1.0]])
        left, right = self.eye_positions(rig, angles)
        cams = [CameraCalibration(rig.width, rig.height, K, R, -R @ p) for p in (left, right)]
        return StereoCalibration(cams[0], cams[1], rig.baseline_m)
