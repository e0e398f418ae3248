"""The robot's work cell as it is set up and calibrated: the table, where piles may stand, and
the stereo camera's mount and optics.

Frames: world x points from the robot's base across the table, z up; the table top is z = 0.
These are facts of the cell that a real lab measures once (the table's extent, the camera's
calibrated pose); every layer may use them. The simulator builds its world from them, and the
robot plans with them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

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


def in_pile_region(xy) -> bool:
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
