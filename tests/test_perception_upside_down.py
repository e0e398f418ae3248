"""An object standing on its head (as one stood up from its side may end) is seen, upright.

Judged against the simulator's ground truth. Its texture shows upside down and seen from the
other elevation: without the enrollment's upside-down views it was seen in none of three
views; with them in two, and where it is seen, it is seen where it stands.
"""

import math

import mujoco
import numpy as np
import pytest

from pbi.sim.executor import SimExecutor
from pbi.sim.faults import FaultySimRobot
from pbi.world.scene import PAPER_SCENE, load_scene

pytestmark = pytest.mark.physics


@pytest.mark.parametrize("where", ["table", "pile"])
def test_an_object_standing_on_its_head_is_seen_upright_where_it_stands(where):
    """On the table, and on the paper scene's g1-r1 pile (stacked so after a stand-up that
    held its bottom end: the pose search had required a turned pose to rest on the table, and
    r2 was seen in no view)."""
    executor = SimExecutor(seed=0, make_robot=FaultySimRobot)
    executor.reset(load_scene(PAPER_SCENE))
    sim = executor.robot
    spec = {o.id: o for o in sim.world.require_scene().objects}["r2"]
    xy, base, support = ((0.4, 0.2), 0.0, "t") if where == "table" else ((0.55, -0.24), 0.2, "r1")
    sim.move_object("r2", (*xy, base + spec.height_m / 2 + 0.001), 1.0)
    adr = sim.world.object_qpos["r2"]
    turned = np.zeros(4)
    mujoco.mju_mulQuat(turned, sim.data.qpos[adr + 3:adr + 7].copy(), np.array([0.0, 1, 0, 0]))
    sim.data.qpos[adr + 3:adr + 7] = turned
    mujoco.mj_forward(sim.model, sim.data)
    for _ in range(50):
        sim.step()
    pos, rot = sim.debug_ground_truth_poses()["r2"]
    assert rot[2, 2] < -0.99  # the premise: on its head
    try:
        seen = []
        for view in ("centre", "near", "far"):
            state = executor.look(view)
            track = executor.executor.memory.track("r2")
            if track.status == "seen":
                seen.append(view)
                assert np.linalg.norm(track.position - pos) < 0.01, view
                assert math.acos(min(1.0, abs(float(track.axis[2])))) < 0.1, view
        assert len(seen) >= 2, seen
        assert {f"on(r2,{support})", "upright(r2)"} <= {str(f) for f in state.facts}
    finally:
        sim.close()
