"""Standing up what lies on its side: the agent's reflex below planning.

The learned rules know upright cylinders only (a grab's context holds ``upright(X)``), and the
clearance goal asks nothing of uprightness, so a cylinder that a slip, a topple or a bad place
left lying on the table is not something PRADA plans for: it plans around it, or puts another
object on it, and that object falls. So before planning, when the hand is empty and the belief
has an object that most probably lies on the table (``upright(x)`` below 1/2, ``on(x,t)`` at
least 1/2) with nothing on it, the agent grabs it: the robot's grab reaches a lying cylinder
across (:func:`pbi.motion.problems.lying_reach_problem`), and the agent's next action puts
it on the table, where the place stands it up (:func:`pbi.motion.problems.place_problem`; put
where the planner chose, mostly on piles, it stood upright there after 3 of 11 places in a
campaign with faults); its track's
axis must lie more than :data:`~pbi.motion.problems.LYING_TILT_RAD` from the vertical, as the
grab's across grasp needs (an object leaning on another is not lying). A grab the robot
did not attempt or found no motion for is not retaken in a state with the same facts (the
loop's rule), and then the planner decides as before.
"""

from __future__ import annotations

from typing import Protocol

from pbi.motion.problems import LYING_TILT_RAD
from pbi.perception.memory import ObjectMemory
from pbi.robot.description import TABLE
from pbi.robot.objects import axis_tilt
from pbi.symbols.belief_state import RelationalBelief
from pbi.symbols.state import State


class StandingExecutor(Protocol):
    """What the reflex reads of an executor: its relational belief and its object memory."""

    @property
    def relational(self) -> RelationalBelief | None: ...

    @property
    def memory(self) -> ObjectMemory: ...


def _lying(memory: ObjectMemory, object_id: str) -> bool:
    if object_id not in memory.specs:
        return False
    track = memory.track(object_id)
    if track.axis is None:
        return False
    return axis_tilt(track.axis) > LYING_TILT_RAD


def stand_up_action(executor: StandingExecutor, state: State) -> tuple[str, str] | None:
    """grab(x) of the object most probably lying on the table (the lowest id among several),
    with the reason; None when the hand holds something or nothing lies there."""
    rel = executor.relational
    if rel is None or any(a.name == "inhand" for a in state.facts):
        return None
    covered = {a.args[1] for a in state.facts if a.name == "on"}
    known = set(rel.json.get("presence", {}))  # hypothesised objects have a presence
    lying = sorted(o for o in state.objects
                   if o != TABLE and o not in known and o not in covered
                   and rel.marginal(f"block({o})") >= 0.5
                   and rel.marginal(f"on({o},{TABLE})") >= 0.5
                   and rel.marginal(f"upright({o})") < 0.5 and _lying(executor.memory, o))
    if not lying:
        return None
    x = lying[0]
    return f"grab({x})", f"stand up: {x} lies on its side on the table"
