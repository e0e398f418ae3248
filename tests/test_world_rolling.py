"""Rolling friction: a cylinder lying on its side, pushed, comes to rest on the table.

Judged from simulator ground truth. The stopping distance of a rolling solid cylinder with
rolling friction mu_r (a length) is v^2 / (2 a) with a = mu_r g / (1.5 r); for the objects'
1 mm and the small cylinder's radius that is about 7 cm from 0.2 m/s. Without rolling
friction it rolls on at constant speed.
"""

import mujoco
import numpy as np
import pytest

from pbi.robot.objects import SIZES, ObjectSpec
from pbi.sim.faults import FaultySimRobot
from pbi.world.scene import Pile, Scene

pytestmark = pytest.mark.physics


@pytest.mark.parametrize("size", ["big", "small"])
def test_a_pushed_lying_cylinder_comes_to_rest(size):
    _, radius, height = SIZES[size]
    scene = Scene("roll", (ObjectSpec("a", size, "red", 3, radius, height),),
                  (Pile(("a",), (0.55, 0.1)),))
    robot = FaultySimRobot(scene)
    robot.lay_down("a", (0.55, 0.1), 0.0)  # the axis along x: it rolls along y
    for _ in range(100):
        robot.step()
    jid = mujoco.mj_name2id(robot.model, mujoco.mjtObj.mjOBJ_JOINT, "obj_a_free")
    dof = int(robot.model.jnt_dofadr[jid])
    start = robot.debug_ground_truth_poses()["a"][0].copy()
    speed = 0.2
    robot.data.qvel[dof + 1] = -speed
    robot.data.qvel[dof + 3] = speed / radius  # rolling without sliding toward -y
    for _ in range(200):  # 2 s
        robot.step()
    pos, rot = robot.debug_ground_truth_poses()["a"]
    velocity = np.linalg.norm(robot.data.qvel[dof:dof + 3])
    travelled = np.linalg.norm(pos[:2] - start[:2])
    assert velocity < 1e-3, f"still rolling at {velocity:.3f} m/s"
    assert 0.005 < travelled < speed ** 2 / (2 * 0.001 * 9.81 / (1.5 * radius)) * 1.5
    assert abs(rot[2, 2]) < 0.1  # still on its side, on the table
    assert abs(pos[2] - radius) < 0.003
