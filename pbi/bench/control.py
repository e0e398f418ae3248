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
- ``step_ms_unpaced_median``: the same step repeated without pause (500 times from the paced
  run's last state): what the step costs when its memory stays in the caches; the paced
  median above it is what a robot's 100 Hz loop pays, with the process asleep in between;
- ``reach_error_m``, ``reach_time_s``, ``reach_min_clearance_m``: a reach from the home posture
  to a hand-centre target 40 cm away (final error, simulated time until at rest within 5 mm,
  smallest distance of any collidable pair along the measured trajectory).

The reach is meant to measure a free 40 cm reach: at its target (:data:`REACH_TARGET`) no
collision pair is inside COL's band. The earlier target, (0.5, 0.3, 0.28), is not free since
the home posture's centric grip (knuckle at 60 degrees): the posture nearest to home that puts
the hand centre there brings finger f3's distal segment to 2.2 cm from object r3, inside the
3.5 cm from which COL counts a pair (margin and band, :data:`pbi.control.reach.SAFETY_BAND_M`).
COL then holds the hand off: the reach stopped at the 3 s timeout 11.8 mm short, with
``f3_dist_geom``-``obj_r3_col`` at 0.0350 m, where COL's push balances EFF's pull (the same on
every CPU: it is the task set's equilibrium, not a matter of speed). 5 cm higher the target
is equally far from home (0.400 m) and no object is within 6 cm of the hand there.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import time
from collections.abc import Iterator
from typing import cast

import numpy as np

from pbi.belief.configuration import Configuration
from pbi.belief.kinematic_model import KinematicModel
from pbi.control.reach import reach, reach_tasks
from pbi.control.runner import Controller, run_controller, trajectory_clearance
from pbi.control.tasks import CollisionCost
from pbi.sim.scene_belief import belief_from_scene
from pbi.world.scene import PAPER_SCENE, load_scene
from pbi.world.sim_robot import SimConfig, SimRobot

#: the free reach's hand-centre target (world, m), 0.400 m from the home posture's hand centre
REACH_TARGET = (0.5, 0.3, 0.33)
#: hand-centre targets visited in turn during the paced run (world, m)
TOUR = ((0.5, 0.3, 0.28), (0.45, -0.1, 0.3), (0.35, -0.35, 0.32), (0.6, 0.05, 0.25),
        (0.3, 0.25, 0.35), (0.55, -0.2, 0.33))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--duration", type=float, default=30.0,
                        help="seconds of the real-time paced run (default 30)")
    parser.add_argument("--scheduler", choices=("fifo", "default"), default="fifo",
                        help="run the paced loop under SCHED_FIFO real-time priority, as a "
                             "robot's control process would, when permitted (default fifo)")


@contextlib.contextmanager
def scheduling(policy: str) -> Iterator[str]:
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


def _unpaced_step_ms(ctl: Controller, repeats: int = 500) -> float:
    """Median wall time (ms) of ``repeats`` steps from the controller's current state, one
    after the other (each from that same state)."""
    x = ctl.x.copy()
    times = []
    for _ in range(repeats):
        ctl.x = x.copy()
        t0 = time.perf_counter()
        ctl.step()
        times.append((time.perf_counter() - t0) * 1e3)
    ctl.x = x
    return float(np.median(times))


def run(args: argparse.Namespace) -> dict:
    scene = load_scene(PAPER_SCENE)
    robot = SimRobot(scene, SimConfig(), seed=args.seed)
    belief = belief_from_scene(scene)
    model = KinematicModel(belief.objects)
    start = Configuration(model, belief, robot.read_joints().q).site_position("hand_centre")
    distance = float(np.linalg.norm(np.asarray(REACH_TARGET) - start))
    res = reach(robot, model, belief, REACH_TARGET, timeout_s=3.0)
    clearance = trajectory_clearance(model, belief, res.log.q,
                                     model.collision_pairs(belief.held_object))
    robot.close()

    robot = SimRobot(scene, SimConfig(), seed=args.seed)
    belief = belief_from_scene(scene)
    tasks = reach_tasks(model, belief, TOUR[0], robot.read_joints().q)
    ctl = Controller(model, belief, tasks)
    every = 200

    def next_target(c: Controller, k: int) -> None:
        if k % every == 0:
            tasks[0].set_target(TOUR[(k // every) % len(TOUR)])

    steps = int(round(args.duration / 0.01))
    with scheduling(getattr(args, "scheduler", "fifo")) as policy:
        log = run_controller(robot, ctl, steps, before_step=next_target, realtime=True)
    robot.close()
    unpaced = _unpaced_step_ms(ctl)
    return {
        "step_ms_median": round(float(np.median(log.step_ms)), 4),
        "step_ms_unpaced_median": round(unpaced, 4),
        "step_ms_p99": round(float(np.percentile(log.step_ms, 99)), 4),
        "missed_deadline_frac": round(float(log.missed.mean()), 5),
        "paced_steps": int(len(log.step_ms)),
        "scheduler": policy,
        "reach_error_m": round(res.final_error_m, 5),
        "reach_time_s": round(float(res.log.time_s[-1]), 3),
        "reach_distance_m": round(distance, 4),
        "reach_min_clearance_m": round(clearance, 5),
        "collision_pairs": len(cast(CollisionCost, tasks[3]).pairs),  # reach_tasks' COL
    }
