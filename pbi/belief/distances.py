"""Collision pairs and what a shortest-distance query returns.

:class:`CollisionPairs` is a set of K geom pairs with what a cheap lower bound of their
distances needs of the model, computed once. The bound is the bounding spheres' gap,

    d_j >= |c_a - c_b| - r_a - r_b,

tightened where the second geom is a box (the table, the finger segments) to the distance from
the first geom's bounding sphere to the box: with e = max(|R_b^T (c_a - c_b)| - h_b, 0)
(h_b the box's half sizes), d_j >= |e| - r_a. In one configuration, below a query's margin,
it is tightened again by the shapes' enclosing capsules: a cylinder or capsule of radius r and
half length h lies within r of its axis segment, a box within the diagonal of its two shorter
half sizes of the segment along its longest one, so d_j >= dist(segment_a, segment_b) - r_a -
r_b; for the elongated finger segments and links this is far tighter than their spheres.

Bounds are for separated shapes: a negative value does not bound a penetration depth, but
penetrating shapes always have a negative bound.

A pair may carry an *allowance* a_j >= 0: its distance counts as d_j + a_j in every query on
those pairs, so it may come a_j nearer than a margin. A plan's check gives it to the fingers
against the fixed, calibrated geometry (the table, the robot's own base column;
:data:`~pbi.belief.kinematic_model.FIXED_GEOMETRY_ALLOWANCE_M`).
A bound b_j >= 0 becomes b_j + a_j; a negative one stays as it is, so that penetrating shapes
keep a negative bound. They are compiled loops, in one configuration
(:meth:`CollisionPairs.lower_bounds`: the controller screens every pair at every step) and in
many stored ones at once (:meth:`CollisionPairs.lower_bounds_many`: AICO screens its slices),
where the numpy expressions' dispatch cost more than the arithmetic: a query computes exact
distances only for the pairs whose bound is inside its margin.

A :class:`Proximity` is a pair closer than a query's margin: its distance d (negative when
penetrating), witness points p1, p2 and the gradient of d with respect to the 14 joints,
dd/dq = n^T (J(p2) - J(p1)), n the unit vector from p1 to p2 (flipped when d < 0).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from numba import njit

_BOX = int(mujoco.mjtGeom.mjGEOM_BOX)
_CYLINDER = int(mujoco.mjtGeom.mjGEOM_CYLINDER)
_CAPSULE = int(mujoco.mjtGeom.mjGEOM_CAPSULE)
_SPHERE = int(mujoco.mjtGeom.mjGEOM_SPHERE)


@dataclass(frozen=True)
class Proximity:
    """A collision pair closer than the queried margin.

    ``d`` distance (m, negative when penetrating); ``p1``, ``p2`` (3,) witness points on the two
    shapes; ``J`` (14,) the gradient of d with respect to q; ``geoms`` the two geom ids and
    ``names`` their names.
    """

    d: float
    p1: np.ndarray
    p2: np.ndarray
    J: np.ndarray
    geoms: tuple[int, int]
    names: tuple[str, str]


@dataclass(frozen=True, eq=False)
class CollisionPairs:
    """K geom pairs ``index`` (K, 2) and the model's data their distance bounds read.

    ``first``, ``second`` (K,) the geoms; ``radius_sum`` (K,) their bounding radii summed;
    ``box`` (B,) the pairs whose second geom is a box, with that box's geom ``box_geom`` (B,),
    half sizes ``box_size`` (B, 3) and the first geom's bounding radius ``box_first_radius``
    (B,); ``capsule_axis``, ``capsule_half``, ``capsule_radius`` (K, 2) each geom's enclosing
    capsule (its local axis, half length and radius); ``allowance`` (K,) what each pair's
    distance counts above its geometric value (module docstring), or None when every pair's is
    0. Build them with :meth:`~pbi.belief.kinematic_model.KinematicModel.pairs`.
    """

    index: np.ndarray
    first: np.ndarray
    second: np.ndarray
    radius_sum: np.ndarray
    box: np.ndarray
    box_geom: np.ndarray
    box_size: np.ndarray
    box_first_radius: np.ndarray
    capsule_axis: np.ndarray
    capsule_half: np.ndarray
    capsule_radius: np.ndarray
    allowance: np.ndarray | None = None

    @classmethod
    def of(cls, m: mujoco.MjModel, pairs: Sequence[tuple[int, int]] | np.ndarray,
           allowance: Sequence[float] | np.ndarray | None = None) -> CollisionPairs:
        idx = np.array(pairs, dtype=int).reshape(-1, 2)
        idx.setflags(write=False)
        first, second = idx[:, 0].copy(), idx[:, 1].copy()
        rb = m.geom_rbound
        box = np.flatnonzero(m.geom_type[second] == _BOX)
        axis, half, radius = _enclosing_capsules(m)
        extra = None
        if allowance is not None:
            extra = np.asarray(allowance, float).reshape(-1)
            if extra.shape != (len(idx),) or np.any(extra < 0):
                raise ValueError(f"allowance: expected {len(idx)} values >= 0, got "
                                 f"{np.shape(allowance)}")
            extra = extra if np.any(extra > 0) else None
        return cls(idx, first, second, rb[first] + rb[second], box, second[box],
                   m.geom_size[second[box]], rb[first[box]], axis[idx], half[idx], radius[idx],
                   extra)

    def allowance_of(self, k: int) -> float:
        """Pair k's allowance, m."""
        return 0.0 if self.allowance is None else float(self.allowance[k])

    def _allow(self, bounds: np.ndarray) -> np.ndarray:
        if self.allowance is not None:
            bounds += np.where(bounds >= 0.0, self.allowance, 0.0)
        return bounds

    def __len__(self) -> int:
        return len(self.index)

    def __iter__(self) -> Iterator[tuple[int, int]]:
        return ((int(a), int(b)) for a, b in self.index)

    def lower_bounds(self, geom_xpos: np.ndarray, geom_xmat: np.ndarray,
                     tighten_below: float = math.inf) -> np.ndarray:
        """(K,) lower bounds of the pairs' distances in one configuration: ``geom_xpos``
        (ngeom, 3) and ``geom_xmat`` (ngeom, 9), MuJoCo's data arrays. The enclosing capsules
        tighten the bounds below ``tighten_below`` (a query's margin: a looser bound above it
        changes nothing the query does)."""
        out = np.empty(len(self.index))
        _lower_bounds(geom_xpos, geom_xmat, self.first, self.second, self.radius_sum,
                      self.box, self.box_geom, self.box_size, self.box_first_radius,
                      self.capsule_axis, self.capsule_half, self.capsule_radius,
                      tighten_below, out)
        return self._allow(out)

    def lower_bounds_many(self, geom_xpos: np.ndarray, geom_xmat: np.ndarray,
                          tighten_below: float = math.inf) -> np.ndarray:
        """(S, K) :meth:`lower_bounds` in S stored configurations at once: ``geom_xpos``
        (S, ngeom, 3) and ``geom_xmat`` (S, ngeom, 9)."""
        xpos = np.ascontiguousarray(geom_xpos, float)
        xmat = np.ascontiguousarray(geom_xmat, float)
        out = np.empty((len(xpos), len(self.index)))
        _lower_bounds_many(xpos, xmat, self.first, self.second, self.radius_sum, self.box,
                           self.box_geom, self.box_size, self.box_first_radius,
                           self.capsule_axis, self.capsule_half, self.capsule_radius,
                           tighten_below, out)
        return self._allow(out)


def _enclosing_capsules(m: mujoco.MjModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ngeom,) each geom's enclosing capsule: local axis (0, 1, 2), half length, radius.
    Cylinders and capsules their own axis; boxes their longest axis, with the diagonal of the
    other two half sizes; spheres and other shapes their bounding sphere (half length 0)."""
    axis = np.full(m.ngeom, 2, dtype=np.int64)
    half = np.zeros(m.ngeom)
    radius = np.array(m.geom_rbound, float)
    for g in range(m.ngeom):
        kind, size = int(m.geom_type[g]), m.geom_size[g]
        if kind in (_CYLINDER, _CAPSULE):
            half[g], radius[g] = size[1], size[0]
        elif kind == _BOX:
            k = int(np.argmax(size))
            others = [size[i] for i in range(3) if i != k]
            axis[g], half[g], radius[g] = k, size[k], math.hypot(*others)
        elif kind == _SPHERE:
            radius[g] = size[0]
    return axis, half, radius


@njit(cache=True)
def _capsule_gap(xpos: np.ndarray, xmat: np.ndarray, ga: int, gb: int, axis_a: int,
                 axis_b: int, half_a: float, half_b: float) -> float:
    """Distance between the axis segments of geoms ga and gb (centre +- half length along
    local axis ``axis_*``): the closest points by clamping (Ericson, Real-Time Collision
    Detection, 5.1.9), written out by coordinate."""
    da0 = 2.0 * half_a * xmat[ga, axis_a]
    da1 = 2.0 * half_a * xmat[ga, 3 + axis_a]
    da2 = 2.0 * half_a * xmat[ga, 6 + axis_a]
    db0 = 2.0 * half_b * xmat[gb, axis_b]
    db1 = 2.0 * half_b * xmat[gb, 3 + axis_b]
    db2 = 2.0 * half_b * xmat[gb, 6 + axis_b]
    # r = a's start - b's start (each segment from centre - d / 2)
    r0 = (xpos[ga, 0] - 0.5 * da0) - (xpos[gb, 0] - 0.5 * db0)
    r1 = (xpos[ga, 1] - 0.5 * da1) - (xpos[gb, 1] - 0.5 * db1)
    r2 = (xpos[ga, 2] - 0.5 * da2) - (xpos[gb, 2] - 0.5 * db2)
    a = da0 * da0 + da1 * da1 + da2 * da2
    e = db0 * db0 + db1 * db1 + db2 * db2
    f = db0 * r0 + db1 * r1 + db2 * r2
    eps = 1e-18
    if a <= eps and e <= eps:
        s = t = 0.0
    elif a <= eps:
        s, t = 0.0, min(max(f / e, 0.0), 1.0)
    else:
        c = da0 * r0 + da1 * r1 + da2 * r2
        if e <= eps:
            s, t = min(max(-c / a, 0.0), 1.0), 0.0
        else:
            b = da0 * db0 + da1 * db1 + da2 * db2
            denom = a * e - b * b
            s = min(max((b * f - c * e) / denom, 0.0), 1.0) if denom > eps else 0.0
            t = (b * s + f) / e
            if t < 0.0:
                s, t = min(max(-c / a, 0.0), 1.0), 0.0
            elif t > 1.0:
                s, t = min(max((b - c) / a, 0.0), 1.0), 1.0
    v0 = r0 + s * da0 - t * db0
    v1 = r1 + s * da1 - t * db1
    v2 = r2 + s * da2 - t * db2
    return math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)


@njit(cache=True)
def _lower_bounds(xpos: np.ndarray, xmat: np.ndarray, first: np.ndarray, second: np.ndarray,
                  radius_sum: np.ndarray, box: np.ndarray, box_geom: np.ndarray,
                  box_size: np.ndarray, box_first_radius: np.ndarray, capsule_axis: np.ndarray,
                  capsule_half: np.ndarray, capsule_radius: np.ndarray, tighten_below: float,
                  out: np.ndarray) -> None:
    """:meth:`CollisionPairs.lower_bounds` into ``out`` (K,): the largest of the bounding
    spheres' gap, for the pairs ``box`` the first sphere's distance to the box, and where
    that is below ``tighten_below`` the enclosing capsules' gap."""
    for k in range(first.shape[0]):
        a, b = first[k], second[k]
        d0 = xpos[a, 0] - xpos[b, 0]
        d1 = xpos[a, 1] - xpos[b, 1]
        d2 = xpos[a, 2] - xpos[b, 2]
        out[k] = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2) - radius_sum[k]
    for j in range(box.shape[0]):
        k, g = box[j], box_geom[j]
        a = first[k]
        d0 = xpos[a, 0] - xpos[g, 0]
        d1 = xpos[a, 1] - xpos[g, 1]
        d2 = xpos[a, 2] - xpos[g, 2]
        total = 0.0
        for i in range(3):  # the i-th coordinate in the box's frame: (R^T d)_i, R row-major
            e = abs(xmat[g, i] * d0 + xmat[g, 3 + i] * d1 + xmat[g, 6 + i] * d2) - box_size[j, i]
            if e > 0.0:
                total += e * e
        to_box = math.sqrt(total) - box_first_radius[j]
        if to_box > out[k]:
            out[k] = to_box
    for k in range(first.shape[0]):
        if out[k] < tighten_below:
            capsules = (_capsule_gap(xpos, xmat, first[k], second[k], capsule_axis[k, 0],
                                     capsule_axis[k, 1], capsule_half[k, 0], capsule_half[k, 1])
                        - capsule_radius[k, 0] - capsule_radius[k, 1])
            if capsules > out[k]:
                out[k] = capsules


@njit(cache=True)
def _lower_bounds_many(xpos: np.ndarray, xmat: np.ndarray, first: np.ndarray,
                       second: np.ndarray, radius_sum: np.ndarray, box: np.ndarray,
                       box_geom: np.ndarray, box_size: np.ndarray, box_first_radius: np.ndarray,
                       capsule_axis: np.ndarray, capsule_half: np.ndarray,
                       capsule_radius: np.ndarray, tighten_below: float, out: np.ndarray
                       ) -> None:
    """:func:`_lower_bounds` in each of S configurations (``xpos`` (S, ngeom, 3), ``xmat``
    (S, ngeom, 9)) into ``out`` (S, K)."""
    for i in range(xpos.shape[0]):
        _lower_bounds(xpos[i], xmat[i], first, second, radius_sum, box, box_geom, box_size,
                      box_first_radius, capsule_axis, capsule_half, capsule_radius,
                      tighten_below, out[i])
