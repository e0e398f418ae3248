"""Physics speed and stereo rendering time of the simulated world (paper scene)."""

from __future__ import annotations

import argparse
import time

import numpy as np

from pbi.robot.interface import CONTROL_PERIOD_S
from pbi.world.scene import PAPER_SCENE, load_scene
from pbi.world.sim_robot import SimRobot

#: arm waypoints (rad) of the timed motion and the time to reach each (s)
WAYPOINTS = [
    (np.array([0.0, -0.2, 0.0, 1.75, 0.0, 1.59, 0.0]), 0.5),
    (np.array([0.35, 0.35, 0.0, 1.45, 0.0, 1.34, 0.0]), 1.5),
    (np.array([-0.35, 0.35, 0.0, 1.45, 0.0, 1.34, 0.6]), 1.5),
    (np.array([0.0, -0.2, 0.0, 1.75, 0.0, 1.59, 0.0]), 1.5),
]


def smooth_path(q0: np.ndarray, q1: np.ndarray, duration_s: float) -> np.ndarray:
    """Joint references (N, 7) from q0 to q1 with a minimum-jerk time profile at 100 Hz."""
    n = max(int(round(duration_s / CONTROL_PERIOD_S)), 1)
    s = np.linspace(0.0, 1.0, n + 1)[1:]
    blend = 10 * s**3 - 15 * s**4 + 6 * s**5
    return q0 + (q1 - q0) * blend[:, None]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--seconds", type=float, default=10.0,
                        help="simulated seconds of arm motion to time (default 10)")
    parser.add_argument("--pairs", type=int, default=30, help="stereo pairs to render (default 30)")


def run(args: argparse.Namespace) -> dict:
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
