"""Contact and friction: a closed hand lifts and carries a cylinder without slip.

The arm is placed by a small damped-least-squares IK on the internal model (test scaffolding;
pbi's controller lives in pbi.control), the hand closes by velocity commands until the fingertip
arrays report pressure, then the arm lifts and carries. Judged from simulator ground truth.
"""

import numpy as np
import pytest

from pbi.belief.internal_model import InternalModel
from pbi.robot.description import FINGERTIPS, HOME_Q
from pbi.robot.objects import SIZES, ObjectSpec
from pbi.world.scene import Pile, Scene
from pbi.world.sim_robot import SimConfig, SimRobot

pytestmark = pytest.mark.physics

PRE_GRASP_HAND = [np.pi / 3, -0.35, 0.5, -0.35, 0.5, -0.35, 0.5]  # centric, fingers open


def _ik(im: InternalModel, q: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Arm joints putting the hand centre at ``target`` with the hand pointing down."""
    q = q.copy()
    for _ in range(100):
        im.set_q(q)
        p = im.site_pos("hand_centre")
        a = p - im.site_pos("palm_face")
        a /= np.linalg.norm(a)
        Jp = im.site_jacobian("hand_centre")[:, :7]
        Ja = -np.cross(a, im.body_rot_jacobian(im.palm_body)[:, :7].T).T
        e = np.concatenate([target - p, 0.3 * (np.array([0.0, 0.0, -1.0]) - a)])
        J = np.vstack([Jp, 0.3 * Ja])
        q[:7] += J.T @ np.linalg.solve(J @ J.T + 1e-4 * np.eye(6), e)
        if np.linalg.norm(e) < 1e-6:
            break
    return q


@pytest.mark.parametrize("size", ["big", "small"])
def test_closed_hand_lifts_and_carries_without_slip(size):
    _, radius, height = SIZES[size]
    scene = Scene("grasp", (ObjectSpec("a", size, "red", 3, radius, height),),
                  (Pile(("a",), (0.55, 0.0)),))
    robot = SimRobot(scene, SimConfig(initial_q=tuple(HOME_Q[:7]) + tuple(PRE_GRASP_HAND)))
    im = InternalModel()
    state = {"q": robot.read_joints().q.copy()}

    def move_to(target, duration_s):
        q0 = state["q"]
        q1 = _ik(im, q0, np.asarray(target, float))
        n = int(duration_s / 0.01)
        for k in range(1, n + 1):
            s = k / n
            blend = 10 * s**3 - 15 * s**4 + 6 * s**5
            robot.send_arm_positions(q0[:7] + (q1[:7] - q0[:7]) * blend)
            robot.step()
        state["q"] = q1

    grasp_z = height / 2 + 0.012
    move_to([0.55, 0.0, height + 0.15], 1.5)
    move_to([0.55, 0.0, grasp_z], 1.0)
    for k in range(150):  # close until each fingertip feels pressure
        if k % 10 == 0:
            tips = robot.read_tactile().scalars[list(FINGERTIPS)]
            v = np.zeros(7)
            for i, tip in enumerate(tips):
                if tip < 0.2:
                    v[1 + 2 * i], v[2 + 2 * i] = 0.4, 0.3
            robot.send_hand_velocities(v)
        robot.step()
    tips = robot.read_tactile().scalars[list(FINGERTIPS)]
    assert np.all(tips > 0.2), tips
    p0, _ = robot.debug_ground_truth_poses()["a"]
    palm0 = robot.data.body("palm").xpos.copy()
    move_to([0.55, 0.0, grasp_z + 0.15], 1.5)
    move_to([0.45, 0.15, grasp_z + 0.15], 1.5)
    for _ in range(50):
        robot.step()
    p1, R1 = robot.debug_ground_truth_poses()["a"]
    palm1 = robot.data.body("palm").xpos.copy()
    assert p1[2] - p0[2] > 0.14  # lifted with the hand
    slip = np.linalg.norm((p1 - p0) - (palm1 - palm0))
    assert slip < 0.002, f"object slipped {slip * 1000:.1f} mm in the hand"
    assert np.arccos(np.clip(R1[2, 2], -1, 1)) < 0.05
    assert np.all(robot.read_tactile().scalars[list(FINGERTIPS)] > 0.2)
    robot.close()
