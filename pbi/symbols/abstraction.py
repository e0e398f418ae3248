"""From geometry to symbols: object poses + tactile + the internal model -> relational state.

Rules (docs/perception.md, "Relational state"; every threshold is a field of
:class:`AbstractionParameters`):

- ``table(t)`` for the table ``t``; ``block(x)`` for every object; ``size(x)`` (1 small,
  2 big) and ``colour(x)`` (1 red, 2 green) from the object's identity.
- ``upright(x)`` when the tilt of x's axis from the vertical, acos|a_z|, is below
  ``upright_tilt_rad`` (0.05 rad).
- Extents along z of a cylinder with centre z_c, half height h/2, radius r and tilt theta:
  bottom = z_c - (h/2 cos theta + r sin theta), top = z_c + (h/2 cos theta + r sin theta).
- ``on(a,b)`` when |xy_a - xy_b| < ``on_xy_factor`` (r_a + r_b) (0.9) and a rests on b:
  |bottom_a - top_b| <= ``on_gap_m``, i.e. a is higher than b by about b's height (centre to
  centre (h_a + h_b)/2). Of several such b the one with the smallest gap is taken.
  ``on(a,t)`` when a is on no object and |bottom_a - table_z_m| <= ``on_gap_m``.
- ``inhand(x)`` when at least ``inhand_min_segments`` tactile arrays report a scalar above
  ``inhand_pressure`` and x is the object nearest to the fingertips (mean of the internal
  model's ``f1_tip``, ``f2_tip``, ``f3_tip`` sites; distance from that point to x's axis
  segment, less r_x) within ``inhand_distance_m``. A held object is on nothing.

The output is the relational-state JSON of formats.md: ``objects`` (the table first), ``facts``
sorted, ``values`` sorted by key. Derived symbols (clear, inhandNil, above, height) are never
written; readers compute them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from pbi.robot.description import TABLE
from pbi.robot.objects import axis_tilt

FINGERTIP_SITES = ("f1_tip", "f2_tip", "f3_tip")


@dataclass(frozen=True)
class AbstractionParameters:
    upright_tilt_rad: float = 0.05
    on_xy_factor: float = 0.9
    on_gap_m: float = 0.02
    table_z_m: float = 0.0
    inhand_pressure: float = 0.05
    inhand_min_segments: int = 2
    inhand_distance_m: float = 0.05


@dataclass(frozen=True)
class ObjectBelief:
    """What the abstraction needs of one object: identity, geometry and believed pose.

    ``position`` (3,) the cylinder's centre (world, m); ``axis`` (3,) its unit axis.
    """

    id: str
    position: np.ndarray
    axis: np.ndarray
    radius_m: float
    height_m: float
    size_id: int
    colour_id: int

    @property
    def tilt_rad(self) -> float:
        return axis_tilt(self.axis)

    def half_extent_z(self) -> float:
        th = self.tilt_rad
        return self.height_m / 2 * math.cos(th) + self.radius_m * math.sin(th)


@dataclass(frozen=True)
class RelationalState:
    """A ground relational state: ``objects`` (table first), ``facts`` (sorted strings),
    ``values`` ((term, int) pairs sorted by term)."""

    objects: tuple[str, ...]
    facts: tuple[str, ...]
    values: tuple[tuple[str, int], ...]

    def to_json(self) -> dict:
        return {"objects": list(self.objects), "facts": list(self.facts),
                "values": dict(self.values)}


def _distance_to_axis(point: np.ndarray, o: ObjectBelief) -> float:
    a = np.asarray(o.axis, float) / np.linalg.norm(o.axis)
    d = point - o.position
    s = float(np.clip(d @ a, -o.height_m / 2, o.height_m / 2))
    return float(np.linalg.norm(d - s * a))


def held_object(objects: Sequence[ObjectBelief], tactile_scalars: np.ndarray | None,
                fingertips: np.ndarray | None,
                params: AbstractionParameters | None = None) -> str | None:
    """The id of the object in hand, or None (see the module docstring for the rule)."""
    p = params or AbstractionParameters()
    if tactile_scalars is None or fingertips is None or not objects:
        return None
    pressed = int(np.sum(np.asarray(tactile_scalars, float) > p.inhand_pressure))
    if pressed < p.inhand_min_segments:
        return None
    centre = np.asarray(fingertips, float).reshape(-1, 3).mean(0)
    dist = [max(_distance_to_axis(centre, o) - o.radius_m, 0.0) for o in objects]
    k = int(np.argmin(dist))
    return objects[k].id if dist[k] <= p.inhand_distance_m else None


def abstract(objects: Sequence[ObjectBelief], tactile_scalars: np.ndarray | None = None,
             fingertips: np.ndarray | None = None,
             params: AbstractionParameters | None = None) -> RelationalState:
    """The relational state of ``objects`` given the tactile scalars (6,) and the fingertip
    positions (3, 3) of the internal model (both optional: no contact information)."""
    p = params or AbstractionParameters()
    ids = [o.id for o in objects]
    if len(set(ids)) != len(ids) or TABLE in ids:
        raise ValueError(f"object ids must be distinct and not '{TABLE}': {ids}")
    held = held_object(objects, tactile_scalars, fingertips, p)
    facts = {f"table({TABLE})"}
    values: dict[str, int] = {}
    for o in objects:
        facts.add(f"block({o.id})")
        values[f"size({o.id})"] = int(o.size_id)
        values[f"colour({o.id})"] = int(o.colour_id)
        if o.tilt_rad < p.upright_tilt_rad:
            facts.add(f"upright({o.id})")
    if held is not None:
        facts.add(f"inhand({held})")
    for a in objects:
        if a.id == held:
            continue
        bottom = float(a.position[2]) - a.half_extent_z()
        best, best_gap = None, math.inf
        for b in objects:
            if b.id == a.id:
                continue
            dxy = float(np.linalg.norm(np.asarray(a.position[:2]) - np.asarray(b.position[:2])))
            if dxy >= p.on_xy_factor * (a.radius_m + b.radius_m):
                continue
            gap = abs(bottom - (float(b.position[2]) + b.half_extent_z()))
            if gap <= p.on_gap_m and gap < best_gap:
                best, best_gap = b.id, gap
        if best is not None:
            facts.add(f"on({a.id},{best})")
        elif abs(bottom - p.table_z_m) <= p.on_gap_m:
            facts.add(f"on({a.id},{TABLE})")
    return RelationalState((TABLE, *ids), tuple(sorted(facts)), tuple(sorted(values.items())))


def relational_state(objects: Sequence[ObjectBelief], tactile_scalars: np.ndarray | None = None,
                     fingertips: np.ndarray | None = None,
                     params: AbstractionParameters | None = None) -> dict:
    """:func:`abstract` as the formats.md relational-state JSON object."""
    return abstract(objects, tactile_scalars, fingertips, params).to_json()


class SitePositions(Protocol):
    """What gives the world positions of the robot's sites (such as the internal model's
    :class:`~pbi.belief.configuration.Configuration` at the measured joints)."""

    def site_position(self, name: str) -> np.ndarray: ...


class ModelledObject(Protocol):
    """An object the internal model holds: its id."""

    @property
    def id(self) -> str: ...


class ObjectPoses(Protocol):
    """What gives the world poses of the objects the internal model holds (such as its
    :class:`~pbi.belief.configuration.Configuration` at the measured joints, where the held
    object follows the hand)."""

    @property
    def objects(self) -> Sequence[ModelledObject]: ...

    def object_pose(self, object_id: str) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), rotation (3, 3)), world frame."""
        ...


def fingertip_positions(configuration: SitePositions) -> np.ndarray:
    """(3, 3) world positions of the three fingertip sites at a configuration of the internal
    model (the measured joints)."""
    return np.stack([configuration.site_position(s) for s in FINGERTIP_SITES])


class DescribedObject(Protocol):
    """A known object's description (such as :class:`pbi.robot.objects.ObjectSpec`)."""

    @property
    def id(self) -> str: ...

    @property
    def radius_m(self) -> float: ...

    @property
    def height_m(self) -> float: ...

    @property
    def size_id(self) -> int: ...

    @property
    def colour_id(self) -> int: ...


class PoseEstimate(Protocol):
    """A perceived object's pose (such as perception's object estimates): its id, centre (3,)
    and axis (3,), world frame."""

    @property
    def id(self) -> str: ...

    @property
    def position(self) -> np.ndarray: ...

    @property
    def axis(self) -> np.ndarray: ...


def beliefs(specs: Iterable[DescribedObject], estimates: Iterable[PoseEstimate],
            internal_model: ObjectPoses | None = None) -> list[ObjectBelief]:
    """Object beliefs for ``specs`` (ObjectSpec-like: id, radius_m, height_m, size_id,
    colour_id) from perception ``estimates`` (with id, position, axis); an object without an
    estimate takes its pose from ``internal_model`` when that model holds one (e.g. an object
    hidden in the hand), and is left out otherwise: nothing is invented."""
    by_id = {e.id: e for e in estimates}
    modelled = {o.id for o in internal_model.objects} if internal_model is not None else set()
    out = []
    for s in specs:
        e = by_id.get(s.id)
        if e is not None:
            pos, axis = np.asarray(e.position, float), np.asarray(e.axis, float)
        elif internal_model is not None and s.id in modelled:
            pos, mat = internal_model.object_pose(s.id)
            if pos[2] < -1.0:  # never placed
                continue
            axis = mat[:, 2]
        else:
            continue
        out.append(ObjectBelief(s.id, pos, axis, s.radius_m, s.height_m, s.size_id,
                                s.colour_id))
    return out
