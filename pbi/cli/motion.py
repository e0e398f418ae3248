"""``pbi motion plan``: AICO reach/pre-grasp (and place) plans on the paper's internal model."""

from __future__ import annotations

import argparse
import json

from pbi.belief.configuration import Configuration
from pbi.belief.kinematic_model import KinematicModel
from pbi.control.tasks import CollisionCost
from pbi.errors import InputError
from pbi.motion.anytime import AnytimePlan
from pbi.motion.plan_data import sweep_costs
from pbi.motion.planner import Plan, grasp_posture, plan_place, plan_reach
from pbi.motion.plots import plan_figure, render_posture
from pbi.robot.description import DOF, HOME_Q
from pbi.sim.scene_belief import belief_from_scene
from pbi.world.scene import load_scene


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("motion", help="trajectory optimisation (AICO)")
    msub = p.add_subparsers(dest="motion_command", metavar="SUBCOMMAND")
    msub.required = True
    pl = msub.add_parser("plan", help="plan a reach/pre-grasp of an object (and a place)")
    pl.add_argument("--scenario", required=True, help="scene file or packaged scenario name")
    pl.add_argument("--object", required=True, help="id of the object to reach")
    pl.add_argument("--place-on", help="then place it onto this object")
    pl.add_argument("--plot", help="write the figure (cost against time, postures) as PNG")
    pl.add_argument("--horizon", type=int, default=400, help="time slices T (default 400)")
    pl.add_argument("--json", action="store_true", help="print one JSON object")
    pl.set_defaults(func=cmd_plan)


def _summary(plan: Plan | AnytimePlan) -> dict:
    r, rep = plan.result, plan.report
    return {
        "problem": plan.problem.name,
        "converged": rep.converged,
        "reason": rep.reason,
        "stop_reason": r.stop_reason,
        "sweeps": len(r.sweeps),
        "time_s": round(plan.time_s, 4),
        "aico_s": round(r.wall_s, 4),
        "cost": round(r.cost, 6),
        "final_error_m": round(rep.final_error_m, 5),
        "min_clearance_m": round(rep.min_clearance_m, 5),
        "max_tilt_rad": round(rep.max_tilt_rad, 5),
        "sweep_costs": sweep_costs(r),
    }


def cmd_plan(args: argparse.Namespace) -> int:
    if args.horizon < 10:
        raise InputError("--horizon", f"expected at least 10 slices, got {args.horizon}")
    scene = load_scene(args.scenario)
    ids = scene.ids
    for name, oid in (("--object", args.object), ("--place-on", args.place_on)):
        if oid is not None and oid not in ids:
            raise InputError(name, f"unknown object id {oid!r} (objects: {', '.join(ids)})")
    if args.place_on == args.object:
        raise InputError("--place-on", "cannot place an object onto itself")
    belief = belief_from_scene(scene)
    model = KinematicModel(belief.objects)
    reach = plan_reach(model, belief, HOME_Q, args.object, args.horizon)
    plans = [("reach " + args.object, reach)]
    if args.place_on:
        q = grasp_posture(reach.result.b[-1, :DOF])
        plans.append((f"place {args.object} on {args.place_on}",
                      plan_place(model, belief, q, args.object, args.place_on, args.horizon)))
    out = {"scenario": args.scenario, "plans": [_summary(p) for _, p in plans]}
    if args.plot:

        rows = []
        for label, p in plans:
            pairs = model.collision_pairs(belief.held_object)
            margin = min(st.task.margin_m for st in p.problem.tasks
                         if isinstance(st.task, CollisionCost))
            b = p.result.b
            look = p.problem.info["target"]
            rows.append({"label": label, "result": p.result,
                         "start": render_posture(Configuration(model, belief, b[0, :DOF]),
                                                 pairs, margin, lookat=look),
                         "end": render_posture(Configuration(model, belief, b[-1, :DOF]),
                                               pairs, margin, lookat=look)})
        out["plot"] = str(plan_figure(args.plot, rows))
    if args.json:
        print(json.dumps(out))
    else:
        for s in out["plans"]:
            state = "converged" if s["converged"] else f"NOT converged ({s['reason']})"
            print(f"{s['problem']}: {state}; {s['sweeps']} sweeps in {s['time_s']} s, cost "
                  f"{s['cost']:.4g}, final error {s['final_error_m'] * 100:.2f} cm, min "
                  f"clearance {s['min_clearance_m'] * 100:.2f} cm")
        if "plot" in out:
            print(f"wrote {out['plot']}")
    return 0 if all(s["converged"] for s in out["plans"]) else 1
