"""Scoring perception against the simulator's ground truth (tests and benchmarks only).

Nothing here is used by perception itself: it reads the simulator's hidden state
(``debug_ground_truth_poses`` and segmentation renders) to decide which objects a stereo pair
shows and how far each estimate is from the truth.

Visibility. An object's *visible fraction* in one eye is the number of pixels of its visual
geom in a segmentation render, divided by the pixels of its unoccluded silhouette (the convex
hull of the projected top and bottom rims). An object counts as visible when that fraction is
at least ``VISIBLE_FRACTION`` in both eyes: stereo localisation needs it in both.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import mujoco
import numpy as np

from pbi.perception.localisation import ObjectEstimate
from pbi.world.objects import ObjectSpec

VISIBLE_FRACTION = 0.75


def silhouette_mask(cal, spec: ObjectSpec, pos: np.ndarray, rot: np.ndarray) -> np.ndarray:
    """(H, W) bool: the unoccluded projection of a cylinder with centre ``pos``, rotation
    ``rot`` (3, 3)."""
    a = np.linspace(0, 2 * math.pi, 64, endpoint=False)
    ring = np.c_[spec.radius_m * np.cos(a), spec.radius_m * np.sin(a), np.zeros_like(a)]
    pts = np.concatenate([ring + (0, 0, -spec.height_m / 2), ring + (0, 0, spec.height_m / 2)])
    uv = cal.project(pts @ rot.T + pos)
    mask = np.zeros((cal.height, cal.width), np.uint8)
    hull = cv2.convexHull(np.round(uv).astype(np.int32))
    cv2.fillConvexPoly(mask, hull, 1)
    return mask.astype(bool)


def visible_fractions(robot) -> dict[str, tuple[float, float]]:
    """Object id -> (left, right) visible fraction for a :class:`~pbi.world.sim_robot.SimRobot`
    in its current state."""
    model, data = robot.model, robot.data
    cal = robot.calibration
    gt = robot.debug_ground_truth_poses()
    renderer = mujoco.Renderer(model, cal.left.height, cal.left.width)
    renderer.enable_segmentation_rendering()
    out: dict[str, list[float]] = {oid: [] for oid in gt}
    try:
        for cam, c in (("stereo_left", cal.left), ("stereo_right", cal.right)):
            renderer.update_scene(data, camera=cam)
            seg = renderer.render()[:, :, 0]
            for spec in robot.world.scene.objects:
                g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"obj_{spec.id}_vis")
                sil = silhouette_mask(c, spec, *gt[spec.id])
                area = int(sil.sum())
                out[spec.id].append(float((seg == g).sum()) / area if area else 0.0)
    finally:
        renderer.close()
    return {k: (v[0], v[1]) for k, v in out.items()}


@dataclass(frozen=True)
class FrameScore:
    """One frame's result: visible ids, identified ids, wrong identities, position errors."""

    visible: tuple[str, ...]
    identified: tuple[str, ...]
    false_ids: tuple[str, ...]
    errors_m: dict[str, float]


def score_frame(estimates: tuple[ObjectEstimate, ...] | list[ObjectEstimate],
                visible: dict[str, tuple[float, float]],
                truth: dict[str, tuple[np.ndarray, np.ndarray]],
                specs: dict[str, ObjectSpec]) -> FrameScore:
    """An estimate is a false identity when its position is not within the object's own
    cylinder (centre error above the object's radius): the label named another object."""
    vis = tuple(k for k, (a, b) in visible.items() if min(a, b) >= VISIBLE_FRACTION)
    ident, false, errs = [], [], {}
    for e in estimates:
        err = float(np.linalg.norm(e.position - truth[e.id][0]))
        if err > specs[e.id].radius_m:
            false.append(e.id)
        else:
            ident.append(e.id)
            errs[e.id] = err
    return FrameScore(vis, tuple(ident), tuple(false), errs)
