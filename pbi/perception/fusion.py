"""Occlusion: perceive from a view posture, fuse several frames, remember what is hidden.

The camera stands beside the robot, so the arm can hide objects, and one pile can hide part
of another. pbi copes in three ways:

1. **View posture.** The agent perceives with the arm in :data:`VIEW_POSTURE_Q`: the home
   posture turned about the base joint (arm_1 = 2.5 rad) so that the hand stands behind the
   base, out of both eyes' view (in the home posture itself the hand hides the table's far
   corner in the right eye). It is reached before every perception step.
2. **Fusion of frames.** :func:`fuse` combines the percepts of several frames of one view (the
   camera gives 2–4 per second). An object seen in any frame is reported; its position is the
   confidence-weighted mean of its per-frame centres, its axis the weighted mean axis
   (normalised), its confidence 1 - prod_i (1 - c_i). This removes image-noise outliers and
   recovers objects that were hidden in some frames while the arm moved. Frames of one view
   share the view's geometry and the enrolled model points' errors, so their errors are not
   independent: the fused covariance and tilt deviation are those of the frame with the
   smallest covariance (no reduction by averaging) and the presence is the largest frame's.
3. **Memory.** :class:`pbi.perception.memory.ObjectMemory` keeps a track of every known object
   across views and actions (Kalman updates, growing uncertainty, objects moved by the hand,
   objects lost and searched for).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from pbi.perception.localisation import ObjectEstimate
from pbi.perception.perceiver import Percept


@dataclass(frozen=True)
class FusedEstimate:
    """An object's estimate over several frames: ``position`` (3,), ``axis`` (3,) unit,
    ``confidence``, ``frames`` in which it was seen, ``last_seen_s``, ``position_cov`` (3, 3)
    m^2, ``tilt_std_rad`` and ``presence`` (module docstring, step 2)."""

    id: str
    position: np.ndarray
    axis: np.ndarray
    confidence: float
    frames: int
    last_seen_s: float
    position_cov: np.ndarray
    tilt_std_rad: float
    presence: float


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
        best = min((e for e, _ in es), key=lambda e: float(np.trace(e.position_cov)))
        out.append(FusedEstimate(oid, pos, axis, conf, len(es), max(t for _, t in es),
                                 best.position_cov, best.tilt_std_rad,
                                 max(e.presence for e, _ in es)))
    return tuple(out)
