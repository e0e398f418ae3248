"""The main job behind ``make demo``: the most complete end-to-end run pbi has.

It loads the paper's scene, renders what the stereo camera sees, and drives the simulated robot
through the robot interface: the arm follows a joint-space path sent at 100 Hz, the hand opens
and closes by velocity commands at 10 Hz. It writes under the output folder:

- ``video.mp4`` (overview camera), ``left.png``, ``right.png``, ``overview.png``, and
  ``scene.png`` (the left eye and the overview side by side);
- ``joints.png``: commanded and measured joint angles over time;
- ``summary.json``: what ran, with timings and command statistics.
"""

from __future__ import annotations

import json
import logging
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from pbi.robot.interface import CONTROL_PERIOD_S, HAND_PERIOD_S
from pbi.world import robot_model as rm
from pbi.world.scene import load_scene
from pbi.world.sim_robot import SimConfig, SimRobot
from pbi.world.video import VideoRecorder

log = logging.getLogger(__name__)

REPO = Path(__file__).resolve().parents[1]
PAPER_SCENE = REPO / "scenarios" / "paper_clearance.yaml"

#: arm waypoints (rad) of the scripted motion and the time to reach each (s)
WAYPOINTS = [
    (np.array([0.0, -0.2, 0.0, 1.75, 0.0, 1.59, 0.0]), 0.5),
    (np.array([0.35, 0.35, 0.0, 1.45, 0.0, 1.34, 0.0]), 1.5),
    (np.array([-0.35, 0.35, 0.0, 1.45, 0.0, 1.34, 0.6]), 1.5),
    (np.array([0.0, -0.2, 0.0, 1.75, 0.0, 1.59, 0.0]), 1.5),
]


def write_json_atomic(path: Path, obj) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(obj, f, indent=2)
        f.write("\n")
    os.replace(tmp, path)


def smooth_path(q0: np.ndarray, q1: np.ndarray, duration_s: float) -> np.ndarray:
    """Joint references (N, 7) from q0 to q1 with a minimum-jerk time profile at 100 Hz."""
    n = max(int(round(duration_s / CONTROL_PERIOD_S)), 1)
    s = np.linspace(0.0, 1.0, n + 1)[1:]
    blend = 10 * s**3 - 15 * s**4 + 6 * s**5
    return q0 + (q1 - q0) * blend[:, None]


def run_demo(out: str | os.PathLike, seed: int = 0, scenario: str | None = None) -> dict:
    import imageio.v3 as iio

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    scene = load_scene(scenario or PAPER_SCENE)
    t_wall = time.perf_counter()
    robot = SimRobot(scene, SimConfig(), seed=seed)
    recorder = VideoRecorder("overview", fps=25)
    robot.step_callbacks.append(recorder)
    try:
        frame = robot.capture_stereo()
        iio.imwrite(out / "left.png", frame.left)
        iio.imwrite(out / "right.png", frame.right)
        overview = robot.render("overview")
        iio.imwrite(out / "overview.png", overview)
        iio.imwrite(out / "scene.png", np.hstack([frame.left, overview]))

        times, q_ref_log, q_log = [], [], []
        q = robot.read_joints().q[:7]
        hand_period = int(round(HAND_PERIOD_S / CONTROL_PERIOD_S))
        step = 0
        for k, (target, duration) in enumerate(WAYPOINTS):
            # close the hand on the way out, open it on the way back
            closing = k in (1, 2)
            for q_ref in smooth_path(q, target, duration):
                if step % hand_period == 0:
                    hand = robot.read_joints().hand
                    goal = np.array([0.5, 0.6, 0.5, 0.6, 0.5, 0.6, 0.5]) if closing else \
                        np.array(rm.HOME_Q[7:])
                    robot.send_hand_velocities(np.clip(2.0 * (goal - hand), -1.0, 1.0))
                robot.send_arm_positions(q_ref)
                robot.step()
                step += 1
                j = robot.read_joints()
                times.append(j.time_s)
                q_ref_log.append(q_ref.copy())
                q_log.append(j.q.copy())
            q = target
        tracking = np.abs(np.array(q_ref_log) - np.array(q_log)[:, :7])
        video = recorder.save(out / "video.mp4")
        _plot_joints(out / "joints.png", np.array(times), np.array(q_ref_log), np.array(q_log))
    finally:
        robot.close()
    summary = {
        "scenario": str(scenario or PAPER_SCENE.relative_to(REPO)),
        "seed": seed,
        "simulated_s": round(robot.time_s(), 3),
        "wall_s": round(time.perf_counter() - t_wall, 3),
        "arm_tracking_error_rad_max": round(float(tracking.max()), 5),
        "commands": robot.command_report(),
        "outputs": sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) +
        ["summary.json"],
        "video": str(video),
    }
    write_json_atomic(out / "summary.json", summary)
    return summary


def _plot_joints(path: Path, t: np.ndarray, q_ref: np.ndarray, q: np.ndarray) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    for k in range(7):
        (line,) = axes[0].plot(t, q[:, k], label=rm.ARM_JOINTS[k])
        axes[0].plot(t, q_ref[:, k], "--", color=line.get_color(), linewidth=0.8)
    axes[0].set(title="arm: measured (solid) and commanded (dashed)", xlabel="time [s]",
                ylabel="angle [rad]")
    axes[0].legend(fontsize=7, ncol=2)
    for k in range(7):
        axes[1].plot(t, q[:, 7 + k], label=rm.HAND_JOINTS[k])
    axes[1].set(title="hand: measured (velocity commands at 10 Hz)", xlabel="time [s]",
                ylabel="angle [rad]")
    axes[1].legend(fontsize=7, ncol=2)
    tmp = path.with_name(f".{path.stem}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
