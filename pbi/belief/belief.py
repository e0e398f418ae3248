"""What the robot believes about the objects: their shapes, their poses, the one in its hand.

A :class:`Belief` is data, no kinematics. Each believed object is an upright-or-not cylinder
(:class:`ObjectShape`) with a pose, a position (3,) and a unit quaternion (w, x, y, z), as
perception last reported it. The held object has a :class:`Grasp` instead: its pose in the
palm's frame, p_o = p_palm + R_palm p_rel and R_o = R_palm R_rel, so that it moves rigidly with
the hand. Its world pose therefore depends on the joints, and a
:class:`~pbi.belief.configuration.Configuration` computes it.

``revision`` counts the changes (poses, grasps, releases), so that a configuration knows when
to read the belief again.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from pbi.errors import InputError

MAX_OBJECTS = 12
#: where an object that was never placed is believed to be: below the floor, out of reach
UNPLACED_POSITION = (0.0, 0.0, -5.0)


@dataclass(frozen=True)
class ObjectShape:
    """A cylinder the robot believes is there: id, radius and height (m)."""

    id: str
    radius_m: float
    height_m: float


@dataclass(frozen=True)
class Grasp:
    """An object held in the hand: its centre ``position_in_palm`` (3,) and its rotation
    ``rotation_in_palm`` (3, 3) in the palm body's frame."""

    object_id: str
    position_in_palm: np.ndarray
    rotation_in_palm: np.ndarray


class Belief:
    """The believed objects, their poses and the grasp of the held one (see the module
    docstring)."""

    def __init__(self, objects: Sequence[ObjectShape] = ()) -> None:
        if len(objects) > MAX_OBJECTS:
            raise InputError("objects", f"at most {MAX_OBJECTS} objects, got {len(objects)}")
        ids = [o.id for o in objects]
        if len(set(ids)) != len(ids):
            raise InputError("objects", f"object ids must be unique, got {ids}")
        self.objects: tuple[ObjectShape, ...] = tuple(objects)
        self._shapes = {o.id: o for o in self.objects}
        self._poses = {o.id: (np.array(UNPLACED_POSITION), np.array([1.0, 0.0, 0.0, 0.0]))
                       for o in self.objects}
        self._grasp: Grasp | None = None
        self.revision = 0

    def shape(self, object_id: str) -> ObjectShape:
        """The shape of a believed object (an :class:`InputError` naming the known ids for any
        other)."""
        shape = self._shapes.get(object_id)
        if shape is None:
            known = ", ".join(self._shapes) or "none"
            raise InputError("object", f"unknown object id {object_id!r} (known: {known})")
        return shape

    def set_object_pose(self, object_id: str, position: ArrayLike,
                        quaternion: ArrayLike = (1.0, 0.0, 0.0, 0.0)) -> None:
        """The object's centre (world, m) and orientation (w, x, y, z), as perceived."""
        self.shape(object_id)
        self._poses[object_id] = (np.array(position, float), np.array(quaternion, float))
        self.revision += 1

    def object_pose(self, object_id: str) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), quaternion (4,)) as last set; for the held object, where it was when
        grasped (its pose now follows the palm: ``Configuration.object_pose``)."""
        self.shape(object_id)
        pos, quat = self._poses[object_id]
        return pos.copy(), quat.copy()

    def hold(self, grasp: Grasp) -> None:
        """The object is now in the hand, held by ``grasp``."""
        self.shape(grasp.object_id)
        self._grasp = grasp
        self.revision += 1

    def release(self, position: ArrayLike, quaternion: ArrayLike) -> None:
        """The held object is let go at this pose (where the hand holds it now)."""
        if self._grasp is None:
            raise InputError("release", "the hand holds nothing")
        oid = self._grasp.object_id
        self._grasp = None
        self.set_object_pose(oid, position, quaternion)

    @property
    def grasp(self) -> Grasp | None:
        return self._grasp

    @property
    def held_object(self) -> str | None:
        return self._grasp.object_id if self._grasp is not None else None
