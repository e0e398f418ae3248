"""End-to-end: Eq. 8 driving the simulated robot through the robot interface."""

from __future__ import annotations

import numpy as np
import pytest

from pbi.belief.internal_model import InternalModel, ObjectShape
from pbi.cli.main import main
from pbi.control.reach import reach
from pbi.control.runner import trajectory_clearance
from pbi.control.tasks import COLLISION_MARGIN_M
from pbi.world.model import Fixture
from pbi.world.scene import PAPER_SCENE, load_scene
from pbi.world.sim_robot import SimRobot

PAPER = PAPER_SCENE


@pytest.mark.physics
def test_reach_40cm_around_a_post_keeps_the_margin():
    """A 40 cm reach whose straight line passes 6 cm from a post: done within 3 s, error
    below 1 cm, never closer than the margin to the table, the post or the scene's objects,
    no joint limit crossed."""
    scene = load_scene(PAPER)
    home = np.array([0.236, 0.0, 0.334])  # the hand centre at HOME_Q
    target = np.array([0.42, -0.35, 0.25])
    mid = (home + target) / 2
    d = (target - home)[:2] / np.linalg.norm((target - home)[:2])
    post_xy = mid[:2] + 0.06 * np.array([-d[1], d[0]]) * np.sign(-d[1])
    post = Fixture("post", 0.03, 0.32, (post_xy[0], post_xy[1], 0.16))
    robot = SimRobot(scene, fixtures=(post,))
    model = InternalModel([ObjectShape(o.id, o.radius_m, o.height_m) for o in scene.objects]
                          + [ObjectShape("post", 0.03, 0.32)])
    for oid, (pos, _) in robot.debug_ground_truth_poses().items():  # the test knows the truth
        model.set_object_pose(oid, pos)
    model.set_object_pose("post", post.pos)
    model.set_q(robot.read_joints().q)
    start = model.site_pos("hand_centre")
    assert np.linalg.norm(target - start) == pytest.approx(0.40, abs=0.01)

    res = reach(robot, model, target, timeout_s=3.0)
    assert res.reached
    assert res.log.time_s[-1] <= 3.0
    assert res.final_error_m < 0.01
    # the post was in the way: the collision cost acted
    assert res.log.clearance_m.min() < COLLISION_MARGIN_M + 0.005
    clearance = trajectory_clearance(model, res.log.q, model.collision_pairs())
    assert clearance >= COLLISION_MARGIN_M
    limits = robot.joint_limits
    slack = 1e-3  # the knuckle rests on its lower stop (0) in the physics
    assert np.all(res.log.q >= limits[:, 0] - slack) and np.all(res.log.q <= limits[:, 1] + slack)
    arm = res.log.q[:, :7]
    assert np.all(arm > limits[:7, 0] + 0.05) and np.all(arm < limits[:7, 1] - 0.05)
    assert robot.command_report()["arm_clipped"] == 0
    robot.close()


def test_cli_reach_rejects_a_bad_target(capsys):
    assert main(["control", "reach", "--scenario", str(PAPER),
                 "--target", "0.5,0.2"]) == 2
    assert "--target: expected three numbers" in capsys.readouterr().err


@pytest.mark.physics
def test_cli_reach_reports_json(capsys):
    import json

    assert main(["control", "reach", "--scenario", str(PAPER),
                 "--target", "0.5,0.3,0.28", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["reached"] and out["final_error_m"] < 0.01 and not out["limits_crossed"]
    assert out["min_clearance_m"] >= COLLISION_MARGIN_M
