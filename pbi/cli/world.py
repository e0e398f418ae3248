"""``pbi world ...``: facts about the robot, rendering scenes, random scene files."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import imageio.v3 as iio
import mujoco

from pbi.cli.flags import naming_flags
from pbi.errors import InputError
from pbi.robot.description import ARM_DOF, DOF, HAND_DOF, JOINTS, SEGMENTS, TACTILE_SHAPE
from pbi.robot.workcell import VIEWS
from pbi.world.camera import stereo_calibration
from pbi.world.model import WorldModel, world_mjcf
from pbi.world.scene import load_scene, random_scene, save_scene
from pbi.world.sim_robot import SimRobot


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("world", help="the simulated robot and its scenes")
    wsub = p.add_subparsers(dest="world_command", metavar="SUBCOMMAND")
    wsub.required = True

    info = wsub.add_parser("info", help="degrees of freedom, joint limits, sensors, camera")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    info.set_defaults(func=cmd_info)

    render = wsub.add_parser("render", help="render a scene: left/right eye and an overview")
    render.add_argument("--scenario", required=True, help="scene file or packaged scenario name")
    render.add_argument("--out", required=True, help="output folder")
    render.set_defaults(func=cmd_render)

    rnd = wsub.add_parser("random", help="write a random valid scene file")
    rnd.add_argument("--objects", type=int, required=True, help="number of objects (1..12)")
    rnd.add_argument("--seed", type=int, required=True, help="random seed")
    rnd.add_argument("--max-height", type=int, default=3, help="tallest pile (default 3)")
    rnd.add_argument("--out", required=True, help="scene file to write (.yaml)")
    rnd.set_defaults(func=cmd_random)

    mjcf = wsub.add_parser("mjcf", help="print the generated MJCF of a scene (or the robot)")
    mjcf.add_argument("--scenario", help="scene file or packaged scenario name; without it, "
                                         "the robot and table only")
    mjcf.set_defaults(func=cmd_mjcf)


def world_info() -> dict:
    wm = WorldModel(None)
    data = mujoco.MjData(wm.model)
    mujoco.mj_forward(wm.model, data)
    rig = wm.rig
    cal = stereo_calibration(wm.model, data, rig.width, rig.height)
    lim = wm.limits
    return {
        "dof": DOF,
        "arm_dof": ARM_DOF,
        "hand_dof": HAND_DOF,
        "joints": [{"name": n, "lower_rad": round(float(lim[k, 0]), 6),
                    "upper_rad": round(float(lim[k, 1]), 6)} for k, n in enumerate(JOINTS)],
        "tactile": {"arrays": len(SEGMENTS), "shape": list(TACTILE_SHAPE),
                    "segments": list(SEGMENTS), "cell_unit": "MPa",
                    "scalar": "y_i = (sum of cells)^0.7"},
        "camera": {"width": rig.width, "height": rig.height,
                   "baseline_m": round(cal.baseline_m, 6),
                   "fx": round(float(cal.left.K[0, 0]), 4),
                   "fy": round(float(cal.left.K[1, 1]), 4),
                   "cx": round(float(cal.left.K[0, 2]), 4),
                   "cy": round(float(cal.left.K[1, 2]), 4)},
        "control": {"arm_rate_hz": 100, "hand_rate_hz": 10, "timestep_s": wm.model.opt.timestep},
        "ptu": {"pan_limits_rad": list(wm.ptu.pan_limits_rad),
                "tilt_limits_rad": list(wm.ptu.tilt_limits_rad),
                "max_speed_rad_s": wm.ptu.max_speed_rad_s,
                "acceleration_rad_s2": wm.ptu.acceleration_rad_s2,
                "command_latency_s": wm.ptu.command_latency_s,
                "reading_latency_s": wm.ptu.reading_latency_s,
                "resolution_rad": wm.ptu.resolution_rad,
                "views": {k: list(v) for k, v in VIEWS.items()}},
    }


def cmd_info(args: argparse.Namespace) -> int:
    info = world_info()
    if args.json:
        print(json.dumps(info))
        return 0
    print(f"degrees of freedom: {info['dof']} (arm {info['arm_dof']}, hand {info['hand_dof']})")
    for j in info["joints"]:
        print(f"  {j['name']:<8} [{j['lower_rad']:+.3f}, {j['upper_rad']:+.3f}] rad")
    t, c = info["tactile"], info["camera"]
    print(f"tactile: {t['arrays']} arrays of {t['shape'][0]}x{t['shape'][1]} cells "
          f"({t['cell_unit']})")
    print(f"stereo camera: {c['width']}x{c['height']} per eye, baseline {c['baseline_m']} m, "
          f"fx {c['fx']} px")
    u = info["ptu"]
    print(f"pan-tilt unit: pan {u['pan_limits_rad']} rad, tilt {u['tilt_limits_rad']} rad, "
          f"{u['max_speed_rad_s']} rad/s, views {', '.join(u['views'])}")
    return 0


def cmd_render(args: argparse.Namespace) -> int:
    scene = load_scene(args.scenario)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    robot = SimRobot(scene)
    try:
        frame = robot.capture_stereo()
        iio.imwrite(out / "left.png", frame.left)
        iio.imwrite(out / "right.png", frame.right)
        iio.imwrite(out / "overview.png", robot.render("overview"))
    finally:
        robot.close()
    print(f"wrote {out / 'left.png'}, {out / 'right.png'}, {out / 'overview.png'}")
    return 0


def cmd_random(args: argparse.Namespace) -> int:
    if args.max_height < 1:
        raise InputError("--max-height", f"expected at least 1, got {args.max_height}")
    with naming_flags({"n_objects": "--objects"}):
        scene = random_scene(args.objects, args.seed, args.max_height)
    save_scene(scene, args.out)
    print(f"wrote {args.out}: {len(scene.objects)} objects in {len(scene.piles)} piles")
    return 0


def cmd_mjcf(args: argparse.Namespace) -> int:
    scene = load_scene(args.scenario) if args.scenario else None
    xml, _ = world_mjcf(scene)
    print(xml)
    return 0
