"""The robot's internal model: its own kinematics and collision geometry, plus perceived objects.

This is the paper's "internal simulator": a MuJoCo model of the robot (the same generated MJCF
as the simulated hardware, without actuators and tactile cells) and the table, into which the
objects that perception reports are inserted as cylinders and moved. It has its own ``MjData``
and is never stepped: only kinematics, shortest distances and Jacobians.

Kinematics. ``set_q(q)`` (q the robot's 14 joints) runs forward kinematics. MuJoCo Jacobians are
over its 15 hinge dofs (the knuckle is two hinges); ``E`` (15 x 14) maps robot joint velocities
to hinge velocities, so a robot Jacobian is ``J_mj E``.

Collision pairs. :meth:`InternalModel.collision_pairs` lists the pairs the collision cost counts:
robot-table, robot-object, the robot self-pairs that can meet (fingers of different fingers,
hand against the base and the arm's first links, arm links at least four bodies apart), and, when
an object is held, held object-table and held object-other objects. For each pair,
:meth:`proximities` gives the shortest distance d (``mj_geomDistance``; negative when
penetrating) with its witness points p1, p2, and the Jacobian of d,
``dd/dq = n^T (J(p2) - J(p1))``, n the unit vector from p1 to p2 (flipped when d < 0).
A bounding-sphere test (tightened to sphere-against-box where one shape is a box, such as the
table), vectorised over all pairs, skips pairs farther apart than the query's margin before the
exact distance is computed. ``pairs`` may be a list or a (K, 2) integer array (cheaper).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from xml.etree import ElementTree as ET

import mujoco
import numpy as np

from pbi.errors import InputError
from pbi.robot.description import (
    DOF,
    FINGERS,
    HOME_Q,
    JOINT_MAP,
    JOINTS,
    SELF_COLLISION_EXCLUDES,
    RobotParameters,
)
from pbi.robot.mjcf import RobotModelOptions, workcell_mjcf

MAX_OBJECTS = 12
_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)


@dataclass(frozen=True)
class ObjectShape:
    """A cylinder the robot believes is there: id, radius and height (m)."""

    id: str
    radius_m: float
    height_m: float


@dataclass(frozen=True)
class Proximity:
    """A collision pair closer than the queried margin.

    ``d`` distance (m, negative when penetrating); ``p1``, ``p2`` (3,) witness points on the two
    shapes; ``J`` (14,) the gradient of d with respect to q; ``names`` the two geoms.
    """

    d: float
    p1: np.ndarray
    p2: np.ndarray
    J: np.ndarray
    names: tuple[str, str]


class InternalModel:
    """Kinematics, distances and Jacobians of the robot and the objects it believes in."""

    def __init__(self, objects: list[ObjectShape] | tuple[ObjectShape, ...] = ()):
        if len(objects) > MAX_OBJECTS:
            raise InputError("objects", f"at most {MAX_OBJECTS} objects, got {len(objects)}")
        self.objects = tuple(objects)
        cell = workcell_mjcf("pbi_internal_model",
                             RobotModelOptions(tactile_sites=False, actuators=False))
        root, world = cell.root, cell.worldbody
        for o in self.objects:
            b = ET.SubElement(world, "body", name=f"obj_{o.id}", mocap="true", pos="0 0 -5")
            ET.SubElement(b, "geom", name=f"obj_{o.id}_col", type="cylinder",
                          size=f"{o.radius_m:.6g} {o.height_m / 2:.6g}", contype="0",
                          conaffinity="0", group="3")
        self.model = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.nq = DOF
        jid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)  # noqa: E731
        self._qpos = [[int(m.jnt_qposadr[jid(j)]) for j in JOINT_MAP[n]] for n in JOINTS]
        #: qpos addresses and the robot joint each one takes its angle from
        self._qpos_adr = np.array([a for adrs in self._qpos for a in adrs])
        self._qpos_joint = np.array([k for k, adrs in enumerate(self._qpos) for _ in adrs])
        self.E = np.zeros((m.nv, DOF))
        for k, n in enumerate(JOINTS):
            for j in JOINT_MAP[n]:
                self.E[int(m.jnt_dofadr[jid(j)]), k] = 1.0
        self.limits = RobotParameters().limits()
        self.q = np.array(HOME_Q, float)
        self._geom_name = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or f"geom{g}"
                           for g in range(m.ngeom)]
        self._object_geom = {o.id: self.geom_id(f"obj_{o.id}_col") for o in self.objects}
        self._object_body = {o.id: self.body_id(f"obj_{o.id}") for o in self.objects}
        self._object_mocap = {o.id: int(m.body_mocapid[self._object_body[o.id]])
                              for o in self.objects}
        self.palm_body = self.body_id("palm")
        self._held: tuple[str, np.ndarray, np.ndarray] | None = None  # id, pos and mat in palm
        self._jacp = np.zeros((3, m.nv))
        self._bounds_cache: dict[int, tuple] = {}
        self._build_pairs()
        self.set_q(self.q)

    # ------------------------------------------------------------------ names
    def geom_id(self, name: str) -> int:
        g = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, name)
        if g < 0:
            raise InputError("geom", f"no geom named {name!r} in the internal model")
        return g

    def body_id(self, name: str) -> int:
        b = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, name)
        if b < 0:
            raise InputError("body", f"no body named {name!r} in the internal model")
        return b

    def geom_name(self, g: int) -> str:
        return self._geom_name[g]

    def object_geom(self, object_id: str) -> int:
        if object_id not in self._object_geom:
            known = ", ".join(self._object_geom) or "none"
            raise InputError("object", f"unknown object id {object_id!r} (known: {known})")
        return self._object_geom[object_id]

    # ------------------------------------------------------------------ pairs
    def _build_pairs(self) -> None:
        m = self.model
        robot_geoms = [g for g in range(m.ngeom)
                       if m.geom_bodyid[g] != 0 and not self._geom_name[g].startswith("obj_")]
        body_name = lambda g: mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY,  # noqa: E731
                                                int(m.geom_bodyid[g]))
        excluded = {frozenset(p) for p in SELF_COLLISION_EXCLUDES}
        chain = ["robot_base"] + [f"link_{k}" for k in range(1, 8)] + ["palm"]
        hand = {"palm"} | {f"{f}_{s}" for f in FINGERS for s in ("base", "prox", "dist")}
        pairs: list[tuple[int, int]] = []
        table = [self.geom_id("table")]
        for g in robot_geoms:
            if body_name(g) == "robot_base":
                continue  # the base column stands on the pedestal
            pairs += [(g, t) for t in table]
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
        self._robot_pairs = pairs
        self._robot_geoms = robot_geoms
        self._robot_geom_set = set(robot_geoms)

    def collision_pairs(self, exclude_objects: tuple[str, ...] = (),
                        held_support: str | None = None) -> list[tuple[int, int]]:
        """Geom pairs counted by the collision cost, given the current belief.

        ``exclude_objects``: objects whose pairs with the robot are left out (e.g. the object a
        reach is meant to touch at its end). The held object's pairs with the robot are never
        counted; its pairs with the table and the other objects are, except its pair with
        ``held_support`` (``"table"`` or an object id): what a place sets it down on.
        """
        pairs = list(self._robot_pairs)
        held = self._held[0] if self._held else None
        table = self.geom_id("table")
        for o in self.objects:
            g = self._object_geom[o.id]
            if o.id == held:
                if held_support != "table":
                    pairs.append((g, table))
                pairs += [(g, self._object_geom[p.id]) for p in self.objects
                          if p.id != held and p.id != held_support]
                continue
            if o.id in exclude_objects:
                continue
            pairs += [(r, g) for r in self._robot_geoms
                      if self._geom_name[r] not in ("base_column",)]
        return pairs

    # ------------------------------------------------------------------ state
    def set_q(self, q: np.ndarray) -> None:
        """Forward kinematics at robot joints q (14,); a held object moves with the palm."""
        q = np.asarray(q, float)
        self.q = q.copy()
        d = self.data
        d.qpos[self._qpos_adr] = q[self._qpos_joint]
        mujoco.mj_kinematics(self.model, d)
        if self._held is not None:
            self._update_held_pose()
        mujoco.mj_comPos(self.model, d)

    def set_object_pose(self, object_id: str, pos, quat=(1.0, 0.0, 0.0, 0.0)) -> None:
        """Place an object (its centre, world frame) as perception reported it."""
        self.object_geom(object_id)
        mid = self._object_mocap[object_id]
        self.data.mocap_pos[mid] = pos
        self.data.mocap_quat[mid] = quat
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_comPos(self.model, self.data)

    def object_pose(self, object_id: str) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), rotation matrix (3, 3)) of an object in the model."""
        b = self._object_body[object_id]
        return self.data.xpos[b].copy(), self.data.xmat[b].reshape(3, 3).copy()

    def grasp_object(self, object_id: str) -> None:
        """The object is now held: it moves rigidly with the palm from its current pose."""
        self.object_geom(object_id)
        pos, mat = self.object_pose(object_id)
        pp = self.data.xpos[self.palm_body]
        pm = self.data.xmat[self.palm_body].reshape(3, 3)
        self._held = (object_id, pm.T @ (pos - pp), pm.T @ mat)

    def release_object(self) -> None:
        self._held = None

    @property
    def held_object(self) -> str | None:
        return self._held[0] if self._held else None

    def _update_held_pose(self) -> None:
        """The held object's pose from the palm's: its mocap pose (what the next forward
        kinematics starts from) and the world frames forward kinematics would give its body
        and geom (the geom sits at the body's origin; the body's inertial frame, which no
        query reads, is not moved), without a second kinematics pass."""
        oid, rel_p, rel_m = self._held
        d = self.data
        pp = d.xpos[self.palm_body]
        pm = d.xmat[self.palm_body].reshape(3, 3)
        pos, mat = pp + pm @ rel_p, (pm @ rel_m).ravel()
        mid, b, g = self._object_mocap[oid], self._object_body[oid], self._object_geom[oid]
        d.mocap_pos[mid] = pos
        mujoco.mju_mat2Quat(d.mocap_quat[mid], mat)
        d.xquat[b] = d.mocap_quat[mid]
        d.xpos[b] = d.geom_xpos[g] = pos
        d.xmat[b] = d.geom_xmat[g] = mat

    # ------------------------------------------------------------------ kinematics
    def site_pos(self, name: str) -> np.ndarray:
        return self.data.site(name).xpos.copy()

    def site_xmat(self, name: str) -> np.ndarray:
        return self.data.site(name).xmat.reshape(3, 3).copy()

    def point_jacobian(self, body: int, point: np.ndarray) -> np.ndarray:
        """(3, 14) Jacobian of a world point fixed to ``body``."""
        mujoco.mj_jac(self.model, self.data, self._jacp, None, point, body)
        return self._jacp @ self.E

    def site_jacobian(self, name: str) -> np.ndarray:
        """(3, 14) position Jacobian of a site."""
        sid = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_SITE, name)
        mujoco.mj_jacSite(self.model, self.data, self._jacp, None, sid)
        return self._jacp @ self.E

    def body_rot_jacobian(self, body: int) -> np.ndarray:
        """(3, 14) angular-velocity Jacobian of a body."""
        jr = np.zeros((3, self.model.nv))
        mujoco.mj_jacBody(self.model, self.data, None, jr, body)
        return jr @ self.E

    def _jac_body(self, g: int) -> int:
        """The body whose motion moves geom g (a held object moves with the palm)."""
        if self._held is not None and g == self._object_geom[self._held[0]]:
            return self.palm_body
        return int(self.model.geom_bodyid[g])

    # ------------------------------------------------------------------ distances
    def proximities(self, pairs: list[tuple[int, int]] | np.ndarray, margin_m: float,
                    with_jacobians: bool = True, active: np.ndarray | None = None
                    ) -> list[Proximity]:
        """Pairs closer than ``margin_m``, with witness points and Jacobians of the distance.

        ``active`` (K,) bool: only these of ``pairs`` are queried (one cached pair array can
        then serve pair sets that change over time).
        """
        m, d = self.model, self.data
        idx = pairs if isinstance(pairs, np.ndarray) else np.asarray(pairs, dtype=int)
        if len(idx) == 0:
            return []
        near = self.lower_bounds(idx) < margin_m
        if active is not None:
            near &= active
        out: list[Proximity] = []
        fromto = np.zeros(6)
        for k in np.flatnonzero(near):
            g1, g2 = int(idx[k, 0]), int(idx[k, 1])
            dist = mujoco.mj_geomDistance(m, d, g1, g2, margin_m, fromto)
            if dist >= margin_m:
                continue
            p1, p2 = fromto[:3].copy(), fromto[3:].copy()
            J = np.zeros(DOF)
            if with_jacobians:
                v = p2 - p1
                nv = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
                if nv > 1e-12:
                    n = v * ((1.0 if dist >= 0 else -1.0) / nv)
                    # n^T (J(p2) - J(p1)), projected onto n before mapping to robot joints
                    g = np.zeros(m.nv)
                    for body, point, sign in ((self._jac_body(g2), p2, 1.0),
                                              (self._jac_body(g1), p1, -1.0)):
                        if body == 0 or m.body_mocapid[body] >= 0:
                            continue  # the world and free-standing objects do not move
                        mujoco.mj_jac(m, d, self._jacp, None, point, body)
                        g += sign * (n @ self._jacp)
                    J = g @ self.E
            out.append(Proximity(float(dist), p1, p2, J, (self._geom_name[g1],
                                                          self._geom_name[g2])))
        return out

    def lower_bounds(self, idx: np.ndarray) -> np.ndarray:
        """(K,) lower bounds of the distances of geom pairs ``idx`` (K, 2), vectorised.

        The bounding spheres' gap, tightened where the second geom is a box (the table, the
        finger segments): the distance from the first geom's bounding sphere to the box. What
        depends only on the pairs is cached for the last few arrays passed in (each entry keeps
        its array, so an id cannot be reused while cached). Bounds are for separated shapes: a
        negative value does not bound a penetration depth.
        """
        d = self.data
        _, a, b, rsum, box, bbox, bsize, brad = self._pair_arrays(idx)
        # take and in-place operations: this runs for every collision evaluation
        xpos = d.geom_xpos
        diff = xpos.take(a, 0)
        diff -= xpos.take(b, 0)
        gap = np.sqrt(np.einsum("ij,ij->i", diff, diff))
        gap -= rsum
        if len(box):
            R = d.geom_xmat.take(bbox, 0).reshape(-1, 3, 3)
            excess = np.einsum("kji,kj->ki", R, diff.take(box, 0))
            np.abs(excess, out=excess)
            excess -= bsize
            np.maximum(excess, 0.0, out=excess)
            to_box = np.sqrt(np.einsum("ij,ij->i", excess, excess))
            to_box -= brad
            gap[box] = np.maximum(gap[box], to_box)
        return gap

    def _pair_arrays(self, idx: np.ndarray) -> tuple:
        m = self.model
        cached = self._bounds_cache.get(id(idx))
        if cached is None or cached[0] is not idx:
            a, b = idx[:, 0].copy(), idx[:, 1].copy()
            rb = m.geom_rbound
            box = np.flatnonzero(m.geom_type[b] == _BOX)
            cached = (idx, a, b, rb[a] + rb[b], box, b[box], m.geom_size[b[box]], rb[a[box]])
            if len(self._bounds_cache) >= 8:
                self._bounds_cache.clear()
            self._bounds_cache[id(idx)] = cached
        return cached

    def lower_bounds_many(self, idx: np.ndarray, geom_xpos: np.ndarray,
                          geom_xmat: np.ndarray) -> np.ndarray:
        """(S, K) :meth:`lower_bounds` of pairs ``idx`` (K, 2) in S stored configurations:
        ``geom_xpos`` (S, ngeom, 3) and ``geom_xmat`` (S, ngeom, 9), copies of the data's
        arrays after :meth:`set_q` (one vectorised evaluation instead of S)."""
        _, a, b, rsum, box, bbox, bsize, brad = self._pair_arrays(idx)
        # coordinate by coordinate on (S, K) arrays: einsum over the short axes is slower
        d = [geom_xpos[:, a, j] - geom_xpos[:, b, j] for j in range(3)]
        gap = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) - rsum
        if len(box):
            R = geom_xmat[:, bbox]  # (S, B, 9), row-major 3 x 3
            db = [dj[:, box] for dj in d]
            total = 0.0
            for i in range(3):  # the i-th coordinate in the box's frame: (R^T d)_i
                e = R[:, :, i] * db[0] + R[:, :, 3 + i] * db[1] + R[:, :, 6 + i] * db[2]
                e = np.maximum(np.abs(e) - bsize[:, i], 0.0)
                total = total + e * e
            gap[:, box] = np.maximum(gap[:, box], np.sqrt(total) - brad)
        return gap

    def min_distance(self, pairs: list[tuple[int, int]], horizon_m: float = 1.0) -> float:
        """Smallest distance over ``pairs`` (capped at ``horizon_m``)."""
        prox = self.proximities(pairs, horizon_m, with_jacobians=False)
        return min((p.d for p in prox), default=horizon_m)
