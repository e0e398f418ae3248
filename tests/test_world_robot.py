"""The simulated hardware: model, PID smoothing, hand velocity ramps, tactile arrays, commands,
determinism."""

import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from pbi.robot.description import FINGERTIPS, HAND_JOINTS, HOME_Q, SEGMENTS
from pbi.robot.interface import CommandError, Robot
from pbi.robot.objects import ObjectSpec
from pbi.world.model import Fixture
from pbi.world.scene import Pile, Scene
from pbi.world.sim_robot import SimConfig, SimRobot


@pytest.fixture(scope="module")
def empty_robot():
    r = SimRobot(None)
    yield r
    r.close()


def test_world_info_json():
    out = subprocess.run([sys.executable, "-m", "pbi.cli.main", "world", "info", "--json"],
                         capture_output=True, text=True, check=True)
    info = json.loads(out.stdout)
    assert info["dof"] == 14 and info["arm_dof"] == 7 and info["hand_dof"] == 7
    assert len(info["joints"]) == 14
    assert all(j["lower_rad"] < j["upper_rad"] for j in info["joints"])
    assert info["tactile"]["arrays"] == 6 and info["tactile"]["shape"] == [6, 14]
    cam = info["camera"]
    assert (cam["width"], cam["height"]) == (512, 384)
    assert 0.11 <= cam["baseline_m"] <= 0.13 and cam["fx"] > 0 and cam["fy"] > 0


@pytest.mark.physics
def test_model_has_14_dof_and_limits(empty_robot):
    assert isinstance(empty_robot, Robot)
    lim = empty_robot.joint_limits
    assert lim.shape == (14, 2) and np.all(lim[:, 0] < lim[:, 1])
    assert empty_robot.read_joints().q.shape == (14,)
    m = empty_robot.model
    # link lengths of the LWA: shoulder->elbow, elbow->wrist, wrist->flange
    z = [m.body(f"link_{k}").pos[2] for k in (4, 6)] + [m.body("flange").pos[2]]
    assert z == pytest.approx([0.408, 0.3165, 0.1927])


@pytest.mark.physics
def test_joint_readings_are_each_joints_mean_over_its_hinges(empty_robot):
    """robot_q/robot_qdot: a knuckle is the mean of its two hinges, every other joint its one."""
    world, data = empty_robot.world, mujoco.MjData(empty_robot.model)
    rng = np.random.default_rng(0)
    data.qpos[:] = rng.normal(size=data.qpos.shape)
    data.qvel[:] = rng.normal(size=data.qvel.shape)
    assert any(len(a) == 2 for a in world.joint_qpos)
    np.testing.assert_array_equal(world.robot_q(data),
                                  [np.mean(data.qpos[a]) for a in world.joint_qpos])
    np.testing.assert_array_equal(world.robot_qdot(data),
                                  [np.mean(data.qvel[a]) for a in world.joint_dof])


@pytest.mark.physics
def test_tactile_zero_in_free_space(empty_robot):
    t = empty_robot.read_tactile()
    assert t.cells.shape == (6, 6, 14) and t.scalars.shape == (6,)
    assert np.all(t.cells == 0) and np.all(t.scalars == 0)


def _half_decay_s(robot: SimRobot, joint: int, delta: float) -> float:
    q0 = robot.read_joints().q[:7].copy()
    target = q0.copy()
    target[joint] += delta
    t0 = robot.time_s()
    ts, frac = [0.0], [0.0]
    for _ in range(12):
        robot.send_arm_positions(target)
        robot.step()
        j = robot.read_joints()
        ts.append(j.time_s - t0)
        frac.append((j.q[joint] - q0[joint]) / delta)
    return float(np.interp(0.5, frac, ts))


@pytest.mark.physics
@pytest.mark.parametrize("joint", range(7))
def test_pid_half_decay_about_20ms(joint):
    robot = SimRobot(None)
    h = _half_decay_s(robot, joint, 0.05)
    assert 0.015 <= h <= 0.025, f"half-decay {h * 1000:.1f} ms"


@pytest.mark.physics
def test_hand_reaches_velocity_with_bounded_acceleration(empty_robot):
    r = empty_robot
    cfg = r.config
    v_ref = np.array([0.4, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5])
    qd = []
    for _ in range(30):
        r.send_hand_velocities(v_ref)
        r.step()
        qd.append(r.read_joints().qdot[7:])
    qd = np.array(qd)
    assert np.allclose(qd[-1], v_ref, rtol=0.03, atol=0.01)
    acc = np.diff(qd, axis=0) / 0.01
    assert np.abs(acc).max() <= cfg.hand_acceleration_rad_s2 * 1.25
    # ramp time: v / a, so at 5 periods (0.05 s) the velocity is still rising
    assert np.all(qd[4] < v_ref)
    r.send_hand_velocities(np.zeros(7))
    for _ in range(20):
        r.step()


@pytest.mark.physics
def test_commands_clipped_counted_and_bad_ones_refused():
    r = SimRobot(None)
    before = r.command_report()
    q = r.read_joints().q[:7].copy()
    far = q.copy()
    far[1] = 10.0
    r.send_arm_positions(far)
    assert r.command_report()["arm_clipped"] == before["arm_clipped"] + 1
    r.send_hand_velocities(np.full(7, 50.0))
    assert r.command_report()["hand_clipped"] == 1
    r.send_hand_velocities(np.zeros(7))
    r.send_arm_positions(q)
    with pytest.raises(CommandError, match="NaN"):
        r.send_arm_positions(np.full(7, np.nan))
    with pytest.raises(CommandError, match="shape"):
        r.send_arm_positions(np.zeros(6))
    with pytest.raises(CommandError):
        r.send_hand_velocities([0.1, np.inf, 0, 0, 0, 0, 0])
    assert r.command_report()["refused"] == 3
    for _ in range(30):
        r.step()
    # the robot held the last safe command
    assert np.allclose(r.read_joints().q[:7], q, atol=2e-3)


def _pressing_probe(segment: str, hand) -> SimRobot:
    """A robot with a fixed cylinder (axis across the finger) just in front of ``segment``'s pad."""
    config = SimConfig(initial_q=tuple(HOME_Q[:7]) + tuple(hand), settle_s=0.0)
    probe = SimRobot(None, config)
    pad = probe.data.site(f"{segment}_pad")
    R = pad.xmat.reshape(3, 3)
    normal, across = R[:, 0], R[:, 1]
    centre = pad.xpos + normal * (0.012 + 0.004)
    z = across
    x = np.cross(z, [0.0, 0.0, 1.0]) if abs(z[2]) < 0.9 else np.array([1.0, 0, 0])
    x /= np.linalg.norm(x)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.stack([x, np.cross(z, x), z], axis=1).ravel())
    probe.close()
    return SimRobot(None, config, fixtures=(Fixture("probe", 0.012, 0.03, tuple(centre),
                                                    tuple(quat)),))


@pytest.mark.physics
@pytest.mark.parametrize("segment", SEGMENTS)
def test_tactile_array_responds_when_its_segment_presses(segment):
    """A fixed cylinder just in front of one pad; closing that segment's joint presses it."""
    hand = [0.0, 0.0, -0.5, 0.0, -0.5, 0.0, -0.5] if segment.endswith("prox") else \
        [0.0, -0.3, 0.3, -0.3, 0.3, -0.3, 0.3]
    r = _pressing_probe(segment, hand)
    r.step()
    assert np.all(r.read_tactile().scalars == 0)
    v = np.zeros(7)
    v[HAND_JOINTS.index(segment)] = 0.5
    for _ in range(40):
        r.send_hand_velocities(v)
        r.step()
    t = r.read_tactile()
    k = SEGMENTS.index(segment)
    assert t.scalars[k] > 0.05, t.scalars
    assert np.isclose(t.scalars[k], t.cells[k].sum() ** 0.7)
    others = [i for i in range(6) if i != k]
    assert np.all(t.scalars[others] == 0), t.scalars
    r.close()



@pytest.mark.physics
@pytest.mark.parametrize("segment", [SEGMENTS[k] for k in FINGERTIPS])
def test_tactile_reading_holds_while_a_fingertip_keeps_pressing(segment):
    """Once a fingertip presses the probe and keeps pressing, no reading falls back to zero:
    a cell reports the mean over its sampling period, not one physics step's contact."""
    r = _pressing_probe(segment, [0.0, -0.3, 0.3, -0.3, 0.3, -0.3, 0.3])
    v = np.zeros(7)
    v[HAND_JOINTS.index(segment)] = 0.2
    k = SEGMENTS.index(segment)
    y = []
    for _ in range(80):
        r.send_hand_velocities(v)
        r.step()
        y.append(r.read_tactile().scalars[k])
    r.close()
    y = np.array(y)
    first = int(np.argmax(y > 0))
    assert y[first] > 0, "never touched the probe"
    assert np.all(y[first:] > 0), np.round(y[first:], 3)

def _trajectory(seed: int, config: SimConfig) -> np.ndarray:
    scene = Scene("det", (ObjectSpec("a", "big", "red", 1, 0.034, 0.1),),
                  (Pile(("a",), (0.55, 0.0)),))
    r = SimRobot(scene, config, seed=seed)
    out = []
    q = r.read_joints().q[:7].copy()
    for k in range(60):
        r.send_arm_positions(q + 0.2 * np.sin(k / 10.0))
        if k % 10 == 0:
            r.send_hand_velocities(np.full(7, 0.3 * np.cos(k / 10.0)))
        r.step()
        j = r.read_joints()
        out.append(np.concatenate([j.q, r.read_tactile().scalars]))
    r.close()
    return np.array(out)


@pytest.mark.physics
def test_same_seed_same_trajectory():
    cfg = SimConfig(joint_noise_rad=1e-3, tactile_noise_mpa=0.01)
    a, b = _trajectory(3, cfg), _trajectory(3, cfg)
    assert np.array_equal(a, b)
    c = _trajectory(4, cfg)
    assert not np.array_equal(a, c)


@pytest.mark.physics
def test_latency_delays_readings():
    r0 = SimRobot(None)
    r2 = SimRobot(None, SimConfig(latency_periods=2))
    for r in (r0, r2):
        q = r.read_joints().q[:7].copy()
        q[0] += 0.1
        r.send_arm_positions(q)
    hist0 = []
    for _ in range(6):
        r0.step()
        r2.step()
        hist0.append(r0.read_joints().q[0])
    assert r2.read_joints().q[0] == pytest.approx(hist0[-3])
