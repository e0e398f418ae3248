"""Scoring perception against the simulator's ground truth (tests and benchmarks only).

Nothing here is used by perception itself: it reads the simulator's hidden state
(``debug_ground_truth_poses`` and segmentation renders) to decide which objects a stereo pair
shows and how far each estimate is from the truth.

Visibility. An object's *visible fraction* in one eye is the number of pixels of its visual
geom in a segmentation render of the whole world, divided by its pixels in a render of its own
pile alone (the objects within r_a + r_b of it in x/y): what the objects stacked on it hide is
not occlusion, what other piles and the robot hide is; the part of its silhouette (the convex
hull of its projected rims) outside the image counts as hidden. An object counts as visible
when that fraction is at least ``VISIBLE_FRACTION`` in both eyes: stereo localisation needs it
in both.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import mujoco
import numpy as np

from pbi.perception.localisation import ObjectEstimate
from pbi.perception.perceiver import StereoPerception
from pbi.perception.visibility import silhouette_fraction
from pbi.robot.description import VIEW_POSTURE_Q
from pbi.robot.objects import ObjectSpec
from pbi.symbols.abstraction import ObjectBelief, beliefs, relational_state
from pbi.world.scene import Scene
from pbi.world.sim_robot import SimConfig, SimRobot

VISIBLE_FRACTION = 0.75


def visible_fractions(robot: SimRobot) -> dict[str, tuple[float, float]]:
    """Object id -> (left, right) visible fraction for a :class:`~pbi.world.sim_robot.SimRobot`
    in its current state."""
    model, data = robot.model, robot.data
    cal = robot.calibration
    gt = robot.debug_ground_truth_poses()
    specs = {o.id: o for o in robot.world.require_scene().objects}
    vis_geom = {oid: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"obj_{oid}_vis")
                for oid in specs}
    hidden_group = 5
    option = mujoco.MjvOption()
    option.geomgroup[hidden_group] = 0
    saved = model.geom_group.copy()
    renderer = mujoco.Renderer(model, cal.left.height, cal.left.width)
    renderer.enable_segmentation_rendering()
    out: dict[str, list[float]] = {oid: [] for oid in specs}
    try:
        for cam, c in (("stereo_left", cal.left), ("stereo_right", cal.right)):
            renderer.update_scene(data, camera=cam)
            seg = renderer.render()[:, :, 0]
            for oid, a in specs.items():
                pile = [b for b, sb in specs.items()
                        if np.linalg.norm(gt[b][0][:2] - gt[oid][0][:2]) < a.radius_m + sb.radius_m]
                model.geom_group[:] = hidden_group
                for b in pile:
                    model.geom_group[vis_geom[b]] = saved[vis_geom[b]]
                renderer.update_scene(data, camera=cam, scene_option=option)
                alone = int((renderer.render()[:, :, 0] == vis_geom[oid]).sum())
                model.geom_group[:] = saved
                seen = int((seg == vis_geom[oid]).sum())
                inside = silhouette_fraction(c, a.radius_m, a.height_m, *gt[oid])
                out[oid].append(min(seen / alone, 1.0) * inside if alone else 0.0)
    finally:
        model.geom_group[:] = saved
        renderer.close()
    return {k: (v[0], v[1]) for k, v in out.items()}


@dataclass(frozen=True)
class FrameScore:
    """One frame's result: visible ids, identified ids, wrong identities, position errors, and
    each identified centre's normalised squared error e^T Sigma^-1 e under its own covariance
    (3 expected when the covariance is right)."""
    visible: tuple[str, ...]
    identified: tuple[str, ...]
    false_ids: tuple[str, ...]
    errors_m: dict[str, float]
    nees: dict[str, float] = field(default_factory=dict)


def score_frame(estimates: tuple[ObjectEstimate, ...] | list[ObjectEstimate],
                visible: dict[str, tuple[float, float]],
                truth: dict[str, tuple[np.ndarray, np.ndarray]],
                specs: dict[str, ObjectSpec]) -> FrameScore:
    """An estimate is a false identity when its position is not within the object's own
    cylinder (centre error above the object's radius): the label named another object."""
    vis = tuple(k for k, (a, b) in visible.items() if min(a, b) >= VISIBLE_FRACTION)
    ident, false, errs, nees = [], [], {}, {}
    for e in estimates:
        d = e.position - truth[e.id][0]
        err = float(np.linalg.norm(d))
        if err > specs[e.id].radius_m:
            false.append(e.id)
        else:
            ident.append(e.id)
            errs[e.id] = err
            nees[e.id] = float(d @ np.linalg.solve(e.position_cov, d))
    return FrameScore(vis, tuple(ident), tuple(false), errs, nees)


@dataclass(frozen=True)
class SceneResult:
    """One scene perceived once: its frame score, fractions, the relational states from the
    estimates and from the ground truth of the identified objects, and perception time (wall
    clock, and CPU time of this process summed over its threads)."""

    name: str
    score: FrameScore
    fractions: dict[str, tuple[float, float]]
    state: dict
    truth_state: dict
    seconds: list[float]
    cpu_seconds: list[float]


def evaluate_scene(scene: Scene, perception: StereoPerception, repeats: int = 1,
                   robot: SimRobot | None = None) -> SceneResult:
    """Render ``scene`` in a fresh :class:`~pbi.world.sim_robot.SimRobot` with the arm in the
    view posture (or use ``robot``),
    perceive its stereo pair ``repeats`` times (for timing) and score the result."""
    own = robot is None
    robot = robot or SimRobot(scene, SimConfig(initial_q=tuple(VIEW_POSTURE_Q)))
    try:
        frame = robot.capture_stereo()
        seconds, cpu_seconds = [], []
        for _ in range(max(repeats, 1)):
            c0 = time.process_time()
            percept = perception.perceive(frame)
            cpu_seconds.append(time.process_time() - c0)
            seconds.append(percept.seconds)
        fractions = visible_fractions(robot)
        truth = robot.debug_ground_truth_poses()
    finally:
        if own:
            robot.close()
    specs = {o.id: o for o in scene.objects}
    score = score_frame(percept.estimates, fractions, truth, specs)
    state = relational_state(beliefs(scene.objects, percept.estimates))
    seen = set(percept.seen)
    truth_beliefs = [ObjectBelief(o.id, truth[o.id][0], truth[o.id][1][:, 2], o.radius_m,
                                  o.height_m, o.size_id, o.colour_id)
                     for o in scene.objects if o.id in seen]
    return SceneResult(scene.name, score, fractions, state, relational_state(truth_beliefs),
                       seconds, cpu_seconds)
