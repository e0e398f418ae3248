"""AICO: reach/pre-grasp and place plans in the paper scene (time, sweeps, cost, clearance).

For each problem, ``time_s`` is the median over ``--repeats`` (5) solves to convergence of the
planning — warm start by inverse kinematics plus the AICO sweeps, not the assessment of the
result (``aico_s``: the sweeps alone, first solve) — on the internal
model of the paper scene (objects at the scene file's nominal poses), T = 400, tau = 0.01 s:

- ``reach``: reach and pre-grasp r2 (alone on its pile) from the home posture;
- ``place``: r2 grasped at the end of that reach, placed onto r1 (the top of the g1+r1 pile).

``sweeps``, ``cost`` (the last accepted sweep's), ``final_error_m``, ``min_clearance_m`` (over
the trajectory, excluding the target object for reach, and for place the held object's contact
with its support at the start and at the end, see :func:`pbi.motion.problems.assess`) and
``converged`` come from the first solve (all solves are identical: AICO is deterministic).

``--peer komo`` adds ``komo``: the same reach solved by KOMO (rai's ``robotic``, an optional
extra: ``make setup-komo``) in the same run, measured on the same internal model, and its
``ratio`` (ours / theirs ``time_s``); see :mod:`pbi.bench.komo_peer`.
"""

from __future__ import annotations

import statistics

from pbi.control.prior import internal_model_from_scene
from pbi.motion.planner import grasp_posture, plan_place, plan_reach
from pbi.world import robot_model as rm
from pbi.world.scene import PAPER_SCENE, load_scene


def add_arguments(parser) -> None:
    parser.add_argument("--repeats", type=int, default=5, help="solves per problem (default 5)")
    parser.add_argument("--object", default="r2", help="object to reach (default r2)")
    parser.add_argument("--place-on", default="r1", help="pile top to place on (default r1)")
    parser.add_argument("--peer", choices=["komo"], default=None,
                        help="also solve the reach with a peer optimiser (komo: rai's KOMO, "
                             "needs `make setup-komo`)")


def _figures(plan, times) -> dict:
    r, rep = plan.result, plan.report
    return {
        "time_s": round(statistics.median(times), 4),
        "time_s_all": [round(t, 4) for t in times],
        "aico_s": round(r.wall_s, 4),
        "sweeps": len(r.sweeps),
        "cost": round(r.cost, 6),
        "min_clearance_m": round(rep.min_clearance_m, 5),
        "final_error_m": round(rep.final_error_m, 5),
        "max_tilt_rad": round(rep.max_tilt_rad, 5),
        "converged": rep.converged,
        "reason": rep.reason,
    }


def run(args) -> dict:
    scene = load_scene(PAPER_SCENE)
    if getattr(args, "peer", None) == "komo":
        from pbi.bench import komo_peer

        komo_peer.import_robotic()  # fail before the benchmark runs, not after
    reach_times, place_times = [], []
    first_reach = first_place = None
    for _ in range(max(args.repeats, 1)):
        model = internal_model_from_scene(scene)
        reach = plan_reach(model, rm.HOME_Q, args.object)
        reach_times.append(reach.time_s)
        q = grasp_posture(reach.result.b[-1, :rm.DOF])
        model.set_q(q)
        model.grasp_object(args.object)
        place = plan_place(model, q, args.object, args.place_on)
        place_times.append(place.time_s)
        if first_reach is None:
            first_reach, first_place = reach, place
    out = {"reach": _figures(first_reach, reach_times),
           "place": _figures(first_place, place_times),
           "horizon": first_reach.problem.T}
    if getattr(args, "peer", None) == "komo":
        komo = komo_peer.peer_figures(lambda: internal_model_from_scene(scene), rm.HOME_Q,
                                      args.object, args.repeats,
                                      ours=first_reach.result.b[:, :rm.DOF])
        komo["ratio"] = round(out["reach"]["time_s"] / komo["time_s"], 5)
        out["komo"] = komo
    return out
