"""Eq. 8 controller: step time, real-time deadlines at 100 Hz, a 40 cm reach in the paper scene.

Figures:

- ``step_ms_median``, ``step_ms_p99``: wall time of one Eq. 8 step (task evaluation with the
  collision queries of every collidable pair, and the Cholesky solve) with the typical task set
  (EFF, VEL, hand posture, COL, LIM), during a 30 s run in the paper scene in which the hand
  centre is sent to a new target every 2 s (the EFF target jumps; no straight-line profile);
- ``missed_deadline_frac``: the fraction of 10 ms periods of that run, paced to real time
  (controller step, robot interface and physics), that ended after their deadline; the loop
  runs under SCHED_FIFO real-time priority when the process may (``--scheduler default`` to
  measure without; ``scheduler`` says which was in effect);
- ``reach_error_m``, ``reach_time_s``, ``reach_min_clearance_m``: a reach from the home posture
  to a hand-centre target 40 cm away (final error, simulated time until at rest within 5 mm,
  smallest distance of any collidable pair along the measured trajectory).
"""

from __future__ import annotations

import contextlib
import os

import numpy as np

from pbi.control.reach import reach, reach_tasks
from pbi.control.runner import Controller, run_controller, trajectory_clearance
from pbi.sim.scene_belief import internal_model_from_scene
from pbi.world.scene import PAPER_SCENE, load_scene
from pbi.world.sim_robot import SimConfig, SimRobot

REACH_TARGET = (0.5, 0.3, 0.28)
#: hand-centre targets visited in turn during the paced run (world, m)
TOUR = ((0.5, 0.3, 0.28), (0.45, -0.1, 0.3), (0.35, -0.35, 0.32), (0.6, 0.05, 0.25),
        (0.3, 0.25, 0.35), (0.55, -0.2, 0.33))


def add_arguments(parser) -> None:
    parser.add_argument("--duration", type=float, default=30.0,
                        help="seconds of the real-time paced run (default 30)")
    parser.add_argument("--scheduler", choices=("fifo", "default"), default="fifo",
                        help="run the paced loop under SCHED_FIFO real-time priority, as a "
                             "robot's control process would, when permitted (default fifo)")


@contextlib.contextmanager
def scheduling(policy: str):
    """Real-time FIFO scheduling for the paced run if asked for and permitted; yields the
    policy in effect."""
    if policy != "fifo" or not hasattr(os, "sched_setscheduler"):
        yield "default"
        return
    try:
        old = os.sched_getscheduler(0), os.sched_getparam(0)
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(20))
    except (PermissionError, OSError):
        yield "default (SCHED_FIFO not permitted)"
        return
    try:
        yield "SCHED_FIFO"
    finally:
        os.sched_setscheduler(0, old[0], old[1])


def run(args) -> dict:
    scene = load_scene(PAPER_SCENE)
    robot = SimRobot(scene, SimConfig(), seed=args.seed)
    model = internal_model_from_scene(scene)
    res = reach(robot, model, REACH_TARGET, timeout_s=3.0)
    clearance = trajectory_clearance(model, res.log.q, model.collision_pairs())
    robot.close()

    robot = SimRobot(scene, SimConfig(), seed=args.seed)
    model = internal_model_from_scene(scene)
    model.set_q(robot.read_joints().q)
    tasks = reach_tasks(model, TOUR[0])
    ctl = Controller(model, tasks)
    every = 200

    def next_target(c: Controller, k: int) -> None:
        if k % every == 0:
            tasks[0].set_target(TOUR[(k // every) % len(TOUR)])

    steps = int(round(args.duration / 0.01))
    with scheduling(getattr(args, "scheduler", "fifo")) as policy:
        log = run_controller(robot, ctl, steps, before_step=next_target, realtime=True)
    robot.close()
    return {
        "step_ms_median": round(float(np.median(log.step_ms)), 4),
        "step_ms_p99": round(float(np.percentile(log.step_ms, 99)), 4),
        "missed_deadline_frac": round(float(log.missed.mean()), 5),
        "paced_steps": int(len(log.step_ms)),
        "scheduler": policy,
        "reach_error_m": round(res.final_error_m, 5),
        "reach_time_s": round(float(res.log.time_s[-1]), 3),
        "reach_distance_m": 0.4,
        "reach_min_clearance_m": round(clearance, 5),
        "collision_pairs": len(tasks[3].pairs),
    }
