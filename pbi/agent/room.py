"""Making room: the agent's answer to a grab that has no motion plan because of a neighbour.

A cylinder that a slip or a topple left standing right beside a pile often has no usable
grasp: the palm, above the cylinder's top, comes within the collision margin of the taller
pile (in a campaign with faults, 1.3 and 2.3 cm from it). The learned rules know nothing of
such geometry: the planner, asked for a plan without that grab (the loop's exclusions), found
none, or took the pile's top off and put it back, again and again. The robot's report names
the object that a plan rejected for the margin came closest to (``obstacle``, from the plan's
closest pair). When the hand is empty and such a grab failed in a state with the same facts,
the agent, before planning, takes the top of the obstacle's pile and puts it on the table, at
a free place away from the others (its next action, puton(t)); then it plans again, the grab
no longer excluded. An object moved to make room is not moved for it again in the run: moving
one object back and forth would make no room.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping

from pbi.robot.description import TABLE
from pbi.symbols.literal import parse_atom
from pbi.symbols.state import State


def pile_top(facts: Collection[str], obj: str) -> str:
    """The object at the top of ``obj``'s pile (``obj`` when nothing is on it), by the
    ``on`` facts among ``facts``."""
    above = {}
    for f in facts:
        atom = parse_atom(f)
        if atom.name == "on" and len(atom.args) == 2:
            above[atom.args[1]] = atom.args[0]
    seen = {obj}
    while obj in above and above[obj] not in seen:
        obj = above[obj]
        seen.add(obj)
    return obj


def make_room_action(state: State, blocked: Mapping[str, str],
                     done: Collection[str] = ()) -> tuple[str, str, str] | None:
    """(grab of the obstacle's pile top, the reason, the blocked action) for the first of
    ``blocked`` (an action that found no usable motion plan in this state -> the object its
    plan came closest to) whose obstacle's top can be moved; None when the hand holds
    something or there is none. Objects in ``done`` are not moved again."""
    facts = {str(a) for a in state.facts}
    if any(f.startswith("inhand(") for f in facts):
        return None
    for action in sorted(blocked):
        obstacle = blocked[action]
        top = pile_top(facts, obstacle)
        target = action[action.index("(") + 1:-1]
        if top in (TABLE, target) or top in done or top not in state.objects:
            continue
        return (f"grab({top})", f"make room: {action} had no usable motion plan, closest to "
                                f"{obstacle}; {top} goes to the table", action)
    return None
