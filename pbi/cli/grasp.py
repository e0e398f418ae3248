"""``pbi grasp``: one grab (and optionally a puton) in simulation, with the tactile figure."""

from __future__ import annotations

import argparse
import json

from pbi.belief.kinematic_model import KinematicModel
from pbi.errors import InputError
from pbi.grasp.plots import plot_closing
from pbi.grasp.routines import MotorParameters, MotorResult, grab, puton
from pbi.robot.description import TABLE
from pbi.sim.scene_belief import belief_from_scene
from pbi.world.scene import load_scene
from pbi.world.sim_robot import SimRobot
from pbi.world.video import VideoRecorder


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("grasp", help="grab an object (and put it on another) in simulation")
    p.add_argument("--scenario", required=True, help="scene file or packaged scenario name")
    p.add_argument("--object", required=True, help="id of the object to grab")
    p.add_argument("--place-on", help="then put it on this object, or 't' for the table")
    p.add_argument("--plot", help="write the fingertip tactile signals (closing) as PNG")
    p.add_argument("--video", help="write a video of the run (MP4)")
    p.add_argument("--seed", type=int, default=0, help="random seed of the simulation")
    p.add_argument("--one-shot", action="store_true",
                   help="plan each reach and place in one shot before moving (default: anytime "
                        "plans, the arm starts on the first window while the rest is refined)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=cmd_grasp)


def result_summary(result: MotorResult) -> dict:
    return {"action": result.action, "success": result.success, "reason": result.reason,
            "compute_s": round(result.compute_s, 3), "execution_s": round(result.execution_s, 3),
            **result.details}


def cmd_grasp(args: argparse.Namespace) -> int:
    scene = load_scene(args.scenario)
    if args.object not in scene.ids:
        raise InputError("--object", f"unknown object id {args.object!r} (objects: "
                                     f"{', '.join(scene.ids)})")
    if args.place_on is not None and args.place_on not in scene.ids + (TABLE,):
        raise InputError("--place-on", f"unknown object id {args.place_on!r} (objects: "
                                       f"{', '.join(scene.ids)}, or t for the table)")
    if args.place_on == args.object:
        raise InputError("--place-on", "cannot put an object on itself")
    robot = SimRobot(scene, seed=args.seed)
    recorder = None
    if args.video:
        recorder = VideoRecorder()
        robot.step_callbacks.append(recorder)
    belief = belief_from_scene(scene)
    model = KinematicModel(belief.objects)
    params = MotorParameters(anytime=not args.one_shot)
    out: dict = {"scenario": args.scenario, "results": []}
    try:
        g = grab(robot, model, belief, args.object, params)
        out["results"].append(result_summary(g))
        u = None
        if args.place_on and g.success:
            u = puton(robot, model, belief, args.place_on, params)
            out["results"].append(result_summary(u))
        if args.plot and g.tactile is not None:
            plot_closing(g.tactile, params.tactile.tip_target, args.plot,
                         release=u.tactile if u is not None else None,
                         title=f"closing on {args.object}: fingertip tactile signals")
            out["plot"] = args.plot
        if recorder is not None:
            out["video"] = str(recorder.save(args.video))
    finally:
        robot.close()
    if args.json:
        print(json.dumps(out))
    else:
        for r in out["results"]:
            status = "ok" if r["success"] else f"failed ({r['reason']})"
            print(f"{r['action']}: {status}, planning {r['compute_s']} s, "
                  f"motion {r['execution_s']} s simulated")
    return 0 if all(r["success"] for r in out["results"]) else 1
