"""The robot: a 7-DoF LWA-like arm carrying a 7-DoF SDH-like three-finger hand, as MJCF.

Everything is generated from primitives (capsules, cylinders, boxes); nothing is downloaded.

Arm (Schunk LWA-like). Seven revolute joints alternating roll (about the link's long axis, z)
and pitch (about y): ``arm_1`` roll at the base, ``arm_2`` pitch at the shoulder, ``arm_3`` roll
of the upper arm, ``arm_4`` pitch at the elbow 0.408 m above the shoulder, ``arm_5`` roll of the
forearm, ``arm_6`` pitch at the wrist 0.3165 m above the elbow, ``arm_7`` roll of the flange
0.1927 m beyond the wrist (the link lengths of the public ``schunk_description``).

Hand (Schunk SDH-like). A cylindrical palm on the flange and three fingers on its face: the
thumb (finger 2) is fixed; fingers 1 and 3 sit side by side opposite it and turn about their own
long axes by the one *knuckle* joint, in opposite senses (0: both face the thumb, a parallel
grip; pi/3: the three fingers point at the palm axis, a centric grip). Each finger has a
proximal and a distal joint (positive closes). Robot joint vector q (n = 14)::

    q = (arm_1..arm_7, knuckle, f1_prox, f1_dist, f2_prox, f2_dist, f3_prox, f3_dist)

In MuJoCo the knuckle is two hinges (one per finger) that always receive the same command;
:data:`JOINT_MAP` says which MuJoCo joints make up each robot joint.

Tactile arrays. Each of the six finger segments carries an array of 6 x 14 cells (6 across the
finger, 14 along it) tiling its inner face (about 3.7 x 6.2 mm on a proximal, 3.7 x 4.9 mm on a
distal segment). A cell is a MuJoCo ``touch`` sensor on a thin box site covering that cell's
patch of the face: it sums the normal force of the contacts whose contact point lies inside the
site. pbi reports a cell as its mean normal pressure in MPa (force / cell area); the segment's
scalar is y_i = (sum of its cells)^0.7.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from xml.etree import ElementTree as ET

import numpy as np

ARM_JOINTS = ("arm_1", "arm_2", "arm_3", "arm_4", "arm_5", "arm_6", "arm_7")
HAND_JOINTS = ("knuckle", "f1_prox", "f1_dist", "f2_prox", "f2_dist", "f3_prox", "f3_dist")
JOINTS = ARM_JOINTS + HAND_JOINTS
ARM_DOF = len(ARM_JOINTS)
HAND_DOF = len(HAND_JOINTS)
DOF = ARM_DOF + HAND_DOF

#: robot joint -> the MuJoCo hinge joints that realise it (the knuckle drives two hinges).
JOINT_MAP: dict[str, tuple[str, ...]] = {j: (j,) for j in JOINTS}
JOINT_MAP["knuckle"] = ("knuckle_1", "knuckle_3")

FINGERS = ("f1", "f2", "f3")
#: the six tactile arrays, in the order of every tactile reading.
SEGMENTS = ("f1_prox", "f1_dist", "f2_prox", "f2_dist", "f3_prox", "f3_dist")
#: indices into SEGMENTS of the three fingertip (distal) arrays.
FINGERTIPS = (1, 3, 5)
TACTILE_SHAPE = (6, 14)
TACTILE_EXPONENT = 0.7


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


@dataclass(frozen=True)
class RobotModelOptions:
    """What to include when generating the robot's MJCF."""

    tactile_sites: bool = True  # the 504 touch-sensor cells (the physics model needs them)
    actuators: bool = True
    params: RobotParameters = field(default_factory=RobotParameters)


#: The home posture: hand high near the table's edge pointing down, fingers open, clear of
#: every pile position and of the stereo camera's view of the pile region.
HOME_Q = np.array([0.0, -0.2, 0.0, 1.75, 0.0, 1.59, 0.0,
                   np.pi / 3, -0.35, 0.35, -0.35, 0.35, -0.35, 0.35])


_CHAIN = ("robot_base", "link_1", "link_2", "link_3", "link_4", "link_5", "link_6", "link_7",
          "palm")
#: body pairs that the mechanism keeps apart (neighbours in the chain up to two apart, the palm
#: and the finger bases and proximal segments): no contact, no collision cost.
SELF_COLLISION_EXCLUDES: tuple[tuple[str, str], ...] = tuple(
    [(_CHAIN[i], _CHAIN[j]) for i in range(len(_CHAIN)) for j in range(i + 1, min(i + 4,
                                                                              len(_CHAIN)))]
    + [("palm", f"{f}_prox") for f in FINGERS]
    + [(f"{f}_base", f"{f}_dist") for f in FINGERS]
    + [("link_7", f"{f}_base") for f in FINGERS]
)


def _fmt(values) -> str:
    return " ".join(f"{v:.6g}" for v in np.atleast_1d(values))


def _sub(parent: ET.Element, tag: str, **attrs) -> ET.Element:
    return ET.SubElement(parent, tag, {k: (_fmt(v) if not isinstance(v, str) else v)
                                       for k, v in attrs.items()})


def cell_name(segment: str, i: int, j: int) -> str:
    """Name of the site/sensor of cell (i across, j along) on a segment's pad."""
    return f"tac_{segment}_{i}_{j}"


def build_robot(parent: ET.Element, worldbody: ET.Element, options: RobotModelOptions,
                base_pos=(0.0, 0.0, 0.0)) -> None:
    """Add the robot's bodies to ``worldbody`` and its actuators/sensors to ``parent`` (mujoco).

    Joint ranges are the physical limits; the robot interface clips commands to them.
    """
    p = options.params
    lim = p.limits()
    base = _sub(worldbody, "body", name="robot_base", pos=base_pos)
    _sub(base, "geom", name="base_column", type="cylinder", size=(0.08, 0.1), pos=(0, 0, 0.1),
         rgba="0.25 0.25 0.28 1", mass=8.0, **{"class": "robot"})

    # Arm chain: (name, axis, offset of this joint from the previous along z, link length)
    chain = [
        ("arm_1", "0 0 1", 0.10, p.base_height_m - 0.10),
        ("arm_2", "0 1 0", p.base_height_m - 0.10, 0.0),
        ("arm_3", "0 0 1", 0.0, p.upper_arm_m),
        ("arm_4", "0 1 0", p.upper_arm_m, 0.0),
        ("arm_5", "0 0 1", 0.0, p.forearm_m),
        ("arm_6", "0 1 0", p.forearm_m, 0.0),
        ("arm_7", "0 0 1", 0.0, p.wrist_m),
    ]
    body = base
    colours = ["0.85 0.85 0.87 1", "0.2 0.35 0.7 1"]
    for k, (name, axis, offset, length) in enumerate(chain):
        body = _sub(body, "body", name=f"link_{k + 1}", pos=(0, 0, offset))
        _sub(body, "joint", name=name, axis=axis, range=lim[k], armature=p.arm_armature,
             damping=0.5)
        r = p.arm_radius_m[k]
        if length > 0:
            # a capsule along the link, leaving room at its ends for the next module
            z0, z1 = r * 0.9, max(length - r * 0.9, r * 0.9 + 1e-3)
            _sub(body, "geom", name=f"link_{k + 1}_geom", type="capsule",
                 fromto=(0, 0, z0, 0, 0, z1), size=r, rgba=colours[k % 2],
                 mass=p.link_mass_kg[k], **{"class": "robot"})
        else:
            # a pitch module: a short cylinder across the joint axis
            _sub(body, "geom", name=f"link_{k + 1}_geom", type="cylinder",
                 fromto=(0, -r, 0, 0, r, 0), size=r * 1.05, rgba=colours[k % 2],
                 mass=p.link_mass_kg[k], **{"class": "robot"})
    flange = _sub(body, "body", name="flange", pos=(0, 0, p.wrist_m))
    _build_hand(flange, options)

    if options.actuators:
        act = _sub(parent, "actuator")
        for k, name in enumerate(ARM_JOINTS):
            _sub(act, "position", name=f"act_{name}", joint=name, kp=1.0, ctrlrange=lim[k])
        for name in HAND_JOINTS:
            for mj in JOINT_MAP[name]:
                k = JOINTS.index(name)
                _sub(act, "position", name=f"act_{mj}", joint=mj, kp=1.0, ctrlrange=lim[k],
                     forcerange=(-2.0, 2.0))
    contact = _sub(parent, "contact")
    for a, b in SELF_COLLISION_EXCLUDES:
        _sub(contact, "exclude", body1=a, body2=b)
    if options.tactile_sites:
        sens = _sub(parent, "sensor")
        for seg in SEGMENTS:
            for i in range(TACTILE_SHAPE[0]):
                for j in range(TACTILE_SHAPE[1]):
                    _sub(sens, "touch", name=cell_name(seg, i, j), site=cell_name(seg, i, j))


def _build_hand(flange: ET.Element, options: RobotModelOptions) -> None:
    p = options.params
    lim = p.limits()
    palm = _sub(flange, "body", name="palm")
    _sub(palm, "geom", name="palm_geom", type="cylinder", size=(p.palm_radius_m,
         p.palm_length_m / 2), pos=(0, 0, p.palm_length_m / 2), rgba="0.3 0.3 0.32 1",
         mass=p.hand_mass_kg, **{"class": "robot"})
    _sub(palm, "site", name="hand_centre", pos=(0, 0, p.palm_length_m + p.hand_centre_m),
         size=0.006, rgba="1 0.8 0 0.6", group=4)
    _sub(palm, "site", name="palm_face", pos=(0, 0, p.palm_length_m), size=0.004, group=4)
    zf = p.palm_length_m
    half_s = p.finger_spacing_m / 2
    # finger base: position on the palm face, yaw of its closing direction, knuckle joint axis
    bases = {
        "f1": ((p.finger_offset_m / 2, half_s, zf), math.pi, "0 0 1"),
        "f2": ((-p.finger_offset_m, 0.0, zf), 0.0, None),
        "f3": ((p.finger_offset_m / 2, -half_s, zf), math.pi, "0 0 -1"),
    }
    for finger, (pos, yaw, knuckle_axis) in bases.items():
        quat = (math.cos(yaw / 2), 0, 0, math.sin(yaw / 2))
        fb = _sub(palm, "body", name=f"{finger}_base", pos=pos, quat=quat)
        if knuckle_axis is not None:
            _sub(fb, "joint", name=f"knuckle_{finger[1]}", axis=knuckle_axis, range=lim[7],
                 armature=p.hand_armature, damping=0.05)
        _sub(fb, "geom", name=f"{finger}_knuckle_geom", type="cylinder",
             size=(0.014, 0.008), pos=(0, 0, 0.004), rgba="0.35 0.35 0.37 1", mass=0.05,
             **{"class": "robot"})
        parent = fb
        for seg, length in (("prox", p.proximal_m), ("dist", p.distal_m)):
            z = 0.016 if seg == "prox" else p.proximal_m
            joint = f"{finger}_{seg}"
            b = _sub(parent, "body", name=f"{finger}_{seg}", pos=(0, 0, z))
            k = JOINTS.index(joint)
            _sub(b, "joint", name=joint, axis="0 1 0", range=lim[k], armature=p.hand_armature,
                 damping=0.05)
            hx, hy = p.finger_half_thickness_m, p.finger_half_width_m
            _sub(b, "geom", name=f"{joint}_geom", type="box", size=(hx, hy, length / 2),
                 pos=(0, 0, length / 2), rgba="0.15 0.15 0.15 1",
                 mass=p.finger_segment_mass_kg, **{"class": "finger"})
            if seg == "dist":
                _sub(b, "site", name=f"{finger}_tip", pos=(0, 0, length), size=0.004, group=4)
            # the pad: its normal is the segment's local +x (toward the palm axis)
            _sub(b, "site", name=f"{joint}_pad", pos=(hx, 0, length / 2), size=0.003, group=4)
            if options.tactile_sites:
                _add_cells(b, joint, length, p)
            parent = b


def _add_cells(body: ET.Element, segment: str, length: float, p: RobotParameters) -> None:
    """6 x 14 touch cells tiling the segment's inner face.

    The cells tile the whole face, so that a contact anywhere on it is felt; the outermost
    cells reach a few millimetres past the face's edges, where MuJoCo places the contact points
    of a line contact.
    """
    ni, nj = TACTILE_SHAPE
    pw, pl = cell_size_m(segment, p)
    edge = 0.003
    for i in range(ni):
        for j in range(nj):
            y0, y1 = -p.finger_half_width_m + i * pw, -p.finger_half_width_m + (i + 1) * pw
            z0, z1 = j * pl, (j + 1) * pl
            y0 -= edge if i == 0 else 0.0
            y1 += edge if i == ni - 1 else 0.0
            z0 -= edge if j == 0 else 0.0
            z1 += edge if j == nj - 1 else 0.0
            # thin box straddling the face: contact points lie between the surfaces
            _sub(body, "site", name=cell_name(segment, i, j), type="box",
                 pos=(p.finger_half_thickness_m, (y0 + y1) / 2, (z0 + z1) / 2),
                 size=(0.006, (y1 - y0) / 2, (z1 - z0) / 2), rgba="0.9 0.6 0.1 0.25",
                 group=5)


def cell_size_m(segment: str, p: RobotParameters) -> tuple[float, float]:
    """(across, along) size of one tactile cell of a segment, m."""
    length = p.distal_m if segment.endswith("dist") else p.proximal_m
    return 2 * p.finger_half_width_m / TACTILE_SHAPE[0], length / TACTILE_SHAPE[1]


def cell_area_m2(segment: str, p: RobotParameters | None = None) -> float:
    """Area of one tactile cell of a segment (the unit of its pressure), m^2."""
    w, l = cell_size_m(segment, p or RobotParameters())
    return w * l


def robot_defaults(default: ET.Element) -> None:
    """Default classes for robot geometry (collision groups and contact parameters)."""
    robot = _sub(default, "default", **{"class": "robot"})
    _sub(robot, "geom", contype="1", conaffinity="1", group="1", condim="3", friction="0.6")
    finger = _sub(default, "default", **{"class": "finger"})
    _sub(finger, "geom", contype="1", conaffinity="1", group="1", condim="6",
         friction="1.2 0.02 0.001", priority="1", solref="0.004 1", solimp="0.95 0.99 0.001")
