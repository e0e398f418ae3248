"""``pbi control reach``: drive the simulated robot's hand centre to a target with Eq. 8."""

from __future__ import annotations

import argparse
import json
from typing import Any

import numpy as np

from pbi.belief.kinematic_model import KinematicModel
from pbi.control.reach import reach
from pbi.control.runner import trajectory_clearance
from pbi.errors import InputError
from pbi.sim.scene_belief import belief_from_scene
from pbi.world.scene import load_scene
from pbi.world.sim_robot import SimRobot
from pbi.world.video import VideoRecorder


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("control", help="the multi-task controller (Eq. 8) on the simulated robot")
    csub = p.add_subparsers(dest="control_command", metavar="SUBCOMMAND")
    csub.required = True
    r = csub.add_parser("reach", help="reach a hand-centre target, keeping COL and LIM")
    r.add_argument("--scenario", required=True, help="scene file or packaged scenario name")
    r.add_argument("--target", required=True, help="hand-centre target X,Y,Z in metres (world)")
    r.add_argument("--timeout", type=float, default=5.0, help="simulated seconds (default 5)")
    r.add_argument("--video", help="write an MP4 of the overview camera")
    r.add_argument("--seed", type=int, default=0, help="simulation seed (default 0)")
    r.add_argument("--json", action="store_true", help="print one JSON object")
    r.set_defaults(func=cmd_reach)


def parse_target(text: str) -> tuple[float, float, float]:
    parts = text.split(",")
    try:
        values = tuple(float(v) for v in parts)
    except ValueError:
        values = ()
    if len(values) != 3:
        raise InputError("--target", f"expected three numbers X,Y,Z in metres, got {text!r}")
    return values


def cmd_reach(args: argparse.Namespace) -> int:
    target = parse_target(args.target)
    if args.timeout <= 0:
        raise InputError("--timeout", f"expected a positive number of seconds, got {args.timeout}")
    scene = load_scene(args.scenario)
    robot = SimRobot(scene, seed=args.seed)
    recorder = None
    if args.video:

        recorder = VideoRecorder("overview", fps=25)
        robot.step_callbacks.append(recorder)
    try:
        belief = belief_from_scene(scene)
        model = KinematicModel(belief.objects)
        res = reach(robot, model, belief, target, timeout_s=args.timeout)
        log = res.log
        limits = robot.joint_limits
        out: dict[str, Any] = {
            "target": list(target),
            "reached": res.reached,
            "final_error_m": round(res.final_error_m, 5),
            "simulated_s": round(float(log.time_s[-1]), 3),
            "min_clearance_m": round(trajectory_clearance(
                model, belief, log.q, model.collision_pairs(belief.held_object)), 5),
            # 1 mrad of slack: the knuckle rests on its lower stop (0) in the physics
            "limits_crossed": bool(np.any(log.q < limits[:, 0] - 1e-3)
                                   or np.any(log.q > limits[:, 1] + 1e-3)),
            "step_ms_median": round(float(np.median(log.step_ms)), 4),
            "commands": robot.command_report(),
        }
        if recorder is not None:
            out["video"] = str(recorder.save(args.video))
    finally:
        robot.close()
    if args.json:
        print(json.dumps(out))
    else:
        state = "reached" if res.reached else "not reached"
        print(f"{state}: error {out['final_error_m'] * 100:.2f} cm after {out['simulated_s']} s "
              f"(min clearance {out['min_clearance_m'] * 100:.1f} cm, "
              f"step {out['step_ms_median']} ms median)")
        if "video" in out:
            print(f"wrote {out['video']}")
    return 0 if res.reached else 1
