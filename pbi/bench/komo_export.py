"""The robot, table and objects in the ``.g`` format of the rai library (``robotic`` on PyPI).

The export reads the MJCF that :mod:`pbi.robot.description` generates (the same text the
internal model compiles: no tactile cells, no actuators), so both libraries see one set of
primitives and parameters. Every MJCF body becomes frames of a rai kinematic tree:

- a body without a joint: one frame ``B(parent) { Q: [p, q] }``, (p, q) the body's position and
  unit quaternion (w, x, y, z) relative to its parent (``X`` for a root frame: its world pose);
- a body with a hinge of axis a: ``B_origin(parent) { Q: [p, q (x) r_a] }``, the joint frame
  ``J(B_origin) { joint: hingeZ }`` and ``B(J) { Q: [0, r_a^-1] }``, r_a the rotation taking
  z onto a. In world terms X_B = X_parent T(p, q) R_a R_z(theta) R_a^T = X_parent T(p, q)
  R(a, theta): MuJoCo's hinge about a. A hinge that repeats another robot joint (the knuckle is
  two hinges, :data:`pbi.robot.description.JOINT_MAP`) ``mimic``-s the first one.

Joint frames take the robot joint's name (``arm_1`` ... ``f3_dist``, ``knuckle``), so rai's
joint names are :data:`pbi.robot.description.JOINTS`; a body frame named like its joint (the
finger segments) is ``<body>_body``. Geoms and sites keep their MJCF names as child frames of
their body: a capsule or cylinder given by
``fromto`` (a, b) sits at (a + b)/2 with its z along b - a, rai size [|b - a|, r]; a box of half
sizes h is an ``ssBox`` [2h, 0]; a site is a frame without a shape. Collision geoms
(contype or conaffinity set) carry ``contact: 1``.

rai's own collision model (:func:`swept_world_frames`, for KOMO's accumulated-collision
feature) grows every collision shape by a radius m into its sphere-swept form, the Minkowski
sum with a ball of radius m, so that two grown shapes touch when the true ones are 2 m apart:
a cylinder [h, r] becomes an ``ssCylinder`` [h + 2m, r + m, m], an ``ssBox`` [x, y, z, r] an
``ssBox`` [x + 2m, y + 2m, z + 2m, r + m], a capsule [l, r] a capsule [l, r + m], a sphere [r]
a sphere [r + m]. Which pairs collide is said with rai's ``contact`` flags: ``contact: -k``
leaves out the shapes of the k links above a shape's own link in the kinematic tree (a link:
the frames between two joints); shapes of one link never collide with each other.

:func:`parse_g` reads the subset written here back and :func:`frame_poses` evaluates the
tree's forward kinematics, so the export can be checked against MuJoCo without rai.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from dataclasses import dataclass, replace
from xml.etree import ElementTree as ET

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from pbi.belief.configuration import Configuration
from pbi.errors import InputError
from pbi.robot.description import FINGERS, JOINT_MAP, RobotParameters
from pbi.robot.mjcf import RobotModelOptions
from pbi.world.model import world_mjcf

#: world geoms exported with the robot: what pbi's collision model counts (the table)
WORLD_GEOMS = ("table",)
#: rai ``contact`` flags of :func:`swept_world_frames`: an arm shape does not collide with the
#: shapes of the three links above it (pbi's arm excludes, links fewer than four apart), a
#: finger shape with the two above it (its own finger's segments and the palm)
ARM_CONTACT = -3
FINGER_CONTACT = -2


@dataclass(frozen=True)
class GFrame:
    """One frame of a ``.g`` file.

    ``pos`` (3,) and ``quat`` (4,, w first) relative to ``parent``; ``joint`` a rai joint type
    (only ``"hingeZ"`` is written) with ``limits`` (lo, hi) rad or ``mimic`` (the joint frame it
    repeats); ``shape`` and ``size`` as rai reads them; ``contact`` rai's flag: 0 no
    collisions, 1 with the shapes of every other link, -k not with those of the k links above
    its own.
    """

    name: str
    parent: str | None = None
    pos: tuple[float, ...] = (0.0, 0.0, 0.0)
    quat: tuple[float, ...] = (1.0, 0.0, 0.0, 0.0)
    joint: str | None = None
    limits: tuple[float, ...] | None = None
    mimic: str | None = None
    shape: str | None = None
    size: tuple[float, ...] | None = None
    contact: int = 0


# ---------------------------------------------------------------------- rotations
def quat_mul(a: ArrayLike, b: ArrayLike) -> np.ndarray:
    """Hamilton product a b of quaternions (w, x, y, z)."""
    out = np.empty(4)
    mujoco.mju_mulQuat(out, np.asarray(a, float), np.asarray(b, float))
    return out


def quat_matrix(q: ArrayLike) -> np.ndarray:
    """Rotation matrix (3, 3) of a quaternion (w, x, y, z), normalised first."""
    q = np.asarray(q, float)
    R = np.empty(9)
    mujoco.mju_quat2Mat(R, q / np.linalg.norm(q))
    return R.reshape(3, 3)


def quat_z_to(v: ArrayLike) -> np.ndarray:
    """The shortest rotation (w, x, y, z) taking the z axis onto the direction of v (half a
    turn about x for -z)."""
    out = np.empty(4)
    mujoco.mju_quatZ2Vec(out, np.asarray(v, float))
    return out


def _conj(q: ArrayLike) -> np.ndarray:
    out = np.empty(4)
    mujoco.mju_negQuat(out, np.asarray(q, float))
    return out


def _floats(text: str | None, n: int | None = None,
            default: ArrayLike | None = None) -> np.ndarray:
    if text is None:
        return np.asarray(default, float)
    out = np.array([float(t) for t in text.split()])
    if n is not None and len(out) != n:
        raise InputError("robot MJCF", f"expected {n} numbers, got {text!r}")
    return out


# ---------------------------------------------------------------------- MJCF -> frames
def _name(element: ET.Element) -> str:
    name = element.get("name")
    if name is None:  # pbi's MJCF names every body, geom and site it exports
        raise InputError("robot MJCF", f"a {element.tag} without a name")
    return name


def _find(element: ET.Element, path: str) -> ET.Element:
    found = element.find(path)
    if found is None:
        raise InputError("robot MJCF", f"no {path}")
    return found


def _geom_frames(geom: ET.Element, body: str | None) -> GFrame:
    name = _name(geom)
    kind = geom.get("type", "sphere")
    size = _floats(geom.get("size"))
    contact = geom.get("contype", "1") != "0" or geom.get("conaffinity", "1") != "0"
    if geom.get("class") in ("robot", "finger"):
        contact = True  # the robot's default classes set contype = conaffinity = 1
    fromto = geom.get("fromto")
    if fromto is not None:
        if kind not in ("capsule", "cylinder"):
            raise InputError(f"robot MJCF: geom {name}", f"fromto on a {kind}")
        ft = _floats(fromto, 6)
        a, b = ft[:3], ft[3:]
        pos, quat = (a + b) / 2, quat_z_to(b - a)
        dims: tuple[float, ...] = (float(np.linalg.norm(b - a)), float(size[0]))
    else:
        pos = _floats(geom.get("pos"), 3, (0.0, 0.0, 0.0))
        quat = _floats(geom.get("quat"), 4, (1.0, 0.0, 0.0, 0.0))
        if kind in ("capsule", "cylinder"):
            dims = (2 * float(size[1]), float(size[0]))
        elif kind == "box":
            dims = tuple(2 * float(s) for s in size[:3]) + (0.0,)
        else:
            raise InputError(f"robot MJCF: geom {name}", f"unsupported geom type {kind!r}")
    shape = "ssBox" if kind == "box" else kind
    return GFrame(name, body, tuple(pos), tuple(quat), shape=shape, size=dims,
                  contact=int(contact))


def _mujoco_to_robot_joint() -> dict[str, str]:
    return {mj: j for j, mjs in JOINT_MAP.items() for mj in mjs}


def _body_frames(body: ET.Element, parent: str | None, out: list[GFrame]) -> None:
    name = _name(body)
    pos = _floats(body.get("pos"), 3, (0.0, 0.0, 0.0))
    quat = _floats(body.get("quat"), 4, (1.0, 0.0, 0.0, 0.0))
    joints = body.findall("joint")
    if len(joints) > 1:
        raise InputError(f"robot MJCF: body {name}", "more than one joint")
    if joints:
        j = joints[0]
        if j.get("type", "hinge") != "hinge":
            raise InputError(f"robot MJCF: joint {j.get('name')}", "only hinges are exported")
        if j.get("pos") is not None and np.any(_floats(j.get("pos"), 3) != 0):
            raise InputError(f"robot MJCF: joint {j.get('name')}", "a hinge off the body origin")
        ra = quat_z_to(_floats(j.get("axis"), 3, (0.0, 0.0, 1.0)))
        mj = _name(j)
        robot_joint = _mujoco_to_robot_joint().get(mj, mj)
        first = JOINT_MAP.get(robot_joint, (mj,))[0]
        origin = f"{name}_origin"
        out.append(GFrame(origin, parent, tuple(pos), tuple(quat_mul(quat, ra))))
        if first == mj:
            rng = _floats(j.get("range"), 2)
            out.append(GFrame(robot_joint, origin, joint="hingeZ",
                              limits=(float(rng[0]), float(rng[1]))))
            jframe = robot_joint
        else:
            out.append(GFrame(mj, origin, joint="hingeZ", mimic=robot_joint))
            jframe = mj
        if name == jframe:  # a finger segment's body and joint share the name
            name = f"{name}_body"
        out.append(GFrame(name, jframe, quat=tuple(_conj(ra))))
    else:
        out.append(GFrame(name, parent, tuple(pos), tuple(quat)))
    for geom in body.findall("geom"):
        out.append(_geom_frames(geom, name))
    for site in body.findall("site"):
        out.append(GFrame(_name(site), name,
                          tuple(_floats(site.get("pos"), 3, (0.0, 0.0, 0.0))),
                          tuple(_floats(site.get("quat"), 4, (1.0, 0.0, 0.0, 0.0)))))
    for child in body.findall("body"):
        _body_frames(child, name, out)


def robot_frames(params: RobotParameters | None = None,
                 world_geoms: tuple[str, ...] = WORLD_GEOMS) -> list[GFrame]:
    """The robot (and the named world geoms) as frames, from the internal model's MJCF."""
    options = RobotModelOptions(tactile_sites=False, actuators=False,
                                   params=params or RobotParameters())
    xml, _ = world_mjcf(None, options=options, overview_camera=False)
    world = _find(ET.fromstring(xml), "worldbody")
    out: list[GFrame] = []
    for geom in world.findall("geom"):
        if geom.get("name") in world_geoms:
            out.append(_geom_frames(geom, None))
    base = _find(world, "body[@name='robot_base']")
    _body_frames(base, None, out)
    return out


def object_frames(configuration: Configuration, parent: GFrame | None = None
                  ) -> list[GFrame]:
    """The believed objects at their poses in a configuration of the internal model: a body
    frame ``obj_<id>`` and its cylinder ``obj_<id>_col``; ``parent``: a root frame the body
    frames hang from (their poses relative to it), else world frames."""
    out = []
    for o in configuration.objects:
        pos, R = configuration.object_pose(o.id)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, R.ravel())
        body = f"obj_{o.id}"
        if parent is None:
            out.append(GFrame(body, None, tuple(pos), tuple(quat)))
        else:
            inv = _conj(parent.quat)
            rel = quat_matrix(inv) @ (pos - np.asarray(parent.pos, float))
            out.append(GFrame(body, parent.name, tuple(rel), tuple(quat_mul(inv, quat))))
        out.append(GFrame(f"{body}_col", body, shape="cylinder",
                          size=(o.height_m, o.radius_m), contact=1))
    return out


def world_frames(configuration: Configuration) -> list[GFrame]:
    """Robot, table and the believed objects at a configuration: the collision world of a
    motion problem."""
    return robot_frames() + object_frames(configuration)


def sphere_swept(frame: GFrame, radius_m: float) -> GFrame:
    """The frame with its shape grown by ``radius_m`` into rai's sphere-swept form (the
    Minkowski sum with a ball; see the module docstring); a frame without a shape is
    returned as it is."""
    m = float(radius_m)
    if frame.shape is None:
        return frame
    s = _size(frame)
    if frame.shape in ("cylinder", "ssCylinder"):
        rs = s[2] if frame.shape == "ssCylinder" else 0.0
        return replace(frame, shape="ssCylinder", size=(s[0] + 2 * m, s[1] + m, rs + m))
    if frame.shape == "ssBox":
        return replace(frame, size=(s[0] + 2 * m, s[1] + 2 * m, s[2] + 2 * m, s[3] + m))
    if frame.shape == "capsule":
        return replace(frame, size=(s[0], s[1] + m))
    if frame.shape == "sphere":
        return replace(frame, size=(s[0] + m,))
    raise InputError(f"frame {frame.name}", f"no sphere-swept form of a {frame.shape!r}")


def swept_world_frames(configuration: Configuration, radius_m: float) -> list[GFrame]:
    """The collision world of :func:`world_frames` in rai's own terms: every collision shape
    grown by ``radius_m`` (:func:`sphere_swept`); the objects hang from the table (one link:
    the table and the objects never collide with each other, nor does a pile with itself);
    arm shapes carry ``contact:`` :data:`ARM_CONTACT`, finger shapes :data:`FINGER_CONTACT`,
    the table and the objects 1."""
    robot = robot_frames()
    table = next(f for f in robot if f.name == "table")
    fingers = tuple(f"{f}_" for f in FINGERS)
    out = []
    for f in robot:
        if f.contact:
            flag = (1 if f.name in WORLD_GEOMS
                    else FINGER_CONTACT if f.name.startswith(fingers) else ARM_CONTACT)
            f = replace(sphere_swept(f, radius_m), contact=flag)
        out.append(f)
    for f in object_frames(configuration, parent=table):
        out.append(sphere_swept(f, radius_m) if f.contact else f)
    return out


# ---------------------------------------------------------------------- text
def _num(x: float) -> str:
    return f"{x + 0.0:.12g}"  # + 0.0: no "-0"


def _size(frame: GFrame) -> tuple[float, ...]:
    if frame.size is None:
        raise InputError(f"frame {frame.name}", f"a {frame.shape} without a size")
    return frame.size


def _list(values: Iterable[float]) -> str:
    return "[" + ", ".join(_num(v) for v in values) + "]"


def to_text(frames: list[GFrame]) -> str:
    """The frames as ``.g`` text, one frame a line, parents before children."""
    lines = ["# pbi robot and scene, generated by pbi.bench.komo_export"]
    for f in frames:
        attrs = []
        if f.pos != (0.0, 0.0, 0.0) or f.quat != (1.0, 0.0, 0.0, 0.0):
            key = "Q" if f.parent else "X"  # rai: a root frame's pose is absolute
            attrs.append(f"{key}: {_list(tuple(f.pos) + tuple(f.quat))}")
        if f.joint:
            attrs.append(f"joint: {f.joint}")
        if f.limits is not None:
            attrs.append(f"limits: {_list(f.limits)}")
        if f.mimic:
            attrs.append(f'mimic: "{f.mimic}"')
        if f.shape:
            attrs.append(f"shape: {f.shape}, size: {_list(_size(f))}")
        if f.contact:
            attrs.append(f"contact: {int(f.contact)}")
        head = f"{f.name}({f.parent})" if f.parent else f.name
        lines.append(f"{head}: {{ {', '.join(attrs)} }}")
    return "\n".join(lines) + "\n"


_LINE = re.compile(r"^(?P<name>[A-Za-z0-9_]+)(\((?P<parent>[A-Za-z0-9_]+)\))?:\s*\{(?P<body>.*)\}$")
_ATTR = re.compile(r"(?P<key>[A-Za-z_]+):\s*(?P<value>\[[^\]]*\]|\"[^\"]*\"|[^,\s]+)")


def parse_g(text: str, where: str = ".g") -> list[GFrame]:
    """Read back the ``.g`` subset that :func:`to_text` writes (one frame a line)."""
    frames = []
    for k, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        m = _LINE.match(line)
        if m is None:
            raise InputError(f"{where}: line {k}", f"expected 'name(parent): {{ ... }}', got "
                                                   f"{line[:60]!r}")
        attrs = {a["key"]: a["value"] for a in _ATTR.finditer(m["body"])}
        vec = lambda s: tuple(float(v) for v in s.strip("[]").split(","))  # noqa: E731
        key = "Q" if m["parent"] else "X"
        q = vec(attrs[key]) if key in attrs else (0, 0, 0, 1, 0, 0, 0)
        if len(q) != 7:
            raise InputError(f"{where}: line {k}: {key}", f"expected 7 numbers, got {len(q)}")
        frames.append(GFrame(
            m["name"], m["parent"], tuple(q[:3]), tuple(q[3:]), attrs.get("joint"),
            vec(attrs["limits"]) if "limits" in attrs else None,
            attrs["mimic"].strip('"') if "mimic" in attrs else None, attrs.get("shape"),
            vec(attrs["size"]) if "size" in attrs else None, int(attrs.get("contact", 0))))
    return frames


def frame_poses(frames: list[GFrame], joints: dict[str, float]) -> dict[str, tuple]:
    """World (position (3,), rotation (3, 3)) of every frame for joint angles ``joints``
    (joint frame name -> rad; a mimic joint takes its source's angle; missing joints are 0)."""
    poses: dict[str, tuple[np.ndarray, np.ndarray]] = {}
    for f in frames:
        if f.parent is None:
            p0, R0 = np.zeros(3), np.eye(3)
        elif f.parent in poses:
            p0, R0 = poses[f.parent]
        else:
            raise InputError(f"frame {f.name}", f"parent {f.parent!r} is not defined before it")
        R = R0 @ quat_matrix(f.quat)
        p = p0 + R0 @ np.asarray(f.pos, float)
        if f.joint is not None:
            if f.joint != "hingeZ":
                raise InputError(f"frame {f.name}", f"unsupported joint {f.joint!r}")
            theta = joints.get(f.mimic or f.name, 0.0)
            c, s = math.cos(theta), math.sin(theta)
            R = R @ np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        poses[f.name] = (p, R)
    return poses
