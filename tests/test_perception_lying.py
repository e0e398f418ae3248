"""A small cylinder lying on its side is seen lying, whichever side of it faces the camera.

Judged against the simulator's ground truth. Laid in front of two piles (a campaign scene's
layout after a slip), turned about its axis by 0.8 and 1.6 rad, it was seen in none of three
views when the enrollment had upright and upside-down views only (its texture then shows
turned by a quarter and seen along another direction, and a handful of pairs matched); the
enrollment's views of the object lying on its side find it.
"""

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from pbi.robot.objects import axis_tilt
from pbi.sim.executor import SimExecutor
from pbi.sim.faults import FaultySimRobot
from pbi.world.scene import load_scene

pytestmark = pytest.mark.physics

SCENE = Path(__file__).parent / "data" / "perception" / "small_lying.yaml"


@pytest.mark.parametrize("turn", [0.8, 1.6])
def test_a_small_cylinder_lying_on_its_side_is_seen_lying_where_it_lies(turn):
    executor = SimExecutor(seed=0, make_robot=FaultySimRobot)
    executor.reset(load_scene(SCENE))
    sim = executor.robot
    spec = {o.id: o for o in sim.world.require_scene().objects}["g2"]
    sim.move_object("g2", (0.315, -0.098, spec.radius_m + 0.002), 1.97)
    adr = sim.world.object_qpos["g2"]
    laid = np.zeros(4)  # a quarter turn about its x axis, then ``turn`` about its own axis
    mujoco.mju_mulQuat(laid, sim.data.qpos[adr + 3:adr + 7].copy(),
                       np.array([math.cos(math.pi / 4), math.sin(math.pi / 4), 0.0, 0.0]))
    mujoco.mju_mulQuat(laid, laid.copy(), np.array([math.cos(turn / 2), 0, 0, math.sin(turn / 2)]))
    sim.data.qpos[adr + 3:adr + 7] = laid
    mujoco.mj_forward(sim.model, sim.data)
    for _ in range(100):
        sim.step()
    pos, rot = sim.debug_ground_truth_poses()["g2"]
    assert abs(rot[2, 2]) < 0.05  # the premise: on its side
    try:
        seen = []
        for view in ("far", "centre", "near"):
            executor.look(view)
            track = executor.executor.memory.track("g2")
            if track.status == "seen":
                seen.append(view)
                assert np.linalg.norm(track.position - pos) < 0.015, view
                assert axis_tilt(track.axis) > math.radians(80), view
        assert len(seen) >= 2, seen
    finally:
        sim.close()
