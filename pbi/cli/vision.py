"""``pbi vision enroll``: render sample views of a scene's objects and save their keypoint
database."""

from __future__ import annotations

import argparse
import time

from pbi.errors import InputError
from pbi.perception.enrollment import EnrollmentSettings, enroll
from pbi.perception.models import save_database
from pbi.world.scene import load_scene
from pbi.world.studio import PhotoStudio


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("vision", help="stereo perception: enroll object models")
    vsub = p.add_subparsers(dest="vision_command", metavar="SUBCOMMAND")
    vsub.required = True
    e = vsub.add_parser("enroll", help="render sample views of every object of a scene and "
                                       "save their SIFT descriptors (.npz)")
    e.add_argument("--scenario", required=True, help="scene file or packaged scenario name")
    e.add_argument("--out", required=True, help="database file to write (.npz)")
    e.add_argument("--yaw-steps", type=int, default=12,
                   help="views around each object per elevation and distance (default 12)")
    e.set_defaults(func=cmd_enroll)


def cmd_enroll(args: argparse.Namespace) -> int:
    if args.yaw_steps < 1:
        raise InputError("--yaw-steps", f"expected at least 1, got {args.yaw_steps}")
    scene = load_scene(args.scenario)
    t0 = time.perf_counter()
    db = enroll(scene.objects, PhotoStudio(), EnrollmentSettings(yaw_steps=args.yaw_steps))
    save_database(db, args.out)
    counts = ", ".join(f"{k} {v}" for k, v in db.counts().items())
    print(f"wrote {args.out}: {len(db.desc)} descriptors of {len(db.objects)} objects "
          f"({counts}) in {time.perf_counter() - t0:.1f} s")
    return 0
