"""Collision pairs and what a shortest-distance query returns.

:class:`CollisionPairs` is a set of K geom pairs with what a cheap lower bound of their
distances needs of the model, computed once. The bound is the bounding spheres' gap,

    d_j >= |c_a - c_b| - r_a - r_b,

tightened where the second geom is a box (the table, the finger segments) to the distance from
the first geom's bounding sphere to the box: with e = max(|R_b^T (c_a - c_b)| - h_b, 0)
(h_b the box's half sizes), d_j >= |e| - r_a. Bounds are for separated shapes: a negative
value does not bound a penetration depth. They are vectorised over the pairs
(:meth:`CollisionPairs.lower_bounds`) and over many stored configurations at once
(:meth:`CollisionPairs.lower_bounds_many`): a query computes exact distances only for the pairs
whose bound is inside its margin. In one configuration the bounds are a compiled loop
(:func:`_lower_bounds`): the controller screens every pair at every step, and the loop costs a
tenth of the numpy expressions' dispatch.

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
    (B,). Build them with :meth:`~pbi.belief.kinematic_model.KinematicModel.pairs`.
    """

    index: np.ndarray
    first: np.ndarray
    second: np.ndarray
    radius_sum: np.ndarray
    box: np.ndarray
    box_geom: np.ndarray
    box_size: np.ndarray
    box_first_radius: np.ndarray

    @classmethod
    def of(cls, m: mujoco.MjModel, pairs: Sequence[tuple[int, int]] | np.ndarray
           ) -> CollisionPairs:
        idx = np.array(pairs, dtype=int).reshape(-1, 2)
        idx.setflags(write=False)
        first, second = idx[:, 0].copy(), idx[:, 1].copy()
        rb = m.geom_rbound
        box = np.flatnonzero(m.geom_type[second] == _BOX)
        return cls(idx, first, second, rb[first] + rb[second], box, second[box],
                   m.geom_size[second[box]], rb[first[box]])

    def __len__(self) -> int:
        return len(self.index)

    def __iter__(self) -> Iterator[tuple[int, int]]:
        return ((int(a), int(b)) for a, b in self.index)

    def lower_bounds(self, geom_xpos: np.ndarray, geom_xmat: np.ndarray) -> np.ndarray:
        """(K,) lower bounds of the pairs' distances in one configuration: ``geom_xpos``
        (ngeom, 3) and ``geom_xmat`` (ngeom, 9), MuJoCo's data arrays."""
        out = np.empty(len(self.index))
        _lower_bounds(geom_xpos, geom_xmat, self.first, self.second, self.radius_sum,
                      self.box, self.box_geom, self.box_size, self.box_first_radius, out)
        return out

    def lower_bounds_many(self, geom_xpos: np.ndarray, geom_xmat: np.ndarray) -> np.ndarray:
        """(S, K) :meth:`lower_bounds` in S stored configurations at once: ``geom_xpos``
        (S, ngeom, 3) and ``geom_xmat`` (S, ngeom, 9)."""
        a, b, box = self.first, self.second, self.box
        # coordinate by coordinate on (S, K) arrays: einsum over the short axes is slower
        d = [geom_xpos[:, a, j] - geom_xpos[:, b, j] for j in range(3)]
        gap = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]) - self.radius_sum
        if len(box):
            R = geom_xmat[:, self.box_geom]  # (S, B, 9), row-major 3 x 3
            db = [dj[:, box] for dj in d]
            size = self.box_size
            total = 0.0
            for i in range(3):  # the i-th coordinate in the box's frame: (R^T d)_i
                e = R[:, :, i] * db[0] + R[:, :, 3 + i] * db[1] + R[:, :, 6 + i] * db[2]
                e = np.maximum(np.abs(e) - size[:, i], 0.0)
                total = total + e * e
            gap[:, box] = np.maximum(gap[:, box], np.sqrt(total) - self.box_first_radius)
        return gap


@njit(cache=True)
def _lower_bounds(xpos: np.ndarray, xmat: np.ndarray, first: np.ndarray, second: np.ndarray,
                  radius_sum: np.ndarray, box: np.ndarray, box_geom: np.ndarray,
                  box_size: np.ndarray, box_first_radius: np.ndarray, out: np.ndarray) -> None:
    """:meth:`CollisionPairs.lower_bounds` into ``out`` (K,): the bounding spheres' gap, and
    for the pairs ``box`` the larger of it and the first sphere's distance to the box."""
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
