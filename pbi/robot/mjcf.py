"""The robot and its work cell as MJCF: the kinematic, collision and sensor model of
:mod:`pbi.robot.description`, generated from primitives (capsules, cylinders, boxes); nothing is
downloaded.

:func:`workcell_mjcf` writes the cell every model of pbi shares: the floor, the table with its
legs, the robot's pedestal and the robot itself. The simulator (:mod:`pbi.world.model`) adds
physics settings, lights, cameras and the scene's objects; the robot's internal model
(:mod:`pbi.belief`) adds the objects it believes in. Both therefore number the cell's geoms
alike.

In MuJoCo the knuckle is two hinges (one per turning finger) that always receive the same
command (:data:`~pbi.robot.description.JOINT_MAP`). A tactile cell is a MuJoCo ``touch`` sensor
on a thin box site covering that cell's patch of the segment's inner face: it sums the normal
force of the contacts whose contact point lies inside the site.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from xml.etree import ElementTree as ET

import numpy as np
from numpy.typing import ArrayLike

from pbi.robot.description import (
    ARM_JOINTS,
    HAND_CENTRE_SITE,
    HAND_JOINTS,
    JOINT_MAP,
    JOINTS,
    PALM_FACE_SITE,
    SEGMENTS,
    SELF_COLLISION_EXCLUDES,
    TACTILE_SHAPE,
    RobotParameters,
    cell_size_m,
    fingertip_site,
    pad_site,
)
from pbi.robot.workcell import TABLE_EXTENT, TABLE_HEIGHT_M


@dataclass(frozen=True)
class RobotModelOptions:
    """What to include when generating the robot's MJCF."""

    tactile_sites: bool = True  # the 504 touch-sensor cells (the physics model needs them)
    actuators: bool = True
    params: RobotParameters = field(default_factory=RobotParameters)


def _fmt(values: ArrayLike) -> str:
    return " ".join(f"{v:.6g}" for v in np.atleast_1d(values))


def _sub(parent: ET.Element, tag: str, **attrs: ArrayLike) -> ET.Element:
    return ET.SubElement(parent, tag, {k: (_fmt(v) if not isinstance(v, str) else v)
                                       for k, v in attrs.items()})


def cell_name(segment: str, i: int, j: int) -> str:
    """Name of the site/sensor of cell (i across, j along) on a segment's pad."""
    return f"tac_{segment}_{i}_{j}"


def build_robot(parent: ET.Element, worldbody: ET.Element, options: RobotModelOptions,
                base_pos: ArrayLike = (0.0, 0.0, 0.0)) -> None:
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
    _sub(palm, "site", name=HAND_CENTRE_SITE, pos=(0, 0, p.palm_length_m + p.hand_centre_m),
         size=0.006, rgba="1 0.8 0 0.6", group=4)
    _sub(palm, "site", name=PALM_FACE_SITE, pos=(0, 0, p.palm_length_m), size=0.004, group=4)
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
                _sub(b, "site", name=fingertip_site(finger), pos=(0, 0, length), size=0.004,
                     group=4)
            # the pad: its normal is the segment's local +x (toward the palm axis)
            _sub(b, "site", name=pad_site(joint), pos=(hx, 0, length / 2), size=0.003, group=4)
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


def robot_defaults(default: ET.Element) -> None:
    """Default classes for robot geometry (collision groups and contact parameters)."""
    robot = _sub(default, "default", **{"class": "robot"})
    _sub(robot, "geom", contype="1", conaffinity="1", group="1", condim="3", friction="0.6")
    finger = _sub(default, "default", **{"class": "finger"})
    _sub(finger, "geom", contype="1", conaffinity="1", group="1", condim="6",
         friction="1.2 0.02 0.001", priority="1", solref="0.004 1", solimp="0.95 0.99 0.001")


def _table_and_floor(asset: ET.Element, world: ET.Element) -> None:
    """The floor, the table top with its legs and the robot's pedestal (with their materials)."""
    ET.SubElement(asset, "texture", name="floor_tex", type="2d", builtin="checker",
                  rgb1="0.32 0.33 0.36", rgb2="0.28 0.29 0.32", width="256", height="256")
    ET.SubElement(asset, "material", name="floor_mat", texture="floor_tex", texrepeat="6 6")
    add_table_material(asset)
    ET.SubElement(world, "geom", name="floor", type="plane", size="3 3 0.1",
                  pos=f"0 0 {-TABLE_HEIGHT_M}", material="floor_mat", contype="1",
                  conaffinity="1", group="0")
    (tx0, tx1), (ty0, ty1) = TABLE_EXTENT
    ET.SubElement(world, "geom", name="table", type="box",
                  size=_fmt9([(tx1 - tx0) / 2, (ty1 - ty0) / 2, 0.02]),
                  pos=_fmt9([(tx0 + tx1) / 2, (ty0 + ty1) / 2, -0.02]), material="table_mat",
                  contype="1", conaffinity="1", group="0", friction="0.8 0.01 0.001")
    for k, (lx, ly) in enumerate([(tx0 + 0.05, ty0 + 0.05), (tx0 + 0.05, ty1 - 0.05),
                                  (tx1 - 0.05, ty0 + 0.05), (tx1 - 0.05, ty1 - 0.05)]):
        ET.SubElement(world, "geom", name=f"table_leg_{k}", type="box",
                      size=_fmt9([0.03, 0.03, (TABLE_HEIGHT_M - 0.04) / 2]),
                      pos=_fmt9([lx, ly, -0.04 - (TABLE_HEIGHT_M - 0.04) / 2]),
                      rgba="0.45 0.4 0.35 1", contype="0", conaffinity="0", group="0")
    ET.SubElement(world, "geom", name="pedestal", type="box", size="0.12 0.12 0.375",
                  pos=f"0 0 {-TABLE_HEIGHT_M / 2}", rgba="0.3 0.3 0.33 1", contype="1",
                  conaffinity="1", group="0")


def _fmt9(v: ArrayLike) -> str:
    return " ".join(f"{x:.9g}" for x in np.atleast_1d(v))


def add_table_material(asset: ET.Element) -> None:
    """The table top's texture and material ``table_mat``."""
    ET.SubElement(asset, "texture", name="table_tex", type="2d", builtin="flat",
                  rgb1="0.78 0.72 0.62", rgb2="0.74 0.68 0.58", mark="random", random="0.02",
                  markrgb="0.70 0.64 0.55", width="512", height="512")
    ET.SubElement(asset, "material", name="table_mat", texture="table_tex", texrepeat="2 2",
                  specular="0.1")


@dataclass(frozen=True)
class Workcell:
    """The MJCF tree of the cell (:func:`workcell_mjcf`) and the elements others add to."""
    root: ET.Element
    default: ET.Element
    asset: ET.Element
    worldbody: ET.Element


def workcell_mjcf(name: str, options: RobotModelOptions | None = None) -> Workcell:
    """The cell's MJCF tree: compiler settings, the robot's default classes, the floor, the
    table, the pedestal and the robot (with its actuators, contact excludes and tactile
    sensors as ``options`` says). Geoms are numbered in this order in every model built on
    it."""
    options = options or RobotModelOptions()
    root = ET.Element("mujoco", model=name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    default = ET.SubElement(root, "default")
    robot_defaults(default)
    asset = ET.SubElement(root, "asset")
    world = ET.SubElement(root, "worldbody")
    _table_and_floor(asset, world)
    build_robot(root, world, options)
    return Workcell(root, default, asset, world)
