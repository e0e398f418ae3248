"""The stand-up reflex: which object the agent grabs to stand up, from its belief."""

from types import SimpleNamespace

import numpy as np

from pbi.agent.loop import _Reflexes
from pbi.agent.standing import stand_up_action
from pbi.perception.memory import ObjectTrack
from pbi.robot.objects import ObjectSpec
from pbi.symbols.belief_state import belief_state, map_state
from pbi.symbols.state import State

A = ObjectSpec("a", "big", "red", 1, 0.034, 0.10)
B = ObjectSpec("b", "small", "red", 2, 0.026, 0.085)
UP = np.array([0.0, 0.0, 1.0])
SIDE = np.array([0.6, 0.8, 0.0])


def track(oid, pos, axis, tilt_std=0.01, status="seen"):
    return ObjectTrack(oid, status, np.array(pos, float), np.eye(3) * 0.002 ** 2,
                       np.asarray(axis, float), tilt_std, 1.0)


def executor_of(tracks, held=None):
    rel = belief_state([A, B], tracks, held, np.array([0.0, 0.3, 0.0, 0.3, 0.0, 0.0]))
    memory = SimpleNamespace(specs={"a": A, "b": B}, track=lambda o: tracks[o])
    return SimpleNamespace(relational=rel, memory=memory), State.from_json(map_state(rel.json))


def test_an_object_lying_on_the_table_is_grabbed_to_stand_it_up():
    ex, state = executor_of({"a": track("a", [0.5, 0.0, 0.034], SIDE),
                             "b": track("b", [0.6, 0.2, 0.0425], UP)})
    assert stand_up_action(ex, state) == ("grab(a)", "stand up: a lies on its side on the table")


def test_nothing_is_stood_up_that_stands_carries_or_leans_or_with_a_full_hand():
    ex, state = executor_of({"a": track("a", [0.5, 0.0, 0.05], UP),
                             "b": track("b", [0.5, 0.0, 0.1425], UP)})
    assert stand_up_action(ex, state) is None  # all upright
    # tilted by 0.6 rad, resting on the table: not upright, not lying either
    lean = np.array([np.sin(0.6), 0.0, np.cos(0.6)])
    ex, state = executor_of({"a": track("a", [0.5, 0.0, 0.034 * np.sin(0.6) + 0.05 * np.cos(0.6)],
                                        lean), "b": track("b", [0.7, 0.2, 0.0425], UP)})
    assert "upright(a)" not in {str(f) for f in state.facts}
    assert stand_up_action(ex, state) is None
    # lying, with b standing on it
    ex, state = executor_of({"a": track("a", [0.5, 0.0, 0.034], SIDE),
                             "b": track("b", [0.5, 0.0, 0.068 + 0.0425], UP)})
    assert "on(b,a)" in {str(f) for f in state.facts}
    assert stand_up_action(ex, state) is None
    # lying, with the hand holding b
    ex, state = executor_of({"a": track("a", [0.5, 0.0, 0.034], SIDE),
                             "b": track("b", [0.4, 0.0, 0.3], UP, status="held")}, held="b")
    assert "inhand(b)" in {str(f) for f in state.facts}
    assert stand_up_action(ex, state) is None


def test_what_the_reflex_lifted_it_puts_on_the_table_next():
    ex, state = executor_of({"a": track("a", [0.4, 0.0, 0.3], SIDE, status="held"),
                             "b": track("b", [0.6, 0.2, 0.0425], UP)}, held="a")
    facts = frozenset(str(f) for f in state.facts)
    assert "inhand(a)" in facts

    def lifted(obj):
        reflexes = _Reflexes()
        reflexes.lifted = None if obj is None else (obj, "stand_up")
        return reflexes.choose(ex, state, facts)

    assert lifted("a") == ("puton(t)", "stand_up", "stand up: a upright on the table")
    assert lifted(None) is None  # held, but not lifted by the reflex
    assert lifted("b") is None  # the reflex's grab did not hold b
