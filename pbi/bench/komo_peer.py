"""KOMO (the rai library, PyPI ``robotic``) solving pbi's reach/pre-grasp, as a benchmark peer.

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

KOMO starts from pbi's warm start (:func:`pbi.motion.problems.initial_trajectory`, the same
joint path AICO starts from) and its ``time_s`` includes computing it, as pbi's does. Collisions
are one ``negDistance`` inequality per pbi pair and slice (198 x 400 on the paper scene), not
KOMO's ``accumulatedCollisions``: that feature counts rai's own collidable pairs, set by the
``contact`` flags (a superset of pbi's that no setting of the flags reproduces; it includes
neighbouring shapes of the hand that always touch), it has no margin, and rai's FCL broadphase
rejects the ``cylinder`` shapes (``CHECK failed: shape->_mesh->isCvx``).
"""

from __future__ import annotations

import logging
import os
import statistics
import tempfile
import time
from dataclasses import dataclass

import numpy as np

from pbi.belief.internal_model import InternalModel
from pbi.bench import komo_export
from pbi.control.eq8 import ControlParameters
from pbi.control.tasks import COLLISION_MARGIN_M, LIMIT_MARGIN_RAD
from pbi.errors import InputError
from pbi.motion.problems import (
    GRIP_ABOVE_CENTRE_M,
    GRIP_KNUCKLE_RAD,
    HORIZON,
    PREGRASP_SLACK_M,
    initial_trajectory,
    reach_problem,
)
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
INSTALL_HINT = ("needs the optional package 'robotic' (rai's KOMO, with Debian's liblapack3): "
                "run `make setup-komo` (pip install -e '.[komo]')")


def import_robotic():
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


def _configuration(ry, model: InternalModel, object_id: str, q0: np.ndarray):
    text = komo_export.to_text(komo_export.world_frames(model))
    with tempfile.TemporaryDirectory(prefix="pbi_komo_") as d:
        path = os.path.join(d, "world.g")
        with open(path, "w") as f:
            f.write(text)
        C = ry.Config()
        C.addFile(path)
    C.setJointState(np.asarray(q0, float), list(JOINTS))
    shape = next(o for o in model.objects if o.id == object_id)
    C.addFrame(f"obj_{object_id}_axis", f"obj_{object_id}").setShape(
        ry.ST.capsule, [shape.height_m, POINT_RADIUS_M])
    for finger in FINGERS:
        C.addFrame(f"{finger}_tip_point", f"{finger}_tip").setShape(ry.ST.sphere,
                                                                    [POINT_RADIUS_M])
    return C, shape


def build_komo(ry, model: InternalModel, q0: np.ndarray, object_id: str,
               margin_m: float = COLLISION_MARGIN_M):
    """The KOMO problem of the reach (see the module docstring) and the grip point (3,)."""
    model.object_geom(object_id)  # an unknown id is an InputError naming it
    C, shape = _configuration(ry, model, object_id, q0)
    centre, _ = model.object_pose(object_id)
    grip = centre + np.array([0.0, 0.0, GRIP_ABOVE_CENTRE_M])
    komo = ry.KOMO(C, float(PHASES), SLICES_PER_PHASE, 2, False)
    komo.addControlObjective([], 2, float(np.sqrt(H_RATE)))
    for a, b in model.collision_pairs():
        komo.addObjective([], ry.FS.negDistance, [model.geom_name(a), model.geom_name(b)],
                          ry.OT.ineq, [1e1], [-margin_m])
    lim = model.limits[list(LIMITED_JOINTS)]
    names = [JOINTS[k] for k in LIMITED_JOINTS]
    komo.addObjective([], ry.FS.qItself, names, ry.OT.ineq, [1.0], lim[:, 1] - LIMIT_MARGIN_RAD)
    komo.addObjective([], ry.FS.qItself, names, ry.OT.ineq, [-1.0], lim[:, 0] + LIMIT_MARGIN_RAD)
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


def solve_reach(model: InternalModel, q0: np.ndarray, object_id: str,
                options: dict | None = None, warm_start: bool = True) -> KomoSolve:
    """Build and solve the reach with KOMO, warm-started by pbi's own initial trajectory
    (:func:`pbi.motion.problems.initial_trajectory`; ``warm_start=False``: KOMO's own
    initialisation, the start posture held), timed like pbi's plan."""
    ry = import_robotic()
    t0 = time.perf_counter()
    if warm_start:
        init = initial_trajectory(reach_problem(model, q0, object_id))
    komo, _ = build_komo(ry, model, q0, object_id)
    if warm_start:
        komo.initWithPath(np.ascontiguousarray(init[1:, :DOF]))
    solver = ry.NLP_Solver(komo.nlp(), verbose=0)
    solver.setOptions(**{"verbose": 0, **SOLVER_OPTIONS, **(options or {})})
    t1 = time.perf_counter()
    ret = solver.solve()
    t2 = time.perf_counter()
    path = np.vstack([np.asarray(q0, float)[None], komo.getPath()])
    log.info("KOMO reach %s: %s", object_id, ret)
    return KomoSolve(path, t2 - t0, t2 - t1, int(ret.evals), bool(ret.feasible),
                     float(ret.eq), float(ret.ineq), float(ret.sos))


def assess_path(model: InternalModel, path: np.ndarray, object_id: str,
                grip: np.ndarray) -> tuple[float, float, tuple[str, str]]:
    """(final error of the hand centre to ``grip``, smallest distance along ``path`` over pbi's
    collision pairs without the target object, that pair's geoms) on pbi's internal model, m:
    how :func:`pbi.motion.problems.assess` measures pbi's reach."""
    g = model.object_geom(object_id)
    pairs = [p for p in model.collision_pairs() if g not in p]
    clearance, closest = np.inf, ("", "")
    for q in path:
        model.set_q(q)
        for p in model.proximities(pairs, 0.2, with_jacobians=False):
            if p.d < clearance:
                clearance, closest = p.d, p.names
    model.set_q(path[-1])
    err = float(np.linalg.norm(model.site_pos("hand_centre") - grip))
    return err, float(clearance), closest


def end_conditions(model: InternalModel, path: np.ndarray, object_id: str,
                   tau_s: float = 0.01) -> dict:
    """The reach's end conditions at the last slice of a joint path (T+1, 14), measured on the
    internal model: the knuckle (rad), the hand axis' tilt from vertical (rad), |n_1 + n_2 +
    n_3| of the fingertip pads' normals, each fingertip's distance from the object's axis
    beyond pbi's target and height above the object's centre (m), the largest final joint
    speed (rad/s)."""
    model.set_q(path[-1])
    centre, _ = model.object_pose(object_id)
    shape = next(o for o in model.objects if o.id == object_id)
    half = RobotParameters().finger_half_thickness_m
    around = shape.radius_m + COLLISION_MARGIN_M + half + PREGRASP_SLACK_M
    axis = model.site_xmat("hand_centre")[:, 2]
    normals = sum(model.site_xmat(f"{f}_dist_pad")[:, 0] for f in FINGERS)
    tips = [model.site_pos(f"{f}_tip") for f in FINGERS]
    return {
        "knuckle_rad": round(float(path[-1, ARM_DOF]), 4),
        "hand_tilt_rad": round(float(np.arccos(min(1.0, abs(axis[2])))), 4),
        "pad_normal_sum": round(float(np.linalg.norm(normals)), 4),
        "tip_beyond_target_m": [round(float(np.hypot(*(p[:2] - centre[:2])) - around), 4)
                                for p in tips],
        "tip_height_m": [round(float(p[2] - centre[2]), 4) for p in tips],
        "final_speed_rad_s": round(float(np.abs(path[-1] - path[-2]).max() / tau_s), 5),
    }


def peer_figures(make_model, q0: np.ndarray, object_id: str, repeats: int,
                 options: dict | None = None, ours: np.ndarray | None = None,
                 warm_start: bool = True) -> dict:
    """The ``komo`` object of ``pbi bench aico --peer komo``: ``repeats`` solves on fresh
    internal models from ``make_model()``; figures of the first (KOMO is deterministic).
    ``ours``: pbi's planned joint path (T+1, 14), whose end conditions are reported beside
    KOMO's (``end``, ``ours_end``)."""
    solves = [solve_reach(make_model(), q0, object_id, options, warm_start)
              for _ in range(max(repeats, 1))]
    first = solves[0]
    model = make_model()
    centre, _ = model.object_pose(object_id)
    grip = centre + np.array([0.0, 0.0, GRIP_ABOVE_CENTRE_M])
    err, clearance, closest = assess_path(model, first.path, object_id, grip)
    times = [s.time_s for s in solves]
    out = {
        "time_s": round(statistics.median(times), 4),
        "time_s_all": [round(t, 4) for t in times],
        "solve_s": round(first.solve_s, 4),
        "evals": first.evals,
        "min_clearance_m": round(clearance, 5),
        "final_error_m": round(err, 5),
        "converged": first.feasible,
        "eq": round(first.eq, 6),
        "ineq": round(first.ineq, 6),
        "sos": round(first.sos, 4),
        "closest_pair": list(closest),
        "slices": f"{PHASES} phases x {SLICES_PER_PHASE} slices, tau = 0.01 s",
        "end": end_conditions(model, first.path, object_id),
    }
    if ours is not None:
        out["ours_end"] = end_conditions(model, ours, object_id)
    return out
