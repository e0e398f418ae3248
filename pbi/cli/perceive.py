"""``pbi perceive``: look at a scene through the robot's stereo camera and write the relational
state it implies (and, optionally, the overlay picture)."""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

from pbi.belief.belief import Belief, ObjectShape
from pbi.belief.configuration import Configuration
from pbi.belief.kinematic_model import KinematicModel
from pbi.errors import InputError
from pbi.files import write_json_atomic
from pbi.perception.enrollment import enroll
from pbi.perception.fusion import fuse
from pbi.perception.models import load_database
from pbi.perception.overlay import overlay_image, save_png
from pbi.perception.perceiver import StereoPerception
from pbi.robot.description import VIEW_POSTURE_Q
from pbi.symbols.abstraction import beliefs, fingertip_positions, relational_state
from pbi.world.scene import load_scene
from pbi.world.sim_robot import SimConfig, SimRobot
from pbi.world.studio import PhotoStudio


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("perceive", help="perceive a scene with the stereo camera and write its "
                                        "relational state (JSON)")
    p.add_argument("--scenario", required=True, help="scene file or packaged scenario name")
    p.add_argument("--out", required=True, help="relational state to write (.json)")
    p.add_argument("--overlay", help="also write the matched keypoints and labels (.png)")
    p.add_argument("--db", help="vision database from `pbi vision enroll` (default: enroll the "
                                "scene's objects first)")
    p.add_argument("--frames", type=int, default=1,
                   help="stereo frames to fuse, taken at the camera's rate (default 1)")
    p.set_defaults(func=cmd_perceive)


def write_json(obj: Any, path: str | os.PathLike) -> None:
    """Write one JSON object (and a newline) atomically."""
    write_json_atomic(path, obj, indent=None)


def cmd_perceive(args: argparse.Namespace) -> int:
    if args.frames < 1:
        raise InputError("--frames", f"expected at least 1, got {args.frames}")
    scene = load_scene(args.scenario)
    if args.db:
        db = load_database(args.db)
        db.check_covers(scene.objects, args.db)
    else:
        print("enrolling the scene's objects (use --db to reuse a database)", file=sys.stderr)
        db = enroll(scene.objects, PhotoStudio())
    perception = StereoPerception(db)
    robot = SimRobot(scene, SimConfig(initial_q=tuple(VIEW_POSTURE_Q)))
    try:
        percepts = []
        period_steps = int(round(1.0 / robot.config.camera_rate_hz / 0.01)) + 1
        for k in range(args.frames):
            if k:
                for _ in range(period_steps):
                    robot.step()
            frame = robot.capture_stereo()
            percepts.append(perception.perceive(frame))
        joints = robot.read_joints()
        tactile = robot.read_tactile()
    finally:
        robot.close()
    fused = fuse(percepts)
    shapes = [ObjectShape(o.id, o.radius_m, o.height_m) for o in scene.objects]
    measured = Configuration(KinematicModel(shapes), Belief(shapes), joints.q)
    state = relational_state(beliefs(scene.objects, fused), tactile.scalars,
                             fingertip_positions(measured))
    write_json(state, args.out)
    seen = [f.id for f in fused]
    missing = [i for i in db.ids if i not in seen and i in scene.ids]
    print(f"seen: {', '.join(seen) or '-'}; not seen: {', '.join(missing) or '-'}")
    print(f"wrote {args.out}")
    if args.overlay:
        last = percepts[-1]
        save_png(overlay_image(frame.left, frame.right, last, {o.id: o for o in scene.objects}),
                 args.overlay)
        print(f"wrote {args.overlay}")
    return 0
