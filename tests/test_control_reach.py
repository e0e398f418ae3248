"""End-to-end: Eq. 8 driving the simulated robot through the robot interface."""

from __future__ import annotations

import numpy as np
import pytest

from pbi.belief import Belief, Configuration, KinematicModel, ObjectShape
from pbi.bench.control import REACH_TARGET
from pbi.cli.main import main
from pbi.control.eq8 import PhaseSpace
from pbi.control.reach import SAFETY_BAND_M, reach
from pbi.control.runner import trajectory_clearance
from pbi.control.tasks import (
    COLLISION_MARGIN_M,
    HAND_JOINT_INDICES,
    EndEffectorPosition,
    JointVector,
)
from pbi.motion import warm_start
from pbi.robot.description import DOF, HOME_Q
from pbi.sim.scene_belief import belief_from_scene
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
    shapes = ([ObjectShape(o.id, o.radius_m, o.height_m) for o in scene.objects]
              + [ObjectShape("post", 0.03, 0.32)])
    model, belief = KinematicModel(shapes), Belief(shapes)
    for oid, (pos, _) in robot.debug_ground_truth_poses().items():  # the test knows the truth
        belief.set_object_pose(oid, pos)
    belief.set_object_pose("post", post.pos)
    start = Configuration(model, belief, robot.read_joints().q).site_position("hand_centre")
    assert np.linalg.norm(target - start) == pytest.approx(0.40, abs=0.01)

    res = reach(robot, model, belief, target, timeout_s=3.0)
    assert res.reached
    assert res.log.time_s[-1] <= 3.0
    assert res.final_error_m < 0.01
    # the post was in the way: the collision cost acted
    assert res.log.clearance_m.min() < COLLISION_MARGIN_M + 0.005
    clearance = trajectory_clearance(model, belief, res.log.q, model.collision_pairs(None))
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


def test_the_control_benchmarks_reach_target_is_free_of_collisions():
    """The benchmark's 40 cm reach is a free reach: the posture nearest to home that puts the
    hand centre on its target (Gauss-Newton IK without COL, the hand held) has every collision
    pair outside COL's band, so that COL does not hold the hand off the target."""
    belief = belief_from_scene(load_scene(PAPER_SCENE))
    model = KinematicModel(belief.objects)
    c = Configuration(model, belief, HOME_Q)
    start = c.site_position("hand_centre")
    hand = np.asarray(HOME_Q)[list(HAND_JOINT_INDICES)]
    tasks = [(EndEffectorPosition(target=REACH_TARGET), 1e8),
             (JointVector(HAND_JOINT_INDICES, target=hand, name="hand"), 1e3)]
    x = warm_start._ik_gauss_newton(c, PhaseSpace(), np.r_[HOME_Q, np.zeros(DOF)], tasks, 200)
    c.update(x[:DOF])
    assert np.linalg.norm(c.site_position("hand_centre") - REACH_TARGET) < 1e-3
    assert abs(np.linalg.norm(np.asarray(REACH_TARGET) - start) - 0.4) < 0.005
    pairs = model.collision_pairs(None)
    assert c.min_distance(pairs, 0.2) >= COLLISION_MARGIN_M + SAFETY_BAND_M
