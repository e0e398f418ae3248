"""Occlusion: perceive from a view posture, fuse several frames, remember what is hidden.

The camera stands beside the robot, so the arm can hide objects, and one pile can hide part
of another. pbi copes in three ways:

1. **View posture.** The agent perceives with the arm in :data:`VIEW_POSTURE_Q`: the home
   posture turned about the base joint (arm_1 = 2.5 rad) so that the hand stands behind the
   base, out of both eyes' view (in the home posture itself the hand hides the table's far
   corner in the right eye). It is reached before every perception step.
2. **Fusion of frames.** :func:`fuse` combines the percepts of several frames (the camera
   gives 2–4 per second). An object seen in any frame is reported; its position is the
   confidence-weighted mean of its per-frame centres, its axis the weighted mean axis
   (normalised), its confidence 1 - prod_i (1 - c_i). This removes image-noise outliers and
   recovers objects that were hidden in some frames while the arm moved.
3. **Memory.** :class:`PerceptionMemory` keeps each object's last fused estimate with the time
   it was last seen. Objects not seen in the newest frames stay in the belief as *remembered*
   (never as seen) with their confidence decayed by exp(-age / ``memory_time_constant_s``),
   until they are seen again. The relational abstraction then uses seen and remembered
   objects; an object that was never seen is never invented.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pbi.perception.localisation import ObjectEstimate
from pbi.perception.perceiver import Percept


@dataclass(frozen=True)
class FusedEstimate:
    """An object's estimate over several frames: ``position`` (3,), ``axis`` (3,) unit,
    ``confidence``, ``frames`` in which it was seen, ``last_seen_s``, and ``seen`` (False: a
    remembered estimate, not seen in the newest frames)."""

    id: str
    position: np.ndarray
    axis: np.ndarray
    confidence: float
    frames: int
    last_seen_s: float
    seen: bool = True


def fuse(percepts: Sequence[Percept]) -> tuple[FusedEstimate, ...]:
    """Fuse the percepts of several frames (see the module docstring)."""
    groups: dict[str, list[tuple[ObjectEstimate, float]]] = {}
    order: list[str] = []
    for pc in percepts:
        for e in pc.estimates:
            if e.id not in groups:
                groups[e.id] = []
                order.append(e.id)
            groups[e.id].append((e, pc.time_s))
    out = []
    for oid in order:
        es = groups[oid]
        w = np.array([max(e.confidence, 1e-6) for e, _ in es])
        pos = np.sum([wi * e.position for wi, (e, _) in zip(w, es, strict=True)], 0) / w.sum()
        ref = es[int(np.argmax(w))][0].axis
        axes = [e.axis if e.axis @ ref >= 0 else -e.axis for e, _ in es]
        axis = np.sum([wi * a for wi, a in zip(w, axes, strict=True)], 0)
        axis /= np.linalg.norm(axis)
        conf = 1.0 - float(np.prod([1.0 - e.confidence for e, _ in es]))
        out.append(FusedEstimate(oid, pos, axis, conf, len(es), max(t for _, t in es)))
    return tuple(out)


class PerceptionMemory:
    """The last fused estimate of every object ever seen, with its age."""
    def __init__(self, memory_time_constant_s: float = 30.0):
        self.tau = memory_time_constant_s
        self._known: dict[str, FusedEstimate] = {}

    def update(self, fused: Sequence[FusedEstimate], now_s: float) -> tuple[FusedEstimate, ...]:
        """Take the newest fused estimates; return all objects: seen ones and remembered
        ones (``seen`` False, confidence decayed with their age)."""
        for f in fused:
            self._known[f.id] = f
        current = {f.id for f in fused}
        out = []
        for oid, f in self._known.items():
            if oid in current:
                out.append(f)
            else:
                decay = math.exp(-max(now_s - f.last_seen_s, 0.0) / self.tau)
                out.append(FusedEstimate(oid, f.position, f.axis, f.confidence * decay,
                                         f.frames, f.last_seen_s, seen=False))
        return tuple(out)

    def forget(self, object_id: str) -> None:
        self._known.pop(object_id, None)
