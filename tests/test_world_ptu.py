"""The stereo rig's pan-tilt unit: kinematics against the simulator's cameras, the drive's
speed, acceleration, latency and limits, and the views that cover the pile region."""

import math

import mujoco
import numpy as np
import pytest

from pbi.perception.visibility import stereo_fraction, views_showing
from pbi.robot.interface import CommandError
from pbi.robot.objects import ObjectSpec
from pbi.robot.workcell import (
    MAX_PILE_HEIGHT_M,
    PILE_REGION,
    VIEWS,
    PanTiltUnit,
    StereoRig,
    in_pile_region,
)
from pbi.sim.perception_truth import visible_fractions
from pbi.world.camera import stereo_calibration
from pbi.world.model import WorldModel
from pbi.world.scene import Pile, Scene
from pbi.world.sim_robot import SimRobot


def test_neutral_pose_is_the_rigs_and_kinematics_match_the_model():
    rig, ptu = StereoRig(), PanTiltUnit()
    for a, b in zip(ptu.eye_positions(rig, (0.0, 0.0)), rig.eye_positions(), strict=True):
        assert a == pytest.approx(b, abs=1e-12)
    wm = WorldModel(None)
    data = mujoco.MjData(wm.model)
    rng = np.random.default_rng(0)
    lim = ptu.limits()
    for _ in range(5):
        ang = rng.uniform(lim[:, 0], lim[:, 1])
        wm.set_head(data, ang)
        mujoco.mj_forward(wm.model, data)
        sim = stereo_calibration(wm.model, data, rig.width, rig.height)
        kin = ptu.calibration(rig, ang)
        for s, k in ((sim.left, kin.left), (sim.right, kin.right)):
            assert np.allclose(s.K, k.K) and np.allclose(s.R, k.R, atol=1e-12)
            assert np.allclose(s.t, k.t, atol=1e-12)
        assert kin.baseline_m == pytest.approx(sim.baseline_m)


def test_drive_speed_acceleration_latency_and_readings():
    robot = SimRobot(None)
    u = robot.ptu
    try:
        target = np.array([0.6, -0.4])
        robot.send_ptu_positions(target)
        angles, times, vel = [], [], []
        for _ in range(150):
            robot.step()
            r = robot.read_ptu()
            angles.append(r.angles)
            times.append(r.time_s)
            vel.append(r.velocities)
        angles, times, v = np.array(angles), np.array(times), np.array(vel)
        # nothing moves before the command latency (plus the reading's own latency)
        still = times < u.command_latency_s - 1e-9
        assert np.all(angles[still] == 0.0)
        assert np.abs(v).max() <= u.max_speed_rad_s + 1e-9
        # the readings move by at most the speed (up to one encoder step per period)
        dv = np.abs(np.diff(angles, axis=0)).max() / 0.01
        assert dv <= u.max_speed_rad_s + 2 * u.resolution_rad / 0.01
        dv = np.diff(v, axis=0)
        stop = (v[1:] == 0.0) & (v[:-1] != 0.0)  # the period that lands on the target
        assert np.abs(dv[~stop]).max() / 0.01 <= u.acceleration_rad_s2 + 1e-6
        assert np.abs(dv[stop]).max() / 0.01 <= 2 * u.acceleration_rad_s2 + 1e-6
        final = robot.read_ptu()
        assert not final.moving and np.all(final.velocities == 0.0)
        assert final.angles == pytest.approx(target, abs=u.resolution_rad)
        # whole encoder steps
        steps = final.angles / u.resolution_rad
        assert steps == pytest.approx(np.round(steps), abs=1e-6)
        # the move takes what the profile says: 0.6 rad at 1 rad/s with ramps of 0.25 s
        t_arrive = times[np.argmax(np.all(np.abs(angles - target) <= u.resolution_rad, 1))]
        ideal = 0.6 / u.max_speed_rad_s + u.max_speed_rad_s / u.acceleration_rad_s2
        assert t_arrive == pytest.approx(ideal + u.command_latency_s + u.reading_latency_s,
                                         abs=0.05)
        # a frame's calibration is the rig's pose at the reading
        frame = robot.capture_stereo()
        kin = u.calibration(robot.world.rig, final.angles)
        assert np.allclose(frame.calibration.left.t, kin.left.t)
        # limits: clipped and counted; NaN refused
        robot.send_ptu_positions(np.array([5.0, 0.0]))
        for _ in range(300):
            robot.step()
        assert robot.read_ptu().angles[0] == pytest.approx(u.pan_limits_rad[1], abs=1e-3)
        assert robot.command_report()["ptu_clipped"] == 1
        with pytest.raises(CommandError, match="send_ptu_positions"):
            robot.send_ptu_positions(np.array([np.nan, 0.0]))
    finally:
        robot.close()


def _pile_places(step_m=0.03):
    (x0, x1), (y0, y1) = PILE_REGION
    for x in np.arange(x0, x1 + 1e-9, step_m):
        for y in np.arange(y0, y1 + 1e-9, step_m):
            if in_pile_region((x, y)):
                yield float(x), float(y)


def test_views_cover_every_pile_place_in_both_eyes():
    """Every object of a pile up to MAX_PILE_HEIGHT_M anywhere in the pile region is wholly in
    both images of at least one view; the neutral view alone misses part of the region."""
    rig, ptu = StereoRig(), PanTiltUnit()
    cals = {k: ptu.calibration(rig, v) for k, v in VIEWS.items()}
    r, h = 0.034, 0.10  # the big object
    tops = np.arange(h, MAX_PILE_HEIGHT_M + 1e-9, 0.05)
    missed_by_centre = 0
    for x, y in _pile_places():
        for top in tops:
            pos = (x, y, top - h / 2)
            assert views_showing(cals, r, h, pos, min_fraction=0.999), (x, y, top)
            missed_by_centre += stereo_fraction(cals["centre"], r, h, pos) < 0.999
    assert missed_by_centre > 0


def test_near_view_shows_a_pile_the_centre_view_cuts_off():
    """Rendered: a two-object pile near the camera is cut off at the bottom of the neutral
    view and wholly visible from the ``near`` view."""
    objs = (ObjectSpec("a", "big", "red", 3, 0.034, 0.10),
            ObjectSpec("b", "small", "green", 4, 0.026, 0.085))
    scene = Scene("near_pile", objs, (Pile(("a", "b"), (0.38, 0.33)),))
    robot = SimRobot(scene)
    try:
        centre = visible_fractions(robot)
        assert min(centre["a"]) < 0.5
        robot.send_ptu_positions(np.array(VIEWS["near"]))
        for _ in range(int(math.ceil(1.5 / 0.01))):
            robot.step()
        near = visible_fractions(robot)
        assert min(near["a"]) > 0.95 and min(near["b"]) > 0.95
    finally:
        robot.close()
