"""Executing an AICO plan on the simulated robot with Eq. 8 and the backward messages; the
``pbi motion plan`` command."""

from __future__ import annotations

import numpy as np
import pytest

from pbi.belief import Belief, KinematicModel, ObjectShape
from pbi.cli.main import main
from pbi.control.runner import trajectory_clearance
from pbi.motion.execution import execute
from pbi.motion.planner import plan_reach
from pbi.sim.scene_belief import belief_from_scene
from pbi.world.scene import PAPER_SCENE, load_scene
from pbi.world.sim_robot import SimRobot

PAPER = PAPER_SCENE


@pytest.mark.physics
def test_feedback_execution_follows_the_plan_and_keeps_the_margin():
    scene = load_scene(PAPER)
    robot = SimRobot(scene)
    belief = belief_from_scene(scene)
    plan = plan_reach(KinematicModel(belief.objects), belief, robot.read_joints().q, "r2",
                      T=150)
    assert plan.report.converged, plan.report.reason
    run = execute(robot, plan.problem, plan.result)
    assert run.final_error_m < 0.01
    assert run.tracking_final_rad < 0.02
    assert run.tracking_max_rad < 0.15  # low-gain feedback: the PID lag is not corrected
    # the truth (tests only): clearance of the measured motion to everything but the target
    shapes = [ObjectShape(o.id, o.radius_m, o.height_m) for o in scene.objects]
    model, truth = KinematicModel(shapes), Belief(shapes)
    for oid, (pos, _) in robot.debug_ground_truth_poses().items():
        truth.set_object_pose(oid, pos)
    pairs = model.collision_pairs(None, exclude_objects=("r2",))
    assert trajectory_clearance(model, truth, run.log.q, pairs) >= 0.025
    robot.close()


def test_cli_unknown_object(capsys):
    assert main(["motion", "plan", "--scenario", str(PAPER), "--object", "nope"]) == 2
    assert "unknown object id 'nope'" in capsys.readouterr().err


@pytest.mark.render
def test_cli_plan_writes_the_figure(tmp_path, capsys):
    import json

    out = tmp_path / "plan.png"
    rc = main(["motion", "plan", "--scenario", str(PAPER), "--object", "r2", "--horizon", "100",
               "--plot", str(out), "--json"])
    summary = json.loads(capsys.readouterr().out)
    assert out.is_file() and out.stat().st_size > 10_000
    plan = summary["plans"][0]
    assert rc == (0 if plan["converged"] else 1)
    # a warm start the first sweep barely changes converges in that one sweep
    assert plan["sweeps"] == len(plan["sweep_costs"]) >= 1
    assert np.isfinite(plan["cost"])
