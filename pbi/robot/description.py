"""What the robot is: joints, dimensions, limits, postures, hand presets and sensor layout.

The robot is a 7-DoF arm modelled on the Schunk LWA carrying a 7-DoF three-finger hand modelled
on the Schunk SDH. This module is its description, as a URDF and a data sheet would give it; it
knows nothing of any simulator. :mod:`pbi.robot.mjcf` turns it into a kinematic and collision
model; the simulator (:mod:`pbi.world`) and the robot's internal model (:mod:`pbi.belief`) both
build on that.

Arm. Seven revolute joints alternating roll (about the link's long axis, z) and pitch (about
y): ``arm_1`` roll at the base, ``arm_2`` pitch at the shoulder, ``arm_3`` roll of the upper
arm, ``arm_4`` pitch at the elbow 0.408 m above the shoulder, ``arm_5`` roll of the forearm,
``arm_6`` pitch at the wrist 0.3165 m above the elbow, ``arm_7`` roll of the flange 0.1927 m
beyond the wrist (the link lengths of the public ``schunk_description``).

Hand. A cylindrical palm on the flange and three fingers on its face: the thumb (finger 2) is
fixed; fingers 1 and 3 sit side by side opposite it and turn about their own long axes by the
one *knuckle* joint, in opposite senses (0: both face the thumb, a parallel grip; pi/3: the
three fingers point at the palm axis, a centric grip). Each finger has a proximal and a distal
joint (positive closes). Robot joint vector q (n = 14)::

    q = (arm_1..arm_7, knuckle, f1_prox, f1_dist, f2_prox, f2_dist, f3_prox, f3_dist)

The knuckle drives two hinges, one per turning finger, that always move together:
:data:`JOINT_MAP` says which hinges make up each robot joint.

Tactile arrays. Each of the six finger segments carries an array of 6 x 14 cells (6 across the
finger, 14 along it) tiling its inner face (about 3.7 x 6.2 mm on a proximal, 3.7 x 4.9 mm on a
distal segment). A cell reads the mean normal pressure on its patch in MPa (force / cell
area); the segment's scalar is y_i = (sum of its cells)^0.7.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

ARM_JOINTS = ("arm_1", "arm_2", "arm_3", "arm_4", "arm_5", "arm_6", "arm_7")
HAND_JOINTS = ("knuckle", "f1_prox", "f1_dist", "f2_prox", "f2_dist", "f3_prox", "f3_dist")
JOINTS = ARM_JOINTS + HAND_JOINTS
ARM_DOF = len(ARM_JOINTS)
HAND_DOF = len(HAND_JOINTS)
DOF = ARM_DOF + HAND_DOF

#: robot joint -> the hinges that realise it (the knuckle drives two).
JOINT_MAP: dict[str, tuple[str, ...]] = {j: (j,) for j in JOINTS}
JOINT_MAP["knuckle"] = ("knuckle_1", "knuckle_3")

FINGERS = ("f1", "f2", "f3")
#: the six tactile arrays, in the order of every tactile reading.
SEGMENTS = ("f1_prox", "f1_dist", "f2_prox", "f2_dist", "f3_prox", "f3_dist")
#: indices into SEGMENTS of the three fingertip (distal) arrays.
FINGERTIPS = (1, 3, 5)
TACTILE_SHAPE = (6, 14)
TACTILE_EXPONENT = 0.7

#: the name of the table in relational states and in the robot's models.
TABLE = "t"


@dataclass(frozen=True)
class RobotParameters:
    """Dimensions (m), masses (kg) and joint limits (rad) of the arm and hand."""

    base_height_m: float = 0.30  # floor of the base to the shoulder pitch axis
    upper_arm_m: float = 0.408
    forearm_m: float = 0.3165
    wrist_m: float = 0.1927
    arm_radius_m: tuple[float, ...] = (0.07, 0.06, 0.055, 0.05, 0.045, 0.04, 0.04)
    roll_limit_rad: float = math.radians(170.0)
    pitch_limit_rad: float = math.radians(115.0)
    palm_radius_m: float = 0.045
    palm_length_m: float = 0.07
    finger_offset_m: float = 0.038  # palm axis to the thumb's base
    finger_spacing_m: float = 0.066  # between the bases of fingers 1 and 3
    proximal_m: float = 0.0865
    distal_m: float = 0.0685
    finger_half_width_m: float = 0.011  # across the finger (the tactile pad's 6 cells)
    finger_half_thickness_m: float = 0.009
    knuckle_limit_rad: tuple[float, float] = (0.0, math.pi / 2)
    finger_limit_rad: tuple[float, float] = (-math.pi / 2, math.pi / 2)
    link_mass_kg: tuple[float, ...] = (3.0, 3.0, 2.5, 2.0, 1.6, 1.2, 0.8)
    hand_mass_kg: float = 1.0
    finger_segment_mass_kg: float = 0.08
    hand_centre_m: float = 0.11  # palm face to the hand centre (EFF), along the hand axis
    arm_armature: float = 0.3  # reflected rotor inertia of the arm joints (kg m^2)
    hand_armature: float = 0.005

    def limits(self) -> np.ndarray:
        """Joint limits, shape (14, 2), in the order of :data:`JOINTS`."""
        roll, pitch = self.roll_limit_rad, self.pitch_limit_rad
        arm = [(-roll, roll), (-pitch, pitch)] * 3 + [(-roll, roll)]
        hand = [self.knuckle_limit_rad] + [self.finger_limit_rad] * 6
        return np.array(arm + hand, dtype=float)


def _frozen(values: ArrayLike) -> np.ndarray:
    a = np.array(values, dtype=float)
    a.setflags(write=False)
    return a


#: (14,) the home posture: hand high near the table's edge pointing down, fingers open, clear
#: of every pile position and of the stereo camera's view of the pile region.
HOME_Q = _frozen([0.0, -0.2, 0.0, 1.75, 0.0, 1.59, 0.0,
                  np.pi / 3, -0.35, 0.35, -0.35, 0.35, -0.35, 0.35])

#: (14,) the posture the arm takes before perceiving: the home posture turned about the base
#: joint (arm_1 = 2.5 rad) so that the hand stands behind the base, out of both eyes' view (in
#: the home posture itself the hand hides the table's far corner in the right eye).
VIEW_POSTURE_Q = _frozen(np.r_[2.5, HOME_Q[1:]])

#: (7,) the hand's open posture (that of the home posture: centric grip, fingers open).
OPEN_HAND = _frozen(HOME_Q[ARM_DOF:])

#: joints the joint-limit cost keeps away from their limits: all but the knuckle, whose lower
#: limit (0) is the parallel grip, a working posture rather than a hazard.
LIMITED_JOINTS = tuple(k for k in range(DOF) if k != ARM_DOF)

#: the bodies of the kinematic chain, base to palm.
CHAIN = ("robot_base", "link_1", "link_2", "link_3", "link_4", "link_5", "link_6", "link_7",
         "palm")
#: the bodies of the hand.
HAND_BODIES = ("palm",) + tuple(f"{f}_{s}" for f in FINGERS for s in ("base", "prox", "dist"))
#: body pairs that the mechanism keeps apart (neighbours in the chain up to two apart, the palm
#: and the finger bases and proximal segments): no contact, no collision cost.
SELF_COLLISION_EXCLUDES: tuple[tuple[str, str], ...] = tuple(
    [(CHAIN[i], CHAIN[j]) for i in range(len(CHAIN)) for j in range(i + 1, min(i + 4,
                                                                            len(CHAIN)))]
    + [("palm", f"{f}_prox") for f in FINGERS]
    + [(f"{f}_base", f"{f}_dist") for f in FINGERS]
    + [("link_7", f"{f}_base") for f in FINGERS]
)

#: sites of the kinematic model: the hand centre (EFF), the palm face, the fingertips and the
#: centres of the six tactile pads (``<segment>_pad``, normal along the segment's local +x).
HAND_CENTRE_SITE = "hand_centre"
PALM_FACE_SITE = "palm_face"


def fingertip_site(finger: str) -> str:
    """The site at the tip of finger ``f1``, ``f2`` or ``f3``."""
    return f"{finger}_tip"


def pad_site(segment: str) -> str:
    """The site at the centre of a segment's tactile pad."""
    return f"{segment}_pad"


def cell_size_m(segment: str, p: RobotParameters | None = None) -> tuple[float, float]:
    """(across, along) size of one tactile cell of a segment, m."""
    p = p or RobotParameters()
    length = p.distal_m if segment.endswith("dist") else p.proximal_m
    return 2 * p.finger_half_width_m / TACTILE_SHAPE[0], length / TACTILE_SHAPE[1]


def cell_area_m2(segment: str, p: RobotParameters | None = None) -> float:
    """Area of one tactile cell of a segment (the unit of its pressure), m^2."""
    w, l = cell_size_m(segment, p)
    return w * l
