"""The robot's kinematic model: the robot, the table and the believed objects' shapes, compiled.

A :class:`KinematicModel` never changes after it is built: the MuJoCo model of the work cell
(the same generated MJCF as the simulated hardware, without actuators and tactile cells) with
one mocap cylinder ``obj_<id>`` (geom ``obj_<id>_col``) per believed object, the lookups of
names to ids, the joint map and limits, and the collidable pairs. Its state, the scratch of
one evaluation, is a :class:`~pbi.belief.configuration.Configuration`.

Joints. MuJoCo's Jacobians are over its 15 hinge dofs (the knuckle is two hinges); ``E``
(15 x 14) maps robot joint velocities to hinge velocities, so a robot Jacobian is J_mj E.

Collision pairs (:meth:`KinematicModel.collision_pairs`): robot-table, robot-object, the robot
self-pairs that can meet (segments of different fingers, the hand against the base and the
arm's first links, arm links at least four bodies apart), and, when an object is held, held
object-table and held object-other objects (never the held object against the robot).
In a plan's check the fingers' pairs with the table and the base column carry an allowance
(:data:`FIXED_GEOMETRY_ALLOWANCE_M`, :mod:`pbi.belief.distances`).
"""

from __future__ import annotations

from collections.abc import Sequence
from xml.etree import ElementTree as ET

import mujoco
import numpy as np

from pbi.belief.belief import UNPLACED_POSITION, ObjectShape
from pbi.belief.distances import CollisionPairs
from pbi.errors import InputError
from pbi.robot.description import (
    CHAIN,
    DOF,
    HAND_BODIES,
    JOINT_MAP,
    JOINTS,
    SELF_COLLISION_EXCLUDES,
    RobotParameters,
)
from pbi.robot.mjcf import RobotModelOptions, workcell_mjcf

#: the MuJoCo arena of the model's data: kinematics and distance queries need little of it, and
#: a configuration's data is then cheap to allocate (MuJoCo's default is about 15 MB)
ARENA = "1M"
#: the robot geoms that never meet an object (the base column stands on the pedestal)
_NO_OBJECT_CONTACT = ("base_column",)
#: how much nearer than a collision margin a plan may bring a finger to the fixed geometry of
#: the cell, the table and the robot's base column, m: a plan's check (not COL's cost, which
#: keeps pushing the fingers out to the margin) counts their distance this much more. The
#: margin (3 cm) covers the believed objects' pose errors (about 1 cm from stereo) and the
#: arm's tracking; the table and the base are calibrated, so only the tracking (a few mm at the
#: hand) is left. Without it a grasp near the table's near edge found no plan: the tilted top
#: grasp of an upright cylinder at x = 0.2 m keeps its lowest fingertip 2.3 cm from the table
#: (tests/test_agent_sim.py). In COL itself it weakened the fingers' barrier: an across reach
#: of a cylinder lying at x = 0.23 m, which converges with it, ended with a fingertip in the
#: table.
FIXED_GEOMETRY_ALLOWANCE_M = 0.015
_FIXED_GEOMETRY = ("table", "base_column")
_FINGER_GEOMS = tuple(f"f{k}_{seg}_geom" for k in (1, 2, 3) for seg in ("knuckle", "prox", "dist"))


def _names(m: mujoco.MjModel, kind: mujoco.mjtObj, count: int) -> list[str]:
    return [mujoco.mj_id2name(m, kind, i) or "" for i in range(count)]


class KinematicModel:
    """What the robot and the believed objects are (see the module docstring).

    ``ccd_tolerance`` and ``ccd_iterations``: MuJoCo's convex-collision settings, for exact
    distances (tests against finite differences); by default MuJoCo's.
    """

    def __init__(self, objects: Sequence[ObjectShape] = (), ccd_tolerance: float | None = None,
                 ccd_iterations: int | None = None) -> None:
        self.objects: tuple[ObjectShape, ...] = tuple(objects)
        cell = workcell_mjcf("pbi_internal_model",
                             RobotModelOptions(tactile_sites=False, actuators=False))
        ET.SubElement(cell.root, "size", memory=ARENA)
        x, y, z = UNPLACED_POSITION
        for o in self.objects:
            b = ET.SubElement(cell.worldbody, "body", name=f"obj_{o.id}", mocap="true",
                              pos=f"{x:g} {y:g} {z:g}")
            ET.SubElement(b, "geom", name=f"obj_{o.id}_col", type="cylinder",
                          size=f"{o.radius_m:.6g} {o.height_m / 2:.6g}", contype="0",
                          conaffinity="0", group="3")
        m = mujoco.MjModel.from_xml_string(ET.tostring(cell.root, encoding="unicode"))
        if ccd_tolerance is not None:
            m.opt.ccd_tolerance = ccd_tolerance
        if ccd_iterations is not None:
            m.opt.ccd_iterations = ccd_iterations
        self.mj_model = m
        self._ids = {kind: {name: i for i, name in enumerate(_names(m, obj, count)) if name}
                     for kind, obj, count in (("geom", mujoco.mjtObj.mjOBJ_GEOM, m.ngeom),
                                              ("body", mujoco.mjtObj.mjOBJ_BODY, m.nbody),
                                              ("site", mujoco.mjtObj.mjOBJ_SITE, m.nsite),
                                              ("joint", mujoco.mjtObj.mjOBJ_JOINT, m.njnt))}
        self._geom_names = [n or f"geom{g}" for g, n in
                            enumerate(_names(m, mujoco.mjtObj.mjOBJ_GEOM, m.ngeom))]
        hinges = [[self._ids["joint"][j] for j in JOINT_MAP[n]] for n in JOINTS]
        #: (15,) qpos addresses and (15,) the robot joint each one takes its angle from
        self.qpos_address = np.array([int(m.jnt_qposadr[j]) for js in hinges for j in js])
        self.qpos_joint = np.array([k for k, js in enumerate(hinges) for _ in js])
        #: (nv, 14) robot joint velocities to MuJoCo dof velocities
        self.E = np.zeros((m.nv, DOF))
        for k, js in enumerate(hinges):
            for j in js:
                self.E[int(m.jnt_dofadr[j]), k] = 1.0
        #: (14, 2) joint limits, rad
        self.limits = RobotParameters().limits()
        self.palm_body = self.body_id("palm")
        self._object_geom = {o.id: self.geom_id(f"obj_{o.id}_col") for o in self.objects}
        self._object_body = {o.id: self.body_id(f"obj_{o.id}") for o in self.objects}
        self._object_mocap = {o.id: int(m.body_mocapid[b]) for o, b in
                              zip(self.objects, self._object_body.values(), strict=True)}
        names = np.array(self._geom_names)
        self._allowed = np.isin(names, _FINGER_GEOMS)
        self._fixed = np.isin(names, _FIXED_GEOMETRY)
        self._build_robot_pairs()

    # ------------------------------------------------------------------ names
    def _id(self, kind: str, name: str) -> int:
        i = self._ids[kind].get(name)
        if i is None:
            raise InputError(kind, f"no {kind} named {name!r} in the internal model")
        return i

    def geom_id(self, name: str) -> int:
        return self._id("geom", name)

    def body_id(self, name: str) -> int:
        return self._id("body", name)

    def site_id(self, name: str) -> int:
        i = self._ids["site"].get(name)  # the tasks look sites up at every evaluation
        return self._id("site", name) if i is None else i

    def geom_name(self, g: int) -> str:
        return self._geom_names[g]

    def object_of_geom(self, name: str) -> str | None:
        """The believed object whose geom is called ``name``, else None."""
        return next((o for o, g in self._object_geom.items() if self._geom_names[g] == name),
                    None)

    def object_geom(self, object_id: str) -> int:
        """The geom of a believed object (an :class:`InputError` naming the known ids)."""
        g = self._object_geom.get(object_id)
        if g is None:
            known = ", ".join(self._object_geom) or "none"
            raise InputError("object", f"unknown object id {object_id!r} (known: {known})")
        return g

    def object_body(self, object_id: str) -> int:
        self.object_geom(object_id)
        return self._object_body[object_id]

    def object_mocap(self, object_id: str) -> int:
        self.object_geom(object_id)
        return self._object_mocap[object_id]

    @property
    def table_geom(self) -> int:
        return self.geom_id("table")

    # ------------------------------------------------------------------ pairs
    def _build_robot_pairs(self) -> None:
        m = self.mj_model
        robot_geoms = [g for g in range(m.ngeom)
                       if m.geom_bodyid[g] != 0 and not self._geom_names[g].startswith("obj_")]
        body_names = _names(m, mujoco.mjtObj.mjOBJ_BODY, m.nbody)
        body_name = lambda g: body_names[int(m.geom_bodyid[g])]  # noqa: E731
        excluded = {frozenset(p) for p in SELF_COLLISION_EXCLUDES}
        chain, hand = CHAIN, set(HAND_BODIES)
        table = self.table_geom
        pairs: list[tuple[int, int]] = [(g, table) for g in robot_geoms
                                        if body_name(g) != "robot_base"]
        for i, a in enumerate(robot_geoms):
            for b in robot_geoms[i + 1:]:
                ba, bb = body_name(a), body_name(b)
                if ba == bb or frozenset((ba, bb)) in excluded:
                    continue
                if ba in hand and bb in hand:
                    if ba[:2] != bb[:2] and ba != "palm" and bb != "palm":
                        pairs.append((a, b))  # segments of different fingers
                    continue
                if ba in chain and bb in chain:
                    pairs.append((a, b))  # arm links the excludes leave: >= 4 apart
                    continue
                arm = ba if ba not in hand else bb
                if arm in chain[:6]:
                    pairs.append((a, b))  # fingers against the base and the first links
        self._robot_pairs = tuple(pairs)
        self._object_contact_geoms = tuple(g for g in robot_geoms
                                           if self._geom_names[g] not in _NO_OBJECT_CONTACT)

    def collision_pairs(self, held_object: str | None, exclude_objects: Sequence[str] = (),
                        held_support: str | None = None) -> CollisionPairs:
        """The geom pairs the collision cost counts while ``held_object`` (or nothing) is held.

        ``exclude_objects``: objects whose pairs with the robot are left out (e.g. the object a
        reach is meant to touch at its end). The held object's pairs with the robot are never
        counted; its pairs with the table and the other objects are, except its pair with
        ``held_support`` (``"table"`` or an object id): what a place sets it down on.
        """
        pairs = list(self._robot_pairs)
        table = self.table_geom
        for o in self.objects:
            g = self._object_geom[o.id]
            if o.id == held_object:
                if held_support != "table":
                    pairs.append((g, table))
                pairs += [(g, self._object_geom[p.id]) for p in self.objects
                          if p.id != held_object and p.id != held_support]
                continue
            if o.id in exclude_objects:
                continue
            pairs += [(r, g) for r in self._object_contact_geoms]
        return self.pairs(pairs)

    def pairs(self, pairs: Sequence[tuple[int, int]] | np.ndarray, allowance: bool = False
              ) -> CollisionPairs:
        """Any geom pairs (K, 2), with what their distance bounds need of the model; with
        ``allowance``, the fingers' pairs with the fixed geometry carry
        :data:`FIXED_GEOMETRY_ALLOWANCE_M` (a plan's check)."""
        idx = np.array(pairs, dtype=int).reshape(-1, 2)
        if not allowance:
            return CollisionPairs.of(self.mj_model, idx)
        allowed = np.where(self._allowed[idx[:, 0]] & self._fixed[idx[:, 1]]
                           | self._allowed[idx[:, 1]] & self._fixed[idx[:, 0]],
                           FIXED_GEOMETRY_ALLOWANCE_M, 0.0)
        return CollisionPairs.of(self.mj_model, idx, allowed)

    def with_allowance(self, pairs: CollisionPairs) -> CollisionPairs:
        """The same pairs, the fingers' pairs with the fixed geometry carrying their
        allowance."""
        return self.pairs(pairs.index, allowance=True)
