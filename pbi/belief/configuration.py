"""A configuration: the robot's joints q with everything computed from them on the internal model.

A :class:`Configuration` is the scratch of one evaluation (its own ``MjData``), as mink's
``Configuration`` or Pinocchio's ``Data``: an algorithm owns one, moves it with
:meth:`Configuration.update`, and task variables only read it. ``update(q)`` runs forward
kinematics at the 14 robot joints q with the belief's object poses; the held object follows
the palm, p_o = p_palm + R_palm p_rel, R_o = R_palm R_rel (its grasp,
:class:`~pbi.belief.belief.Grasp`). A configuration reads the belief again at the next update
after the belief changed (its ``revision``).

What it gives, at its q:

- frames: site and body positions and rotations, objects' poses;
- Jacobians (3, 14): of a point fixed to a body, of a site, and a body's rotation Jacobian
  J_w (omega = J_w qdot), all J_mj E (:class:`~pbi.belief.kinematic_model.KinematicModel`);
  the held object moves with the palm, so its points' Jacobians are the palm's;
- shortest distances of collision pairs (:meth:`Configuration.proximities`:
  ``mj_geomDistance`` for the pairs whose lower bound is inside the margin, with witness points
  and dd/dq, see :mod:`pbi.belief.distances`);
- the tactile reading measured there, if the caller had one (TAC's phi).

Rotation Jacobians and proximity queries are kept until the next update (they are this
configuration's data: UP1 and UP2 of one frame share a rotation Jacobian, and a controller's
clearance is the proximities its collision task computed).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
from numba import njit

from pbi.belief.belief import Belief, Grasp, ObjectShape
from pbi.belief.distances import CollisionPairs, Proximity
from pbi.belief.kinematic_model import KinematicModel
from pbi.errors import InputError
from pbi.robot.description import DOF, HOME_Q

#: the frame name of an object (``"object:ID"``) in :meth:`Configuration.frame_rotation`
OBJECT_FRAME = "object:"


class Configuration:
    """Forward kinematics, Jacobians and distances at one q (see the module docstring)."""

    def __init__(self, model: KinematicModel, belief: Belief, q: np.ndarray | None = None,
                 tactile_scalars: np.ndarray | None = None) -> None:
        if [o.id for o in model.objects] != [o.id for o in belief.objects]:
            raise InputError("belief", "the belief's objects must be the kinematic model's "
                             f"({[o.id for o in model.objects]}), got "
                             f"{[o.id for o in belief.objects]}")
        self.model = model
        self.belief = belief
        self.data = mujoco.MjData(model.mj_model)
        self._jacp = np.zeros((3, model.mj_model.nv))
        self._revision = -1
        #: the held object's (body, geom, position and rotation in the palm), or None
        self._carried: tuple[int, int, np.ndarray, np.ndarray] | None = None
        self._rotation_jacobians: dict[int, np.ndarray] = {}
        self._proximities: dict[tuple, tuple] = {}
        self.q = np.array(HOME_Q, float)
        self.tactile_scalars: np.ndarray | None = None
        self.update(HOME_Q if q is None else q, tactile_scalars)

    @property
    def objects(self) -> tuple[ObjectShape, ...]:
        """The believed objects' shapes."""
        return self.belief.objects

    # ------------------------------------------------------------------ state
    def update(self, q: np.ndarray, tactile_scalars: np.ndarray | None = None) -> None:
        """Forward kinematics at robot joints q (14,); ``tactile_scalars`` (6,): the tactile
        reading measured at q, if any."""
        q = np.asarray(q, float)
        self.q = q.copy()
        if self.belief.revision != self._revision:
            self._read_belief()
        m, d, km = self.model.mj_model, self.data, self.model
        d.qpos[km.qpos_address] = q[km.qpos_joint]
        mujoco.mj_kinematics(m, d)
        if self._carried is not None:
            self._carry()
        mujoco.mj_comPos(m, d)
        self.tactile_scalars = (None if tactile_scalars is None
                                else np.array(tactile_scalars, float))
        self._rotation_jacobians = {}
        self._proximities = {}

    def _read_belief(self) -> None:
        """The belief's object poses into the mocap bodies, and its grasp."""
        d, km = self.data, self.model
        for o in self.belief.objects:
            pos, quat = self.belief.object_pose(o.id)
            mid = km.object_mocap(o.id)
            d.mocap_pos[mid] = pos
            d.mocap_quat[mid] = quat
        grasp = self.belief.grasp
        self._carried = None if grasp is None else (
            km.object_body(grasp.object_id), km.object_geom(grasp.object_id),
            grasp.position_in_palm, grasp.rotation_in_palm)
        self._revision = self.belief.revision

    def _carry(self) -> None:
        """The held object's world frames from the palm's: those forward kinematics would give
        its body and geom (the geom sits at the body's origin; the body's inertial frame and
        mocap pose, which no query reads, are left); called only while an object is held."""
        assert self._carried is not None
        b, g, rel_p, rel_m = self._carried
        d = self.data
        _carry_frames(d.xpos, d.xmat, d.geom_xpos, d.geom_xmat, self.model.palm_body, b, g,
                      rel_p, rel_m)

    # ------------------------------------------------------------------ frames
    def site_position(self, name: str) -> np.ndarray:
        return self.data.site_xpos[self.model.site_id(name)].copy()

    def site_rotation(self, name: str) -> np.ndarray:
        return self.data.site_xmat[self.model.site_id(name)].reshape(3, 3).copy()

    def body_position(self, body: int) -> np.ndarray:
        return self.data.xpos[body].copy()

    def body_rotation(self, body: int) -> np.ndarray:
        return self.data.xmat[body].reshape(3, 3).copy()

    def object_position(self, object_id: str) -> np.ndarray:
        """(3,) world position of a believed object's centre (a view: copy it to keep it)."""
        return self.data.xpos[self.model.object_body(object_id)]

    def object_pose(self, object_id: str) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), rotation (3, 3)) of a believed object, world frame."""
        b = self.model.object_body(object_id)
        return self.data.xpos[b].copy(), self.data.xmat[b].reshape(3, 3).copy()

    def held_object_placement(self) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), quaternion (4,)) of the held object where the hand holds it: the
        pose to release it at."""
        if self._carried is None:
            raise InputError("release", "the hand holds nothing")
        b = self._carried[0]
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, self.data.xmat[b])
        return self.data.xpos[b].copy(), quat

    def grasp(self, object_id: str) -> Grasp:
        """The grasp that holds ``object_id`` where it is at this configuration."""
        pos, mat = self.object_pose(object_id)
        palm = self.model.palm_body
        pp = self.data.xpos[palm]
        pm = self.data.xmat[palm].reshape(3, 3)
        return Grasp(object_id, pm.T @ (pos - pp), pm.T @ mat)

    def frame_rotation(self, frame: str) -> np.ndarray:
        """(3, 3) world rotation of a site, or of an object (``"object:ID"``)."""
        if frame.startswith(OBJECT_FRAME):
            return self.object_pose(frame[len(OBJECT_FRAME):])[1]
        return self.site_rotation(frame)

    def frame_body(self, frame: str) -> int:
        """The body whose motion moves a frame (0, the world, for an object not held)."""
        if frame.startswith(OBJECT_FRAME):
            oid = frame[len(OBJECT_FRAME):]
            self.model.object_geom(oid)
            return self.model.palm_body if self.belief.held_object == oid else 0
        return int(self.model.mj_model.site_bodyid[self.model.site_id(frame)])

    # ------------------------------------------------------------------ Jacobians
    def point_jacobian(self, body: int, point: np.ndarray) -> np.ndarray:
        """(3, 14) Jacobian of a world point fixed to ``body``."""
        mujoco.mj_jac(self.model.mj_model, self.data, self._jacp, None, point, body)
        return self._jacp @ self.model.E

    def site_jacobian(self, name: str) -> np.ndarray:
        """(3, 14) position Jacobian of a site."""
        mujoco.mj_jacSite(self.model.mj_model, self.data, self._jacp, None,
                          self.model.site_id(name))
        return self._jacp @ self.model.E

    def rotation_jacobian(self, body: int) -> np.ndarray:
        """(3, 14) angular-velocity Jacobian of a body (0 for the world); read-only."""
        if body == 0:
            return np.zeros((3, DOF))
        Jw = self._rotation_jacobians.get(body)
        if Jw is None:
            jr = np.zeros((3, self.model.mj_model.nv))
            mujoco.mj_jacBody(self.model.mj_model, self.data, None, jr, body)
            Jw = self._rotation_jacobians[body] = jr @ self.model.E
        return Jw

    def frame_rotation_jacobian(self, frame: str) -> np.ndarray:
        """(3, 14) the rotation Jacobian of the body that moves ``frame``; read-only."""
        return self.rotation_jacobian(self.frame_body(frame))

    def _moving_body(self, g: int) -> int:
        """The body whose motion moves geom g (a held object moves with the palm)."""
        if self._carried is not None and g == self._carried[1]:
            return self.model.palm_body
        return int(self.model.mj_model.geom_bodyid[g])

    # ------------------------------------------------------------------ distances
    def geom_poses(self) -> tuple[np.ndarray, np.ndarray]:
        """Copies of the geoms' world positions (ngeom, 3) and rotations (ngeom, 9)."""
        return self.data.geom_xpos.copy(), self.data.geom_xmat.copy()

    def geom_poses_many(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The geoms' world positions (S, ngeom, 3) and rotations (S, ngeom, 9) at each of the
        robot joints qs (S, 14), as :meth:`update` then :meth:`geom_poses` would give them one
        by one (forward kinematics only); the configuration is left at qs[-1]."""
        qs = np.asarray(qs, float)
        if self.belief.revision != self._revision:
            self._read_belief()
        m, d, km = self.model.mj_model, self.data, self.model
        xpos = np.empty((len(qs), m.ngeom, 3))
        xmat = np.empty((len(qs), m.ngeom, 9))
        address = km.qpos_address
        for i, qpos in enumerate(qs[:, km.qpos_joint]):
            d.qpos[address] = qpos
            mujoco.mj_kinematics(m, d)
            if self._carried is not None:
                self._carry()
            xpos[i] = d.geom_xpos
            xmat[i] = d.geom_xmat
        if len(qs):
            self.update(qs[-1])
        return xpos, xmat

    def lower_bounds(self, pairs: CollisionPairs, tighten_below: float = math.inf
                     ) -> np.ndarray:
        """(K,) lower bounds of the pairs' distances (:mod:`pbi.belief.distances`), tightened
        by the shapes' enclosing capsules below ``tighten_below``."""
        return pairs.lower_bounds(self.data.geom_xpos, self.data.geom_xmat, tighten_below)

    def proximities(self, pairs: CollisionPairs, margin_m: float, with_jacobians: bool = True,
                    active: np.ndarray | None = None) -> list[Proximity]:
        """The pairs closer than ``margin_m`` (each distance with its pair's allowance,
        :mod:`pbi.belief.distances`), with witness points and (``with_jacobians``) the
        gradients of their distances; ``active`` (K,) bool: only these of ``pairs`` count.
        The same query again before the next update returns the same list."""
        key = (id(pairs), float(margin_m), bool(with_jacobians),
               0 if active is None else id(active))
        kept = self._proximities.get(key)
        if kept is not None and kept[0] is pairs and kept[1] is active:
            return kept[2]
        out = self._query(pairs, margin_m, with_jacobians, active)
        self._proximities[key] = (pairs, active, out)
        return out

    def _query(self, pairs: CollisionPairs, margin_m: float, with_jacobians: bool,
               active: np.ndarray | None) -> list[Proximity]:
        km = self.model
        m, d = km.mj_model, self.data
        idx = pairs.index
        if len(idx) == 0:
            return []
        near = self.lower_bounds(pairs, margin_m) < margin_m
        if active is not None:
            near &= active
        out: list[Proximity] = []
        fromto = np.zeros(6)
        distance = mujoco.mj_geomDistance
        for k in np.flatnonzero(near).tolist():
            g1, g2 = int(idx[k, 0]), int(idx[k, 1])
            dist = distance(m, d, g1, g2, margin_m, fromto) + pairs.allowance_of(k)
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
                    for body, point, sign in ((self._moving_body(g2), p2, 1.0),
                                              (self._moving_body(g1), p1, -1.0)):
                        if body == 0 or m.body_mocapid[body] >= 0:
                            continue  # the world and free-standing objects do not move
                        mujoco.mj_jac(m, d, self._jacp, None, point, body)
                        g += sign * (n @ self._jacp)
                    J = g @ km.E
            out.append(Proximity(float(dist), p1, p2, J, (g1, g2),
                                 (km.geom_name(g1), km.geom_name(g2))))
        return out

    def min_distance(self, pairs: CollisionPairs, horizon_m: float = 1.0) -> float:
        """Smallest distance over ``pairs`` (capped at ``horizon_m``; each with its pair's
        allowance): :meth:`closest`'s distance."""
        return self.closest(pairs, horizon_m)[0]

    def closest(self, pairs: CollisionPairs, horizon_m: float = 1.0) -> tuple[float, int | None]:
        """The smallest distance over ``pairs`` (capped at ``horizon_m``; each with its pair's
        allowance) and the position in ``pairs`` of the pair it is for (None when no pair is
        within ``horizon_m``).

        Branch and bound on the pairs' lower bounds: exact distances in the order of the
        bounds, until the next bound is no smaller than the best distance so far. A bound is
        below the distance of separated shapes, and penetrating shapes have a negative bound,
        so every pair with a negative bound is computed: the result is the exhaustive
        minimum, from a few exact queries instead of every pair within the horizon."""
        if len(pairs) == 0:
            return horizon_m, None
        bounds = self.lower_bounds(pairs, horizon_m)
        order = np.argsort(bounds)
        m, d, idx = self.model.mj_model, self.data, pairs.index
        fromto = np.zeros(6)
        best, which = horizon_m, None
        for k in order.tolist():
            if bounds[k] >= max(best, 0.0):
                break
            dist = mujoco.mj_geomDistance(m, d, int(idx[k, 0]), int(idx[k, 1]), horizon_m,
                                          fromto) + pairs.allowance_of(k)
            if dist < best:
                best, which = dist, k
        return float(best), which


@njit(cache=True)
def _carry_frames(xpos: np.ndarray, xmat: np.ndarray, geom_xpos: np.ndarray,
                  geom_xmat: np.ndarray, palm: int, body: int, geom: int, rel_p: np.ndarray,
                  rel_m: np.ndarray) -> None:
    """The held object's body and geom frames from the palm's: p = p_palm + R_palm p_rel,
    R = R_palm R_rel (rotations row-major, as MuJoCo stores them); compiled, as every
    forward kinematics of a configuration holding an object runs it."""
    for i in range(3):
        s = xpos[palm, i]
        for k in range(3):
            s += xmat[palm, 3 * i + k] * rel_p[k]
        xpos[body, i] = s
        geom_xpos[geom, i] = s
        for j in range(3):
            s = 0.0
            for k in range(3):
                s += xmat[palm, 3 * i + k] * rel_m[k, j]
            xmat[body, 3 * i + j] = s
            geom_xmat[geom, 3 * i + j] = s
