"""Physics speed and stereo rendering time of the simulated world (paper scene)."""

from __future__ import annotations

import time

import numpy as np

from pbi.demo import PAPER_SCENE, WAYPOINTS, smooth_path
from pbi.world.scene import load_scene
from pbi.world.sim_robot import SimRobot


def add_arguments(parser) -> None:
    parser.add_argument("--seconds", type=float, default=10.0,
                        help="simulated seconds of arm motion to time (default 10)")
    parser.add_argument("--pairs", type=int, default=30, help="stereo pairs to render (default 30)")


def run(args) -> dict:
    scene = load_scene(PAPER_SCENE)
    robot = SimRobot(scene, seed=args.seed)
    # physics: the demo's arm path, repeated, with the hand opening and closing
    refs = []
    q = robot.read_joints().q[:7]
    for target, duration in WAYPOINTS:
        refs.append(smooth_path(q, target, duration))
        q = target
    path = np.concatenate(refs)
    n = int(args.seconds / 0.01)
    period_times = np.empty(n)
    substeps = robot._substeps
    t0 = time.perf_counter()
    for k in range(n):
        ts = time.perf_counter()
        robot.send_arm_positions(path[k % len(path)])
        if k % 10 == 0:
            robot.send_hand_velocities(np.full(7, 0.3 if (k // 100) % 2 == 0 else -0.3))
        robot.step()
        period_times[k] = time.perf_counter() - ts
    wall = time.perf_counter() - t0
    sim = n * 0.01
    # rendering: stereo pairs through the renderer (not rate-limited like capture_stereo)
    robot.capture_stereo()  # warm up the EGL context
    pair_times = []
    for _ in range(args.pairs):
        ts = time.perf_counter()
        robot._render_pair()
        pair_times.append(time.perf_counter() - ts)
    robot.close()
    return {
        "scene": "paper_clearance",
        "simulated_s": sim,
        "physics_step_ms": round(1000 * wall / (n * substeps), 4),
        "control_period_ms_median": round(1000 * float(np.median(period_times)), 4),
        "real_time_factor": round(sim / wall, 2),
        "stereo_pair_ms_median": round(1000 * float(np.median(pair_times)), 2),
        "stereo_pair_ms_p95": round(1000 * float(np.percentile(pair_times, 95)), 2),
        "timestep_s": robot.model.opt.timestep,
    }
