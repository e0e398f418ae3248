"""KOMO (the rai library, PyPI ``robotic``) solving pbi's reach and place, as a benchmark peer.

``robotic`` is an optional benchmark extra (``make setup-komo``); nothing else imports this
module. The problem is pbi's :func:`pbi.motion.problems.reach_problem` written as KOMO's
constrained nonlinear program over the joint path q_1..q_T (q_0 = q_{-1} = the start, at rest):

    min  sum_t 10 tau |(q_t - 2 q_{t-1} + q_{t-2}) / tau^2|^2  +  sum_i rho_i |f_i(q_T) - y_i|^2
    s.t. d_j(q_t) >= eps for every pbi collision pair j and every slice t (COL, eps = 3 cm),
         lo_k + 0.1 <= q_t,k <= hi_k - 0.1 for the joints pbi's LIM keeps in range,
         hand centre at T = the grip point (the object's centre + 3 cm),
         (q_T - q_{T-1}) / tau = 0, the hand's z axis vertical (its x, y components 0) at T,
         knuckle at T = pi/3,

with the same kinematics and shapes (the ``.g`` export of :mod:`pbi.bench.komo_export`), the
same obstacles (table and the scene's objects at the internal model's poses) and the same
horizon: 4 phases of 100 slices, tau = 0.01 s, T = 400. The acceleration cost is pbi's control
cost rate (h_rate = 10: KOMO's order-2 control objective with scale s costs s^2 tau |qddot|^2
per slice); the soft terms are pbi's final-slice tasks with pbi's precisions rho:

- finger alignment (1e5): the three fingertip pads' normals pairwise at 120 degrees,
  n_i . n_j = -1/2 (KOMO ``scalarProductXX``; the same zero set as pbi's |n_1 + n_2 + n_3|^2);
- each fingertip at r + eps + half finger thickness + 3 mm from the object's axis (1e5): KOMO
  ``negDistance`` between a 1 mm sphere at the tip and a 1 mm capsule on the axis, and at the
  grip height (``positionDiff`` z).

What pbi weighs (EFF 1e7, VEL 1e5, UP 3e5, knuckle 1e4, COL 1e6, LIM 1e5) KOMO holds as
constraints; KOMO's cylinders are polygonal meshes (up to ~2 mm from the true surface), so its
own distances to them differ a little from MuJoCo's. The figures are measured with pbi's
internal model on KOMO's path, as pbi's own are (:func:`assess_path`).

KOMO starts from pbi's warm start (:func:`pbi.motion.warm_start.initial_trajectory`, the same
joint path AICO starts from; its ``time_s`` includes computing it, as pbi's does) or from its
own initialisation (the start posture held at every slice). Collisions take one of two forms
(:data:`COLLISIONS`):

- ``pairs``: one ``negDistance`` inequality d_j >= eps per pbi pair and slice (198 x 400 on
  the paper scene), on the true shapes;
- ``accumulated``, rai's own: one equality per slice, rai's accumulated penetration of all
  collidable pairs = 0 (``accumulatedCollisions``, with KOMO's broadphase on), over the world
  of :func:`pbi.bench.komo_export.swept_world_frames`: every collision shape grown by eps/2
  into its sphere-swept form (cylinders as ``ssCylinder``), so a penetration of the grown
  shapes is a distance below eps between the true ones; the pairs are rai's, from the
  ``contact`` flags: the arm's shapes do not collide with the three links above them, the
  fingers' with the two above them, the table and the objects (one link) never with each
  other. That is pbi's set but the middle finger's knuckle against the other fingers' knuckles
  and proximal segments and against link 5, and two arm pairs three links apart (rai counts
  links, pbi bodies); plus pairs pbi leaves out as never close (the fingers against links 6
  and 7 and the palm, the base column against the table and the objects).

The place (:func:`build_place`) is pbi's place in the accumulated form only.
"""

from __future__ import annotations

import logging
import os
import statistics
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numpy as np

from pbi.belief.belief import Belief
from pbi.belief.configuration import Configuration
from pbi.belief.kinematic_model import KinematicModel
from pbi.bench import komo_export
from pbi.control.eq8 import ControlParameters
from pbi.control.tasks import COLLISION_MARGIN_M, HAND_JOINT_INDICES, LIMIT_MARGIN_RAD
from pbi.errors import InputError
from pbi.motion.assessment import assess
from pbi.motion.problems import (
    GRIP_ABOVE_CENTRE_M,
    GRIP_KNUCKLE_RAD,
    HORIZON,
    PLACE_DESCENT_AT,
    PLACE_DESCENT_M,
    PREGRASP_SLACK_M,
    place_problem,
    reach_problem,
)
from pbi.motion.trajectory_problem import Problem
from pbi.motion.warm_start import initial_trajectory
from pbi.robot.description import ARM_DOF, DOF, FINGERS, JOINTS, LIMITED_JOINTS, RobotParameters

log = logging.getLogger(__name__)

PHASES = 4
SLICES_PER_PHASE = HORIZON // PHASES
#: pbi's control-cost rate h_rate (10)
H_RATE = ControlParameters().h_rate
#: pbi's precisions of the reach's final alignment and fingertip tasks
RHO_FINAL = 1e5
#: radius of the helper spheres/capsules that turn KOMO's shape distance into a point distance
POINT_RADIUS_M = 1e-3
#: KOMO's solver (augmented Lagrangian) options: robotic's defaults but the first penalty
#: (muInit 1 -> 10: the warm start is nearly feasible) and the step tolerance (0.01 -> 0.02);
#: on the paper-scene reach the defaults, and muInit 10 alone, needed several times the
#: evaluations of both changes, and all three ended feasible
SOLVER_OPTIONS = {"muInit": 10.0, "stopTolerance": 0.02}
#: the place's: robotic's step tolerance (0.01); with 0.02 KOMO stopped it after 26
#: evaluations still infeasible (the descent 7 mm off, summed), with 0.01 after 33, feasible
PLACE_SOLVER_OPTIONS = {"muInit": 10.0, "stopTolerance": 0.01}
INSTALL_HINT = ("needs the optional package 'robotic' (rai's KOMO, with Debian's liblapack3): "
                "run `make setup-komo` (pip install -e '.[komo]')")


def import_robotic() -> ModuleType:
    """The ``robotic`` module, or an :class:`InputError` saying how to install it."""
    try:
        import robotic
    except ImportError as e:
        raise InputError("--peer komo", f"{INSTALL_HINT}; import failed: {e}") from None
    return robotic


@dataclass(frozen=True)
class KomoSolve:
    """One KOMO solve: ``path`` (T+1, 14) joint angles from q_0; ``time_s`` the planning time
    (warm start and KOMO, as pbi's ``time_s``); ``solve_s`` KOMO's solver alone; the solver's
    report: ``evals``, ``feasible``, ``eq``, ``ineq`` (summed violations), ``sos``."""
    path: np.ndarray
    time_s: float
    solve_s: float
    evals: int
    feasible: bool
    eq: float
    ineq: float
    sos: float


#: how KOMO counts collisions: ``pairs``, one ``negDistance`` inequality per pbi pair and
#: slice; ``accumulated``, rai's own: the accumulated-collision feature over the sphere-swept
#: world of :func:`pbi.bench.komo_export.swept_world_frames`
COLLISIONS = ("pairs", "accumulated")
#: KOMO's scale of its collision terms (both forms)
COLLISION_SCALE = 1e1


def _rai_world(ry: ModuleType, start: Configuration, collisions: str, margin_m: float) -> Any:
    """rai's configuration of the robot and the believed objects at ``start`` (the collision
    world of ``collisions``' form)."""
    frames = (komo_export.world_frames(start) if collisions == "pairs"
              else komo_export.swept_world_frames(start, margin_m / 2))
    with tempfile.TemporaryDirectory(prefix="pbi_komo_") as d:
        path = os.path.join(d, "world.g")
        with open(path, "w") as f:
            f.write(komo_export.to_text(frames))
        C = ry.Config()
        C.addFile(path)
    C.setJointState(np.asarray(start.q, float), list(JOINTS))
    return C


def _common_objectives(ry: ModuleType, komo: Any, model: KinematicModel, held_object: str | None,
                       margin_m: float, collisions: str | None) -> None:
    """Control cost, collisions (``pairs``: pbi's pairs as ``negDistance`` terms;
    ``accumulated``: rai's accumulated penetration, zero; None: none) and LIM."""
    komo.addControlObjective([], 2, float(np.sqrt(H_RATE)))
    if collisions == "pairs":
        for a, b in model.collision_pairs(held_object):
            komo.addObjective([], ry.FS.negDistance, [model.geom_name(a), model.geom_name(b)],
                              ry.OT.ineq, [COLLISION_SCALE], [-margin_m])
    elif collisions == "accumulated":
        komo.addObjective([], ry.FS.accumulatedCollisions, [], ry.OT.eq, [COLLISION_SCALE])
    lim = model.limits[list(LIMITED_JOINTS)]
    names = [JOINTS[k] for k in LIMITED_JOINTS]
    komo.addObjective([], ry.FS.qItself, names, ry.OT.ineq, [1.0], lim[:, 1] - LIMIT_MARGIN_RAD)
    komo.addObjective([], ry.FS.qItself, names, ry.OT.ineq, [-1.0], lim[:, 0] + LIMIT_MARGIN_RAD)


def build_komo(ry: ModuleType, model: KinematicModel, belief: Belief, q0: np.ndarray,
               object_id: str, margin_m: float = COLLISION_MARGIN_M,
               collisions: str = "pairs") -> tuple[Any, np.ndarray]:
    """The KOMO problem of the reach (see the module docstring) and the grip point (3,)."""
    model.object_geom(object_id)  # an unknown id is an InputError naming it
    start = Configuration(model, belief, q0)
    C = _rai_world(ry, start, collisions, margin_m)
    shape = belief.shape(object_id)
    C.addFrame(f"obj_{object_id}_axis", f"obj_{object_id}").setShape(
        ry.ST.capsule, [shape.height_m, POINT_RADIUS_M])
    for finger in FINGERS:
        C.addFrame(f"{finger}_tip_point", f"{finger}_tip").setShape(ry.ST.sphere,
                                                                    [POINT_RADIUS_M])
    centre, _ = start.object_pose(object_id)
    grip = centre + np.array([0.0, 0.0, GRIP_ABOVE_CENTRE_M])
    komo = ry.KOMO(C, float(PHASES), SLICES_PER_PHASE, 2, collisions == "accumulated")
    _common_objectives(ry, komo, model, belief.held_object, margin_m, collisions)
    end = [float(PHASES)]
    komo.addObjective(end, ry.FS.position, ["hand_centre"], ry.OT.eq, [1e1], grip)
    komo.addObjective(end, ry.FS.qItself, [], ry.OT.eq, [1.0], [], order=1)
    komo.addObjective(end, ry.FS.vectorZ, ["hand_centre"], ry.OT.eq, [[1.0, 0, 0], [0, 1.0, 0]])
    komo.addObjective(end, ry.FS.qItself, ["knuckle"], ry.OT.eq, [1.0], [GRIP_KNUCKLE_RAD])
    w = float(np.sqrt(RHO_FINAL))
    pads = [f"{f}_dist_pad" for f in FINGERS]
    for i in range(3):
        for j in range(i + 1, 3):
            komo.addObjective(end, ry.FS.scalarProductXX, [pads[i], pads[j]], ry.OT.sos, [w],
                              [-0.5])
    half = RobotParameters().finger_half_thickness_m
    around = shape.radius_m + margin_m + half + PREGRASP_SLACK_M
    for finger in FINGERS:
        komo.addObjective(end, ry.FS.negDistance, [f"{finger}_tip_point", f"obj_{object_id}_axis"],
                          ry.OT.sos, [w], [-(around - 2 * POINT_RADIUS_M)])
        komo.addObjective(end, ry.FS.positionDiff, [f"{finger}_tip", f"obj_{object_id}"],
                          ry.OT.sos, [[0.0, 0.0, w]], [0.0, 0.0, GRIP_ABOVE_CENTRE_M])
    return komo, grip


def _phase_time(t: int) -> float:
    """KOMO's phase time of pbi's slice t (1..T): KOMO's path holds pbi's slices 1..T."""
    return t / SLICES_PER_PHASE


def build_place(ry: ModuleType, model: KinematicModel, belief: Belief, q0: np.ndarray,
                held_id: str, onto_id: str, margin_m: float = COLLISION_MARGIN_M
                ) -> tuple[Any, Problem]:
    """The KOMO problem of pbi's place (:func:`pbi.motion.problems.place_problem`, onto an
    object) in rai's own collision terms, and the object's target centre (3,).

    The belief holds ``held_id``. Collisions: the accumulated penetration of the swept
    world is zero from a quarter of the motion on, and before that no larger than at the start
    (the grasp's fingers sit inside the margin of the table). The held object hangs rigidly
    from the palm (a child frame of it: the palm's link); its shape leaves the accumulated
    collisions (``contact: 0``): its pairs with
    the world switch during the place, which rai's flags cannot say, so they are ``negDistance``
    inequalities on the grown shapes with pbi's windows (its start support from a quarter of
    the motion on, its target support during the first 80 %, the other objects all along).
    The rest is pbi's place as constraints: the object's centre at the target at T and 4 cm
    right above it at 80 %, right above it from then on, upright at T, zero final velocity;
    as costs with pbi's precisions: the hand's joints at their start (1e4) and the object
    upright (1e5) all along.
    """
    if belief.held_object != held_id:
        raise InputError("held object", f"the internal model does not hold {held_id!r}")
    problem = place_problem(model, belief, q0, held_id, onto_id)
    target = np.asarray(problem.info["target"], float)
    start_support = problem.info["start_support"]
    C = _rai_world(ry, Configuration(model, belief, q0), "accumulated", margin_m)
    body = f"obj_{held_id}"
    C.getFrame(body).setParent(C.getFrame("palm"), True)
    C.getFrame(f"{body}_col").setContact(0)
    at_start = float(C.coll_totalViolation())
    komo = ry.KOMO(C, float(PHASES), SLICES_PER_PHASE, 2, True)
    _common_objectives(ry, komo, model, held_id, margin_m, None)
    T = HORIZON
    lift, land = int(0.25 * T), int(PLACE_DESCENT_AT * T)
    # the grasp's fingers near the table are inside the margin at the start (pbi leaves such
    # pairs out for the first quarter): until then the penetration may stay what it was
    komo.addObjective([_phase_time(1), _phase_time(lift - 1)], ry.FS.accumulatedCollisions, [],
                      ry.OT.ineq, [COLLISION_SCALE], [at_start])
    komo.addObjective([_phase_time(lift), _phase_time(T)], ry.FS.accumulatedCollisions, [],
                      ry.OT.eq, [COLLISION_SCALE])
    for o in belief.objects:
        if o.id == held_id:
            continue
        times = [_phase_time(1), _phase_time(land - 1)] if o.id == onto_id else []
        if o.id == start_support:
            times = [_phase_time(lift), _phase_time(T)]
        komo.addObjective(times, ry.FS.negDistance, [f"{body}_col", f"obj_{o.id}_col"],
                          ry.OT.ineq, [COLLISION_SCALE])
    table_times = [_phase_time(lift), _phase_time(T)] if start_support == "table" else []
    komo.addObjective(table_times, ry.FS.negDistance, [f"{body}_col", "table"], ry.OT.ineq,
                      [COLLISION_SCALE])
    hand = [JOINTS[k] for k in HAND_JOINT_INDICES]
    q0 = np.asarray(q0, float)
    komo.addObjective([], ry.FS.qItself, hand, ry.OT.sos, [float(np.sqrt(1e4))],
                      q0[list(HAND_JOINT_INDICES)])
    xy = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    komo.addObjective([], ry.FS.vectorZ, [body], ry.OT.sos,
                      (float(np.sqrt(1e5)) * np.array(xy)).tolist())
    end = [float(PHASES)]
    komo.addObjective(end, ry.FS.position, [body], ry.OT.eq, [1e1], target)
    komo.addObjective([_phase_time(land)], ry.FS.position, [body], ry.OT.eq, [1e1],
                      target + [0.0, 0.0, PLACE_DESCENT_M])
    komo.addObjective([_phase_time(land + 1), _phase_time(T)], ry.FS.position, [body],
                      ry.OT.eq, (1e1 * np.array(xy)).tolist(), target)
    komo.addObjective(end, ry.FS.vectorZ, [body], ry.OT.eq, xy)
    komo.addObjective(end, ry.FS.qItself, [], ry.OT.eq, [1.0], [], order=1)
    return komo, problem


def _solve(ry: ModuleType, komo: Any, q0: np.ndarray, init: np.ndarray | None, t0: float,
           options: dict, what: str) -> KomoSolve:
    if init is not None:
        komo.initWithPath(np.ascontiguousarray(init[1:, :DOF]))
    solver = ry.NLP_Solver(komo.nlp(), verbose=0)
    solver.setOptions(**{"verbose": 0, **options})
    t1 = time.perf_counter()
    ret = solver.solve()
    t2 = time.perf_counter()
    path = np.vstack([np.asarray(q0, float)[None], komo.getPath()])
    log.info("KOMO %s: %s", what, ret)
    return KomoSolve(path, t2 - t0, t2 - t1, int(ret.evals), bool(ret.feasible),
                     float(ret.eq), float(ret.ineq), float(ret.sos))


def solve_reach(model: KinematicModel, belief: Belief, q0: np.ndarray, object_id: str,
                options: dict | None = None, warm_start: bool = True,
                collisions: str = "pairs") -> KomoSolve:
    """Build and solve the reach with KOMO, warm-started by pbi's own initial trajectory
    (:func:`pbi.motion.warm_start.initial_trajectory`; ``warm_start=False``: KOMO's own
    initialisation, the start posture held), timed like pbi's plan."""
    ry = import_robotic()
    if collisions not in COLLISIONS:
        raise InputError("collisions", f"expected one of {', '.join(COLLISIONS)}, got "
                                       f"{collisions!r}")
    t0 = time.perf_counter()
    init = (initial_trajectory(reach_problem(model, belief, q0, object_id)) if warm_start
            else None)
    komo, _ = build_komo(ry, model, belief, q0, object_id, collisions=collisions)
    return _solve(ry, komo, q0, init, t0, {**SOLVER_OPTIONS, **(options or {})},
                  f"reach {object_id} ({collisions})")


def solve_place(model: KinematicModel, belief: Belief, q0: np.ndarray, held_id: str,
                onto_id: str, options: dict | None = None, warm_start: bool = True
                ) -> KomoSolve:
    """Build and solve the place (:func:`build_place`) with KOMO from pbi's warm start of the
    place (or KOMO's own initialisation), timed like pbi's plan."""
    ry = import_robotic()
    t0 = time.perf_counter()
    komo, problem = build_place(ry, model, belief, q0, held_id, onto_id)
    init = initial_trajectory(problem) if warm_start else None
    return _solve(ry, komo, q0, init, t0, {**PLACE_SOLVER_OPTIONS, **(options or {})},
                  f"place {held_id} on {onto_id}")


def assess_path(model: KinematicModel, belief: Belief, path: np.ndarray, object_id: str,
                grip: np.ndarray) -> tuple[float, float, tuple[str, str]]:
    """(final error of the hand centre to ``grip``, smallest distance along ``path`` over pbi's
    collision pairs without the target object, that pair's geoms) on pbi's internal model, m:
    how :func:`pbi.motion.assessment.assess` measures pbi's reach."""
    g = model.object_geom(object_id)
    pairs = model.pairs([p for p in model.collision_pairs(belief.held_object) if g not in p])
    clearance, closest = np.inf, ("", "")
    c = Configuration(model, belief)
    for q in path:
        c.update(q)
        for p in c.proximities(pairs, 0.2, with_jacobians=False):
            if p.d < clearance:
                clearance, closest = p.d, p.names
    c.update(path[-1])
    err = float(np.linalg.norm(c.site_position("hand_centre") - grip))
    return err, float(clearance), closest


def end_conditions(model: KinematicModel, belief: Belief, path: np.ndarray, object_id: str,
                   tau_s: float = 0.01) -> dict:
    """The reach's end conditions at the last slice of a joint path (T+1, 14), measured on the
    internal model: the knuckle (rad), the hand axis' tilt from vertical (rad), |n_1 + n_2 +
    n_3| of the fingertip pads' normals, each fingertip's distance from the object's axis
    beyond pbi's target and height above the object's centre (m), the largest final joint
    speed (rad/s)."""
    c = Configuration(model, belief, path[-1])
    centre, _ = c.object_pose(object_id)
    shape = belief.shape(object_id)
    half = RobotParameters().finger_half_thickness_m
    around = shape.radius_m + COLLISION_MARGIN_M + half + PREGRASP_SLACK_M
    axis = c.site_rotation("hand_centre")[:, 2]
    normals = sum(c.site_rotation(f"{f}_dist_pad")[:, 0] for f in FINGERS)
    tips = [c.site_position(f"{f}_tip") for f in FINGERS]
    return {
        "knuckle_rad": round(float(path[-1, ARM_DOF]), 4),
        "hand_tilt_rad": round(float(np.arccos(min(1.0, abs(axis[2])))), 4),
        "pad_normal_sum": round(float(np.linalg.norm(normals)), 4),
        "tip_beyond_target_m": [round(float(np.hypot(*(p[:2] - centre[:2])) - around), 4)
                                for p in tips],
        "tip_height_m": [round(float(p[2] - centre[2]), 4) for p in tips],
        "final_speed_rad_s": round(float(np.abs(path[-1] - path[-2]).max() / tau_s), 5),
    }


def _solver_figures(solves: list[KomoSolve]) -> dict:
    first = solves[0]
    times = [s.time_s for s in solves]
    return {
        "time_s": round(statistics.median(times), 4),
        "time_s_all": [round(t, 4) for t in times],
        "solve_s": round(first.solve_s, 4),
        "evals": first.evals,
        "converged": first.feasible,
        "eq": round(first.eq, 6),
        "ineq": round(first.ineq, 6),
        "sos": round(first.sos, 4),
    }


def peer_figures(make_belief: Callable[[], Belief], q0: np.ndarray, object_id: str, repeats: int,
                 options: dict | None = None, ours: np.ndarray | None = None,
                 warm_start: bool = True, collisions: str = "pairs") -> dict:
    """A reach's figures in the ``komo`` object of ``pbi bench aico --peer komo``:
    ``repeats`` solves on fresh beliefs from ``make_belief()``; figures of the first
    (``time_s`` the median of all). ``ours``: pbi's planned joint path (T+1, 14), whose end
    conditions are reported beside KOMO's (``end``, ``ours_end``)."""
    belief = make_belief()
    model = KinematicModel(belief.objects)
    solves = [solve_reach(model, make_belief(), q0, object_id, options, warm_start, collisions)
              for _ in range(max(repeats, 1))]
    first = solves[0]
    centre = belief.object_pose(object_id)[0]
    grip = centre + np.array([0.0, 0.0, GRIP_ABOVE_CENTRE_M])
    err, clearance, closest = assess_path(model, belief, first.path, object_id, grip)
    out = {
        "problem": f"reach {object_id}",
        "collisions": collisions,
        "init": "pbi warm start" if warm_start else "KOMO's own (the start held)",
        **_solver_figures(solves),
        "min_clearance_m": round(clearance, 5),
        "final_error_m": round(err, 5),
        "closest_pair": list(closest),
        "slices": f"{PHASES} phases x {SLICES_PER_PHASE} slices, tau = 0.01 s",
        "end": end_conditions(model, belief, first.path, object_id),
    }
    if ours is not None:
        out["ours_end"] = end_conditions(model, belief, ours, object_id)
    return out


@dataclass(frozen=True)
class _PathResult:
    """A joint path in the shape :func:`pbi.motion.assessment.assess` reads an AICO result."""
    b: np.ndarray
    converged: bool = True
    stop_reason: str = ""


def place_figures(make_belief: Callable[[], Belief], q0: np.ndarray, held_id: str, onto_id: str,
                  repeats: int, options: dict | None = None, warm_start: bool = True) -> dict:
    """A place's figures in the ``komo`` object: ``repeats`` solves of :func:`build_place` on
    fresh beliefs from ``make_belief()`` (each holding ``held_id``); the first solve's path
    measured by pbi's own assessment of a place (:func:`pbi.motion.assessment.assess`: final
    error of the object's centre, clearance over the place's pairs and windows, tilt, the
    descent's sideways offset)."""
    belief = make_belief()
    model = KinematicModel(belief.objects)
    solves = [solve_place(model, make_belief(), q0, held_id, onto_id, options, warm_start)
              for _ in range(max(repeats, 1))]
    report = assess(place_problem(model, belief, q0, held_id, onto_id),
                    _PathResult(solves[0].path))
    return {
        "problem": f"place {held_id} on {onto_id}",
        "collisions": "accumulated (the held object's pairs: negDistance)",
        "init": "pbi warm start" if warm_start else "KOMO's own (the start held)",
        **_solver_figures(solves),
        "min_clearance_m": round(report.min_clearance_m, 5),
        "final_error_m": round(report.final_error_m, 5),
        "max_tilt_rad": round(report.max_tilt_rad, 5),
        "descent_offset_m": round(report.descent_offset_m, 5),
        "slices": f"{PHASES} phases x {SLICES_PER_PHASE} slices, tau = 0.01 s",
    }
