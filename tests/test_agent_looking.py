"""When the agent looks again and which view it takes; the action that reveals a hidden
object; the no-plan diagnosis."""

from types import SimpleNamespace

import numpy as np

from pbi.agent.looking import diagnosis, next_look, reveal_action, unlocated
from pbi.agent.robot_executor import joint_path_clear, min_jerk_path, posture_plan_followable
from pbi.belief import Belief, KinematicModel, ObjectShape
from pbi.belief.configuration import Configuration
from pbi.motion.assessment import PlanReport
from pbi.perception.fusion import FusedEstimate
from pbi.perception.memory import ObjectMemory
from pbi.robot.description import HOME_Q, VIEW_POSTURE_Q
from pbi.robot.objects import ObjectSpec
from pbi.robot.workcell import VIEWS, PanTiltUnit, StereoRig
from pbi.symbols.belief_state import belief_state, map_state
from pbi.symbols.state import State

SPECS = [ObjectSpec("a", "big", "red", 1, 0.034, 0.10),
         ObjectSpec("b", "big", "red", 2, 0.034, 0.10),
         ObjectSpec("c", "big", "green", 3, 0.034, 0.10),
         ObjectSpec("d", "small", "green", 4, 0.026, 0.085)]
CALS = {k: PanTiltUnit().calibration(StereoRig(), v) for k, v in VIEWS.items()}
UP = np.array([0.0, 0.0, 1.0])


def executor(positions, looked=(), held=None):
    specs = [s for s in SPECS]
    mem = ObjectMemory(specs)
    mem.update([FusedEstimate(o, np.array(p, float), UP, 0.9, 1, 0.0, np.eye(3) * 1e-6, 0.005,
                              0.999) for o, p in positions.items()], CALS["centre"], 0.0)
    rel = belief_state(specs, {t.id: t for t in mem.tracks}, held)
    return SimpleNamespace(relational=rel, views=dict(VIEWS), view_calibrations=CALS,
                           looked=set(looked), memory=mem,
                           belief=SimpleNamespace(held_object=held)), rel


ALL = {"a": (0.6, -0.1, 0.05), "b": (0.45, 0.15, 0.05), "c": (0.6, 0.15, 0.05),
       "d": (0.5, -0.3, 0.0425)}


def test_a_consistent_certain_belief_needs_no_look_until_the_goal_holds():
    ex, _ = executor(ALL, looked={"centre"})
    assert next_look(ex, goal_holds=False) is None
    look = next_look(ex, goal_holds=True)
    assert look is not None and look.view == "near" and "goal" in look.why
    ex.looked |= {"near", "far"}
    assert next_look(ex, goal_holds=True) is None  # every view taken since the last action


def test_a_hidden_support_is_looked_for_from_the_view_that_shows_its_place():
    """b seen 0.1 m up over nothing near the camera: its support (c, not seen) stands
    where only the near view shows a whole pile."""
    pos = {"a": ALL["a"], "b": (0.38, 0.33, 0.15), "d": ALL["d"]}
    ex, rel = executor(pos, looked={"centre"})
    assert rel.hypotheses and rel.hypotheses[0].objects[-1] in ("c", "d", "h1")
    look = next_look(ex, goal_holds=False)
    assert look.view == "near" and "support of b" in look.why


def test_an_unlocated_object_sends_the_agent_to_the_views_not_yet_taken():
    pos = {k: v for k, v in ALL.items() if k != "d"}
    ex, rel = executor(pos, looked={"centre"})
    assert rel.unsupported == ("d",)
    assert next_look(ex, goal_holds=False).view == "near"
    ex.looked.add("near")
    assert next_look(ex, goal_holds=False).view == "far"
    ex.looked.add("far")
    assert next_look(ex, goal_holds=False) is None


def test_a_track_a_detection_restarted_is_checked_from_another_view():
    """b seen 4 cm from where it stood a moment before, with nothing done in between: the
    agent looks from another view that shows b's new place; a second detection where b stood
    at first restarts the track there (and the agent does not look again for it)."""
    ex, _ = executor(ALL, looked={"centre"})
    mem = ex.memory
    assert not mem.moved and next_look(ex, goal_holds=False) is None

    def see(b, t):
        mem.update([FusedEstimate(o, np.array(b if o == "b" else p, float), UP, 0.9, 1, 0.0,
                                  np.eye(3) * 1e-6, 0.005, 0.999) for o, p in ALL.items()],
                   CALS["centre"], t)
        ex.relational = belief_state(SPECS, {t.id: t for t in mem.tracks}, None)

    wrong = (ALL["b"][0] + 0.03, ALL["b"][1] - 0.028, ALL["b"][2] - 0.015)
    see(wrong, 10.0)
    assert mem.moved == {"b"}
    look = next_look(ex, goal_holds=False)
    assert look is not None and look.view != "centre" and "b" in look.why
    ex.looked.add(look.view)
    see(ALL["b"], 11.0)  # the other view sees b where it stood: the track restarts there
    np.testing.assert_allclose(mem.track("b").position, ALL["b"])
    see(ALL["b"], 12.0)  # and a third agrees with it
    assert not mem.moved and next_look(ex, goal_holds=False) is None


def test_reveal_grabs_the_top_of_the_pile_that_hides_a_place_in_every_view():
    """A three-object pile near the camera hides places behind it in every view; d is known
    and nowhere seen, so the pile's top is grabbed to uncover them (once)."""
    pile = {"a": (0.45, 0.15, 0.05), "b": (0.45, 0.15, 0.15), "c": (0.45, 0.15, 0.25)}
    ex, rel = executor(pile, looked=set(VIEWS))
    state = State.from_json(map_state(rel.json))
    assert "on(c,b)" in {str(f) for f in state.facts}
    action, why = reveal_action(ex, state)
    assert action == "grab(c)" and "d" in why
    assert reveal_action(ex, state, done=frozenset({"c"})) is None
    ex_full, _ = executor(pile, looked=set(VIEWS), held="c")
    assert reveal_action(ex_full, state) is None  # the hand is full
    ex_all, rel_all = executor(ALL, looked=set(VIEWS))
    assert reveal_action(ex_all, State.from_json(map_state(rel_all.json))) is None


def test_an_object_a_slip_dropped_and_no_view_shows_is_looked_for_behind_a_pile():
    """d was dropped by a slip and no view has shown it since: the belief has it off the table
    (out(d), its support not unknown), yet the pile near the camera may hide it where it lies,
    so the pile's top is grabbed to uncover the places behind it."""
    pile = {"a": (0.45, 0.15, 0.05), "b": (0.45, 0.15, 0.15), "c": (0.45, 0.15, 0.25)}
    ex, _ = executor(pile, looked=set(VIEWS))
    ex.relational = belief_state(SPECS, {t.id: t for t in ex.memory.tracks}, None,
                                 gone={"d"})
    state = State.from_json(map_state(ex.relational.json))
    assert ex.relational.unsupported == () and "out(d)" in {str(f) for f in state.facts}
    assert unlocated(ex) == [] and reveal_action(ex, state) is None  # as if it had fallen off
    ex.gone = {"d"}
    assert unlocated(ex) == ["d"]
    action, why = reveal_action(ex, state)
    assert action == "grab(c)" and "d" in why


def test_diagnosis_merges_the_planners_and_the_beliefs():
    pos = {k: v for k, v in ALL.items() if k != "d"}
    _, rel = executor(pos)
    d = diagnosis({"action": None, "reason": "no sampled plan improves on doing nothing",
                   "diagnosis": {"unreached": ["on(d,c)"], "unsupported": ["b"]}}, rel)
    assert d == {"unreached": ["on(d,c)"], "unsupported": ["b", "d"]}
    assert diagnosis({"action": None}, None) == {"unreached": [], "unsupported": []}


def test_a_posture_plan_below_the_margin_is_followed_while_it_keeps_clear():
    # after a puton the hand starts near the object it set down: a plan that keeps 2 cm is
    # followed (the joint-space move looks at nothing); one that comes within 5 mm is not
    def report(clearance, error=0.001, converged=False):
        return PlanReport(converged, "margin violated", error, clearance, 0.0)

    assert posture_plan_followable(report(0.021))
    assert posture_plan_followable(report(0.005, converged=True))  # converged: AICO's own say
    assert not posture_plan_followable(report(0.005))
    # ends short of the posture (AICO used its sweeps) but keeps clear: still followed
    assert posture_plan_followable(report(0.018, error=0.011))
    assert not posture_plan_followable(report(0.005, error=0.011))


def test_the_joint_space_move_is_refused_when_it_would_sweep_through_an_object():
    """A straight joint-space move from home to the view posture, checked on the internal
    model: clear on an empty table; an object (a tall cylinder) standing where the hand passes
    halfway makes it collide, though both ends keep clear of it."""
    shapes = [ObjectShape("tall", 0.03, 0.30)]
    model = KinematicModel(shapes)
    q0, q1 = np.array(HOME_Q, float), np.array(VIEW_POSTURE_Q, float)
    path = np.vstack([q0, min_jerk_path(q0, q1, 200)])
    empty = Belief(shapes)
    empty.set_object_pose("tall", np.array([2.0, 2.0, 0.15]))  # far off the table
    assert joint_path_clear(model, empty, path)
    halfway = Configuration(model, empty, path[100]).site_position("hand_centre")
    blocked = Belief(shapes)
    blocked.set_object_pose("tall", np.array([halfway[0], halfway[1], 0.15]))
    pairs = model.collision_pairs(None)
    for q in (q0, q1):  # the two ends are clear of it: only the way between is not
        assert Configuration(model, blocked, q).min_distance(pairs) > 0.01
    assert not joint_path_clear(model, blocked, path)
    # the path itself: minimum jerk, at rest at both ends
    np.testing.assert_allclose(path[-1], q1)
    np.testing.assert_allclose(path[1] - path[0], 0.0, atol=1e-4)
