"""Memory of the objects across views and actions: one track per known object.

A track is what the robot believes of one object: its centre x (3,) with covariance P
(3, 3), its axis with the tilt's standard deviation, a *presence* probability (that the object
is at x) and a status. The memory is updated from the fused estimates of one view
(:func:`pbi.perception.fusion.fuse`) and from what the hand did:

- **Seen.** A detection z with covariance S that is consistent with the track (Mahalanobis
  distance d^2 = (z - x)^T (P + S)^-1 (z - x) below ``gate_chi2``) is a Kalman update:
  K = P (P + S)^-1, x <- x + K (z - x), P <- (I - K) P, and the axes are averaged by their
  tilts' precisions. An inconsistent one means the object moved (pushed, toppled, put down
  elsewhere): the track restarts from the detection. Inconsistent is a centre outside the gate,
  or an axis turned by an angle a (axes without sign: a = acos |a_t . a_z|) with
  a^2 / (s_t^2 + s_z^2) above ``axis_gate_chi2`` and a above ``axis_gate_min_rad`` (s the two
  tilts' standard deviations): a cylinder that toppled where it stood moves its centre by less
  than the gate, and its axis by about 90 degrees. The presence odds multiply by the
  detection's own odds (independent evidence).
- **Not seen although in view.** When a view shows the track's place (both eyes' silhouette
  fractions at least ``min_view_fraction``, :mod:`pbi.perception.visibility`) and no other
  track nearer to the camera hides it, nor a part of the robot (an :class:`Occluder`: the arm
  holding an object waits in view), a missing detection multiplies the presence odds by
  ``miss_likelihood_ratio`` = P(missed | there) / P(missed | not there). A track whose presence
  falls below ``lost_presence`` is no longer believed where it was: its status becomes
  ``lost`` and the robot searches for it.
- **Neither.** An object that is not touched and not seen keeps its belief with growing
  uncertainty: P <- P + q^2 dt I between updates (``drift_m_per_sqrt_s`` = q). But an object
  believed to stand on one that has moved (its track restarted) and not seen since did not
  stay where it was: it is ``lost``.
- **Displaced.** A track not seen now whose place a seen object takes (their centres closer
  than the sum of the cylinders' inscribed-sphere radii) is ``lost``: the seen object is there.
- **Felt nothing.** When the hand closed where the track says the object is and felt nothing,
  the presence odds multiply by ``touch_miss_likelihood_ratio`` (usually down to ``lost``).
- **Moved by the hand.** While held the track follows the hand (the internal model's held
  pose, standard deviation ``held_std_m``, status ``held``); set down it is where the hand put
  it (``placed_std_m``, status ``placed``) until it is seen.
- **Slipped.** An object the hand lost is ``lost``: nothing of its pose survives.

Statuses: ``seen`` (in the newest view), ``remembered`` (seen before, not now), ``held``,
``placed``, ``lost``, ``unseen`` (never seen). Only the first four have a pose.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from pbi.perception.fusion import FusedEstimate
from pbi.perception.visibility import rim_points, stereo_fraction
from pbi.robot.interface import CameraCalibration, StereoCalibration
from pbi.robot.objects import ObjectSpec

LOCATED = ("seen", "remembered", "held", "placed")
STATUSES = LOCATED + ("lost", "unseen")


@dataclass(frozen=True)
class MemoryParameters:
    drift_m_per_sqrt_s: float = 5e-4
    gate_chi2: float = 16.0  # 3 degrees of freedom, p ~ 0.001
    axis_gate_chi2: float = 10.8  # 1 degree of freedom, p ~ 0.001
    axis_gate_min_rad: float = 0.35
    miss_likelihood_ratio: float = 0.1
    lost_presence: float = 0.5
    min_view_fraction: float = 0.98
    touch_miss_likelihood_ratio: float = 0.01
    held_std_m: float = 0.005
    placed_std_m: float = 0.01
    #: another track nearer to the eye hides this one when their silhouettes' boxes overlap
    #: by more than this fraction of this one's box
    hidden_overlap: float = 0.3


@dataclass(frozen=True)
class ObjectTrack:
    """The belief about one known object (module docstring). ``position`` (3,) m,
    ``position_cov`` (3, 3) m^2, ``axis`` (3,) unit; ``None`` without a pose."""

    id: str
    status: str
    position: np.ndarray | None = None
    position_cov: np.ndarray | None = None
    axis: np.ndarray | None = None
    tilt_std_rad: float = 0.0
    presence: float = 0.0
    last_seen_s: float | None = None
    updated_s: float = 0.0
    #: where a lost object was last believed to be (None: never located)
    last_position: np.ndarray | None = None

    @property
    def located(self) -> bool:
        return self.status in LOCATED

    @property
    def pose(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(position, position_cov, axis) of a located track (a ValueError for another)."""
        if self.position is None or self.position_cov is None or self.axis is None:
            raise ValueError(f"object {self.id!r}: a {self.status} track has no pose")
        return self.position, self.position_cov, self.axis

    def lost(self, now_s: float) -> ObjectTrack:
        """This track, lost: no pose, the last one remembered."""
        last = self.position if self.position is not None else self.last_position
        return ObjectTrack(self.id, "lost", last_seen_s=self.last_seen_s, updated_s=now_s,
                           last_position=last)


def _odds(p: float) -> float:
    p = min(max(p, 1e-12), 1 - 1e-12)
    return p / (1 - p)


def _prob(odds: float) -> float:
    return odds / (1 + odds)


@dataclass(frozen=True)
class Occluder:
    """Something that is not an object but may hide one: a part of the robot in view, as an
    upright cylinder of ``radius_m`` and ``height_m`` (its bounding sphere's, for a link)."""

    radius_m: float
    height_m: float


def _box(cal_eye: CameraCalibration, spec: ObjectSpec | Occluder,
         pos: ArrayLike) -> tuple[np.ndarray, float] | None:
    pts = rim_points(spec.radius_m, spec.height_m, pos)
    pc = pts @ cal_eye.R.T + cal_eye.t
    if np.any(pc[:, 2] <= 1e-6):
        return None
    uv = (pc @ cal_eye.K.T)[:, :2] / pc[:, 2:3]
    return np.r_[uv.min(0), uv.max(0)], float(np.linalg.norm(np.asarray(pos) - cal_eye.position))


def hidden_by_others(cal: StereoCalibration, spec: ObjectSpec, pos: ArrayLike,
                     others: Iterable[tuple[ObjectSpec | Occluder, np.ndarray]],
                     overlap: float) -> bool:
    """Whether another object nearer to an eye covers more than ``overlap`` of this one's
    silhouette box in that eye."""
    for eye in (cal.left, cal.right):
        me = _box(eye, spec, pos)
        if me is None:
            return True
        (b, d) = me
        area = max((b[2] - b[0]) * (b[3] - b[1]), 1e-9)
        for ospec, opos in others:
            o = _box(eye, ospec, opos)
            if o is None or o[1] >= d:
                continue
            ob = o[0]
            w = min(b[2], ob[2]) - max(b[0], ob[0])
            h = min(b[3], ob[3]) - max(b[1], ob[1])
            if w > 0 and h > 0 and w * h / area > overlap:
                return True
    return False


class ObjectMemory:
    """Tracks of the known objects ``specs`` (module docstring)."""

    def __init__(self, specs: Sequence[ObjectSpec], params: MemoryParameters | None = None) -> None:
        self.specs = {s.id: s for s in specs}
        self.params = params or MemoryParameters()
        self._tracks: dict[str, ObjectTrack] = {s.id: ObjectTrack(s.id, "unseen")
                                                for s in specs}
        self.moved: set[str] = set()  # objects whose tracks restarted in the newest update
        self._occluders: list[tuple[Occluder, np.ndarray]] = []  # the newest update's
        self._previous: dict[str, np.ndarray] = {}  # where a moved object was before

    def track(self, object_id: str) -> ObjectTrack:
        return self._tracks[object_id]

    @property
    def tracks(self) -> tuple[ObjectTrack, ...]:
        return tuple(self._tracks.values())

    def predict(self, now_s: float) -> None:
        """Grow the covariance of every located track not held by q^2 dt."""
        q2 = self.params.drift_m_per_sqrt_s ** 2
        for oid, t in self._tracks.items():
            if t.located and t.status != "held" and now_s > t.updated_s:
                self._tracks[oid] = replace(t, position_cov=t.pose[1]
                                            + q2 * (now_s - t.updated_s) * np.eye(3),
                                            updated_s=now_s)

    def update(self, fused: Sequence[FusedEstimate], cal: StereoCalibration, now_s: float,
               exclude: Iterable[str] = (),
               occluders: Sequence[tuple[Occluder, np.ndarray]] = ()) -> None:
        """Take the fused estimates of one view with calibration ``cal`` at ``now_s``;
        objects in ``exclude`` (the one in hand) are left alone; ``occluders`` (with their
        centres) hide tracks as other objects do (the robot's arm)."""
        p = self.params
        self._occluders = list(occluders)
        self.predict(now_s)
        skip = set(exclude)
        detected = {f.id: f for f in fused if f.id not in skip}
        self.moved = set()
        self._previous = {}
        for oid, t in list(self._tracks.items()):
            if oid in skip:
                continue
            if t.status == "seen":
                t = replace(t, status="remembered")
            f = detected.get(oid)
            if f is not None:
                self._tracks[oid] = self._detected(t, f, now_s)
            elif t.located and t.status != "held" and self._shows(cal, oid, t.pose[0]):
                odds = _odds(t.presence) * p.miss_likelihood_ratio
                pres = _prob(odds)
                if pres < p.lost_presence:
                    self._tracks[oid] = t.lost(now_s)
                else:
                    self._tracks[oid] = replace(t, presence=pres)
            else:
                self._tracks[oid] = t
        for oid in sorted(self.moved):
            self._lose_above(oid, now_s, skip | set(detected))
        self._lose_displaced(set(detected), now_s)

    def _lose_displaced(self, detected: set[str], now_s: float) -> None:
        """Tracks not seen now whose place a seen object takes are lost: two solids cannot
        share space, and the seen one is there. Their centres are closer than the sum of the
        two cylinders' inscribed-sphere radii, min(r, h/2), whatever their axes."""
        def inner(oid: str) -> float:
            spec = self.specs[oid]
            return min(spec.radius_m, spec.height_m / 2)

        for oid, t in list(self._tracks.items()):
            if oid in detected or t.status not in ("remembered", "placed"):
                continue
            for other in detected:
                gap = np.linalg.norm(self._tracks[other].pose[0] - t.pose[0])
                if gap < inner(oid) + inner(other):
                    self._tracks[oid] = t.lost(now_s)
                    break

    def _lose_above(self, moved: str, now_s: float, keep: set[str]) -> None:
        """Tracks believed above an object that moved, not seen now, are lost (recursively)."""
        old = self._previous.get(moved)
        if old is None:
            return
        rb = self.specs[moved].radius_m
        for oid, t in list(self._tracks.items()):
            if oid in keep or oid == moved or not t.located or t.status == "held":
                continue
            position = t.pose[0]
            near = float(np.linalg.norm(position[:2] - old[:2])) < self.specs[oid].radius_m + rb
            if near and position[2] > old[2]:
                self._previous[oid] = position
                self._tracks[oid] = t.lost(now_s)
                self._lose_above(oid, now_s, keep)

    def felt_nothing(self, object_id: str, now_s: float) -> None:
        """The hand closed where the object was believed and touched nothing."""
        t = self._tracks[object_id]
        if not t.located:
            return
        pres = _prob(_odds(t.presence) * self.params.touch_miss_likelihood_ratio)
        if pres < self.params.lost_presence:
            self._tracks[object_id] = t.lost(now_s)
        else:
            self._tracks[object_id] = replace(t, presence=pres)

    def _detected(self, t: ObjectTrack, f: FusedEstimate, now_s: float) -> ObjectTrack:
        z, S = np.asarray(f.position, float), np.asarray(f.position_cov, float)
        if t.located and t.status != "held":
            position, cov, track_axis = t.pose
            C = cov + S
            d = z - position
            if (float(d @ np.linalg.solve(C, d)) < self.params.gate_chi2
                    and self._axis_consistent(t, f)):
                K = cov @ np.linalg.inv(C)
                x = position + K @ d
                P = (np.eye(3) - K) @ cov
                w = 1.0 / t.tilt_std_rad ** 2 if t.tilt_std_rad > 0 else 0.0
                wf = 1.0 / max(f.tilt_std_rad, 1e-6) ** 2
                a0 = track_axis if track_axis @ f.axis >= 0 else -track_axis
                axis = w * a0 + wf * np.asarray(f.axis, float)
                axis /= np.linalg.norm(axis)
                presence = _prob(_odds(t.presence) * _odds(f.presence))
                return ObjectTrack(t.id, "seen", x, (P + P.T) / 2, axis,
                                   1.0 / math.sqrt(w + wf), presence, now_s, now_s)
            self.moved.add(t.id)
            self._previous[t.id] = position
        return ObjectTrack(t.id, "seen", z.copy(), S.copy(), np.asarray(f.axis, float).copy(),
                           float(f.tilt_std_rad), float(f.presence), now_s, now_s)

    def _axis_consistent(self, t: ObjectTrack, f: FusedEstimate) -> bool:
        """Whether a detection's axis is the track's, within the axis gate (module
        docstring)."""
        cos = abs(float(np.dot(t.pose[2], f.axis)))
        angle = math.acos(min(1.0, cos / float(np.linalg.norm(f.axis))))
        var = t.tilt_std_rad ** 2 + float(f.tilt_std_rad) ** 2
        p = self.params
        return angle < p.axis_gate_min_rad or angle ** 2 < p.axis_gate_chi2 * var

    def _shows(self, cal: StereoCalibration, oid: str, pos: ArrayLike) -> bool:
        spec = self.specs[oid]
        if stereo_fraction(cal, spec.radius_m, spec.height_m, pos) < self.params.min_view_fraction:
            return False
        others: list[tuple[ObjectSpec | Occluder, np.ndarray]] = [
            (self.specs[o], t.pose[0]) for o, t in self._tracks.items() if o != oid and t.located]
        others += self._occluders
        return not hidden_by_others(cal, spec, pos, others, self.params.hidden_overlap)

    # ------------------------------------------------------------------ the hand
    def held(self, object_id: str, position: ArrayLike, axis: ArrayLike, now_s: float) -> None:
        """The hand holds the object: its track is the hand's pose of it."""
        self._by_hand(object_id, "held", position, axis, self.params.held_std_m, 0.02, 1.0,
                      now_s)

    def placed(self, object_id: str, position: ArrayLike, axis: ArrayLike, now_s: float) -> None:
        """The hand set the object down at ``position``."""
        self._by_hand(object_id, "placed", position, axis, self.params.placed_std_m, 0.03,
                      0.95, now_s)

    def _by_hand(self, object_id: str, status: str, position: ArrayLike, axis: ArrayLike,
                 std_m: float, tilt_std_rad: float, presence: float, now_s: float) -> None:
        t = self._tracks[object_id]
        self._tracks[object_id] = ObjectTrack(object_id, status, np.asarray(position, float),
                                              std_m * std_m * np.eye(3),
                                              np.asarray(axis, float), tilt_std_rad, presence,
                                              t.last_seen_s, now_s)

    def lose(self, object_id: str, now_s: float) -> None:
        """The object left the hand somewhere unknown (near where the hand was)."""
        self._tracks[object_id] = self._tracks[object_id].lost(now_s)

    def summary(self) -> Mapping[str, str]:
        """Object id -> status."""
        return {o: t.status for o, t in self._tracks.items()}
