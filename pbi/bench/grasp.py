"""grab + puton success over randomised trials (jittered poses, both sizes, different piles).

Trial k (seed s): a random scene of 3-5 objects (``random_scene``), every object's pose off by
``--jitter-m`` and 0.3 rad of yaw from what the robot believes; grab the top of a random pile,
then put it on the top of another pile (one that stays within the scene's highest pile,
``MAX_PILE_HEIGHT_M``, with it) or on the table. ``success``: both routines report success;
``placed``: judged from the simulator's ground truth, the object stands on its target within
1 cm and 0.05 rad.
"""

from __future__ import annotations

import argparse
import time
from collections import Counter
from dataclasses import replace

import numpy as np

from pbi.belief.kinematic_model import KinematicModel
from pbi.grasp.routines import FAILURE_REASONS, grab, puton
from pbi.progress import tracked
from pbi.robot.description import TABLE
from pbi.robot.workcell import MAX_PILE_HEIGHT_M
from pbi.sim.scene_belief import belief_from_scene
from pbi.world.scene import PoseNoise, random_scene, scene_from_dict
from pbi.world.sim_robot import SimRobot


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--trials", type=int, default=10, help="number of trials (default 10)")
    parser.add_argument("--jitter-m", type=float, default=0.005,
                        help="object position jitter the robot does not know (default 0.005)")


def _trial(k: int, seed: int, jitter: float) -> dict:
    rng = np.random.default_rng([seed, k])
    scene = random_scene(int(rng.integers(3, 6)), int(rng.integers(1, 10**6)))
    scene = replace(scene, pose_noise=PoseNoise(jitter, 0.3, int(rng.integers(1, 10**6))))
    scene = scene_from_dict(scene.to_dict(), scene.name)
    tops = [p.objects[-1] for p in scene.piles]
    x = str(rng.choice(tops))
    held = scene.object(x).height_m
    targets = [p.objects[-1] for p in scene.piles if p.objects[-1] != x and held + sum(
        scene.object(o).height_m for o in p.objects) <= MAX_PILE_HEIGHT_M] + [TABLE]
    y = str(rng.choice(targets))
    robot = SimRobot(scene, seed=seed + k)
    belief = belief_from_scene(scene)  # nominal poses: the jitter is unknown
    model = KinematicModel(belief.objects)
    try:
        g = grab(robot, model, belief, x)
        u = puton(robot, model, belief, y) if g.success else None
        placed = False
        if u is not None and u.success:
            poses = robot.debug_ground_truth_poses()  # judging the outcome only
            p, R = poses[x]
            if y == TABLE:
                ok_xy = True
                ok_z = abs(p[2] - scene.object(x).height_m / 2) < 0.01
            else:
                q, _ = poses[y]
                ok_xy = np.hypot(*(p[:2] - q[:2])) < 0.01
                ok_z = abs(p[2] - q[2] - (scene.object(x).height_m
                                          + scene.object(y).height_m) / 2) < 0.01
            placed = bool(ok_xy and ok_z and np.arccos(np.clip(R[2, 2], -1, 1)) < 0.05)
    finally:
        robot.close()
    results = [r for r in (g, u) if r is not None]
    return {"grab": x, "size": scene.object(x).size, "onto": y,
            "success": bool(g.success and u is not None and u.success), "placed": placed,
            "reason": next((r.reason for r in results if not r.success), None),
            "compute_s": sum(r.compute_s for r in results),
            "execution_s": sum(r.execution_s for r in results)}


def run(args: argparse.Namespace) -> dict:
    t0 = time.perf_counter()
    trials = [_trial(k, args.seed, args.jitter_m)
              for k in tracked(range(args.trials), "bench grasp", args.json, unit="trial")]
    n = len(trials)
    failures = Counter(t["reason"] for t in trials if t["reason"])
    return {
        "trials": n,
        "success_rate": round(sum(t["success"] for t in trials) / n, 3),
        "placed_rate": round(sum(t["placed"] for t in trials) / n, 3),
        "compute_s_mean": round(float(np.mean([t["compute_s"] for t in trials])), 3),
        "execution_s_mean": round(float(np.mean([t["execution_s"] for t in trials])), 3),
        "failures": {r: failures.get(r, 0) for r in FAILURE_REASONS},
        "sizes": dict(Counter(t["size"] for t in trials)),
        "onto_table": sum(t["onto"] == TABLE for t in trials),
        "wall_s": round(time.perf_counter() - t0, 1),
        "jitter_m": args.jitter_m,
    }
