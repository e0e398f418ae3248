"""Belief marginals from stereo on rendered scenes: a pile whose lower object the first view
cuts off, and an object hidden behind another pile. Rendering and perception only (no agent):
the scene is perceived from the rig's views, the memory takes each view, and the relational
belief is checked against what the camera could and could not see."""

from pathlib import Path

import numpy as np
import pytest

from pbi.perception.enrollment import enroll
from pbi.perception.fusion import fuse
from pbi.perception.memory import ObjectMemory
from pbi.perception.perceiver import StereoPerception
from pbi.robot.description import VIEW_POSTURE_Q
from pbi.robot.workcell import VIEWS
from pbi.sim.perception_truth import visible_fractions
from pbi.symbols.belief_state import belief_state
from pbi.world.scene import load_scene
from pbi.world.sim_robot import SimConfig, SimRobot
from pbi.world.studio import PhotoStudio

pytestmark = pytest.mark.render

DATA = Path(__file__).resolve().parent / "data" / "agent"


class Viewer:
    """A scene in the simulator, perceived view by view into an object memory."""

    def __init__(self, scene):
        self.scene = scene
        self.robot = SimRobot(scene, SimConfig(initial_q=tuple(VIEW_POSTURE_Q)))
        self.perception = StereoPerception(enroll(scene.objects, PhotoStudio()))
        self.memory = ObjectMemory(scene.objects)

    def look(self, view: str):
        r = self.robot
        r.send_ptu_positions(np.array(VIEWS[view]))
        for _ in range(150):
            r.step()
        frame = r.capture_stereo()
        self.memory.update(fuse([self.perception.perceive(frame)]), frame.calibration,
                           r.time_s())
        return belief_state(self.scene.objects, {t.id: t for t in self.memory.tracks})

    def close(self):
        self.robot.close()


def test_a_pile_whose_lower_object_the_first_view_cuts_off():
    scene = load_scene(DATA / "cut_off_pile.yaml")
    v = Viewer(scene)
    try:
        frac = visible_fractions(v.robot)
        assert max(frac["r1"]) < 0.5 and min(frac["g1"]) > 0.8  # the premise
        rel = v.look("centre")
        # g1 is seen 0.1 m above the table over nothing the camera shows: r1, known and not
        # seen, is the support that fits (big, 0.1 m), not the table
        assert v.memory.track("r1").status == "unseen"
        assert rel.marginal("on(g1,r1)") > 0.9 and rel.marginal("on(g1,t)") < 0.02
        assert rel.marginal("on(r1,t)") > 0.9
        assert "r1" in rel.unsupported
        hyp = max(rel.hypotheses, key=lambda h: h.probability)
        assert hyp.above == "g1" and hyp.objects == ("r1",)
        truth = v.robot.debug_ground_truth_poses()
        assert np.linalg.norm(hyp.positions[0] - truth["r1"][0]) < 0.02
        rel = v.look("near")
        assert v.memory.track("r1").status == "seen" and rel.unsupported == ()
        assert {"on(g1,r1)", "on(r1,t)", "on(g2,t)"} <= set(rel.json["facts"])
        assert "beliefs" not in rel.json or not any(k.startswith("on(")
                                                    for k in rel.json["beliefs"])
    finally:
        v.close()


def test_an_object_hidden_behind_another_pile():
    """d stands behind a pile that hides it in one eye from every view: it is never detected,
    so the belief lists it without support (nothing invented where it is), the goal cannot
    hold on the piles the camera sees, and the agent's reveal action grabs the top of the pile
    that hides it."""
    from types import SimpleNamespace

    from pbi.agent.looking import reveal_action
    from pbi.reasoning.goals import clearance_holds
    from pbi.symbols.belief_state import map_state
    from pbi.symbols.state import State

    scene = load_scene(DATA / "hidden_behind_pile.yaml")
    v = Viewer(scene)
    try:
        for view in VIEWS:
            rel = v.look(view)
            assert min(visible_fractions(v.robot)["d"]) < 0.5  # the premise, in every view
        assert v.memory.track("d").status == "unseen"
        assert {"on(b,a)", "on(c,b)", "on(a,t)"} <= set(rel.json["facts"])
        assert rel.unsupported == ("d",)
        assert not any("(d," in f or ",d)" in f for f in rel.json["facts"])
        state = State.from_json(map_state(rel.json))
        assert "d" in state.objects and not clearance_holds(state)
        cals = {k: v.robot.ptu.calibration(v.robot.world.rig, a) for k, a in VIEWS.items()}
        ex = SimpleNamespace(relational=rel, views=dict(VIEWS), view_calibrations=cals,
                             looked=set(VIEWS), memory=v.memory,
                             belief=SimpleNamespace(held_object=None))
        action, why = reveal_action(ex, state)
        assert action == "grab(c)" and "d" in why
    finally:
        v.close()
