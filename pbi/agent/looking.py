"""Looking again: when the agent takes another view, and what it does when no plan helps.

Looking is an action with a cost (turning the pan-tilt unit, waiting for a frame, perceiving),
so the agent takes it only when it can change the belief in a way that matters:

1. **Inconsistent belief.** An object's support is unknown or hypothesised (a known object not
   seen, one lost by a slip, a support the camera did not see under an object that is seen;
   :attr:`~pbi.symbols.belief_state.RelationalBelief.unsupported` and ``hypotheses``).
2. **A track restarted.** The newest view put an object somewhere its track did not allow
   (:attr:`~pbi.perception.memory.ObjectMemory.moved`: the detection failed the memory's gate,
   and the track restarted from it). Either the object moved (knocked, pushed) or the detection
   is wrong (a pose hypothesis on wrong matches): another view tells, before a motion is
   planned to where it may not be. A second view that agrees with the restarted track gates
   into it; one that agrees with the old place restarts the track there again.
3. **Uncertain belief.** A marginal of ``on``, ``upright`` or ``inhand`` lies between
   ``uncertain`` and 1 - ``uncertain``.
4. **Before declaring the goal reached.** The goal holds in the belief's most probable state.

In each case the next view is one not observed from since the last action, the one that shows
the places in question best (a hypothesis's place; for an object with no place, the views in
their order). When every view has been taken since the last action, looking cannot change
the belief any more.

**When no plan helps** (the planner answers without an action and the goal does not hold),
the answer is a diagnosis (:func:`diagnosis`): the goal literals no sampled plan reached, as
the planner says, and the objects whose support is unknown, as the belief says. The agent then
looks again (above); when every view has been taken, it takes an action that reveals a hidden
object (:func:`reveal_action`): a known object that no view shows (its support unknown, or
dropped by a slip and seen in no view since) may stand where, in every view, a pile nearer to
the camera hides it; grabbing that pile's top object (the hand empty)
uncovers the place. When neither can change the belief, the agent stops and says why.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from pbi.agent.room import pile_top
from pbi.belief.belief import Belief
from pbi.perception.memory import ObjectMemory, hidden_by_others
from pbi.perception.visibility import stereo_fraction, views_showing
from pbi.robot.description import TABLE
from pbi.robot.interface import StereoCalibration
from pbi.robot.workcell import PILE_REGION, in_pile_region
from pbi.symbols.belief_state import RelationalBelief
from pbi.symbols.state import State

_LIT = re.compile(r"^(on|upright|inhand)\((.*)\)$")


@dataclass(frozen=True)
class LookSettings:
    uncertain: float = 0.1
    #: a view shows a place when this fraction of a pile there is in both eyes
    min_fraction: float = 0.9
    #: grid step (m) of the places searched for a hidden object
    search_step_m: float = 0.04
    #: a place counts as hidden in a view when nearer objects cover this fraction of it in
    #: one eye (perception misses partly hidden objects, the small ones especially)
    partly_hidden: float = 0.1
    #: how far from its last believed place a lost object is looked for (m, a deviation)
    lost_spread_m: float = 0.1


@dataclass(frozen=True)
class Look:
    """The next view and why."""

    view: str
    why: str


def uncertain_literals(rel: RelationalBelief, settings: LookSettings) -> list[str]:
    """The on/upright/inhand literals whose marginal is neither nearly 0 nor nearly 1."""
    u = settings.uncertain
    return [k for k, p in rel.json.get("beliefs", {}).items()
            if _LIT.match(k) and u < p < 1 - u]


class LookingExecutor(Protocol):
    """What looking reads of an executor that can look (such as
    :class:`~pbi.agent.robot_executor.RobotExecutor`)."""

    @property
    def relational(self) -> RelationalBelief | None: ...

    @property
    def views(self) -> Mapping[str, tuple[float, float]]: ...

    @property
    def view_calibrations(self) -> Mapping[str, StereoCalibration]: ...

    @property
    def looked(self) -> set[str]: ...

    @property
    def memory(self) -> ObjectMemory: ...

    @property
    def belief(self) -> Belief: ...

    @property
    def report(self) -> dict: ...

    def look(self, view: str) -> State: ...


def _first_showing(cals: Mapping[str, StereoCalibration], places: list[np.ndarray],
                   settings: LookSettings) -> str | None:
    """The first view of ``cals`` that shows a pile at one of ``places`` (in their order)."""
    for pos in places:
        shown = views_showing(cals, 0.034, 0.30, (pos[0], pos[1], 0.15),
                              min_fraction=settings.min_fraction)
        if shown:
            return shown[0]
    return None


def next_look(executor: LookingExecutor, goal_holds: bool,
              settings: LookSettings | None = None) -> Look | None:
    """The view to take next (module docstring), or None. ``executor``: a robot executor
    (views, their calibrations, the views ``looked`` since the last action, the
    ``relational`` belief and the object ``memory``)."""
    s = settings or LookSettings()
    rel: RelationalBelief | None = getattr(executor, "relational", None)
    if rel is None or not getattr(executor, "views", None):
        return None
    remaining = [v for v in executor.views if v not in executor.looked]
    if not remaining:
        return None
    cals = {v: executor.view_calibrations[v] for v in remaining}
    for h in sorted(rel.hypotheses, key=lambda h: -h.probability):
        view = _first_showing(cals, [h.positions[0]], s)
        if view is not None:
            return Look(view, f"support of {h.above} not seen "
                              f"({'/'.join(h.objects)}, p={h.probability:.2f})")
    if rel.unsupported:
        return Look(remaining[0], "not located: " + ", ".join(rel.unsupported))
    memory = executor.memory
    moved = sorted(o for o in memory.moved if memory.track(o).located)
    view = _first_showing(cals, [memory.track(o).pose[0] for o in moved], s)
    if view is not None:
        return Look(view, "seen away from where it was: " + ", ".join(moved))
    unsure = uncertain_literals(rel, s)
    places = []
    for lit in unsure:
        # uncertain_literals keeps the literals _LIT matches
        for arg in _LIT.match(lit).group(2).split(","):  # type: ignore[union-attr]
            t = memory.track(arg) if arg in memory.specs else None
            if t is not None and t.position is not None:
                places.append(t.position)
    view = _first_showing(cals, places, s)
    if view is not None:
        return Look(view, "uncertain: " + ", ".join(unsure))
    if goal_holds:
        return Look(remaining[0], "the goal holds: checking from another view")
    return None


def diagnosis(decision: Mapping, rel: RelationalBelief | None) -> dict:
    """What a planner's no-plan answer means (formats.md, "Planner service"): the planner's
    own ``diagnosis`` when it gives one, else the belief's; ``unsupported`` always includes the
    belief's objects whose support is unknown."""
    d = dict(decision.get("diagnosis") or {})
    unreached = list(d.get("unreached", []))
    unsupported = list(d.get("unsupported", []))
    if rel is not None:
        unsupported += [o for o in rel.unsupported if o not in unsupported]
    return {"unreached": unreached, "unsupported": unsupported}


def _tops(state_facts: set[str], located: Mapping[str, np.ndarray]) -> dict[str, str]:
    """Located object -> the top object of its pile (by the state's on facts)."""
    return {o: pile_top(state_facts, o) for o in located}


def unlocated(executor: LookingExecutor) -> list[str]:
    """The known objects no view shows: those whose support the belief does not know, then
    those a slip dropped that no view has shown since (the executor's ``gone``, as
    :class:`~pbi.agent.robot_executor.RobotExecutor` keeps it: believed off the table, yet a
    pile may hide one that lies behind it)."""
    rel: RelationalBelief | None = getattr(executor, "relational", None)
    out = [] if rel is None else list(rel.unsupported)
    return out + [o for o in sorted(getattr(executor, "gone", ())) if o not in out]


def reveal_action(executor: LookingExecutor, state: State, settings: LookSettings | None = None,
                  done: frozenset[str] = frozenset()) -> tuple[str, str] | None:
    """A grab that uncovers a place where an object no view shows (:func:`unlocated`) may
    stand, with the reason; None when the hand is full, every object is located, or no pile
    hides a place.
    Objects in ``done`` (grabbed to reveal before) are not grabbed for it again: moving one
    object back and forth would reveal nothing new."""
    s = settings or LookSettings()
    rel: RelationalBelief | None = getattr(executor, "relational", None)
    if rel is None or executor.belief.held_object is not None:
        return None
    memory = executor.memory
    missing = [o for o in unlocated(executor) if o in memory.specs]
    if not missing:
        return None
    located = {t.id: np.asarray(t.position, float) for t in memory.tracks
               if t.located and t.status != "held"}
    if not located:
        return None
    votes = _hider_votes(memory, executor.view_calibrations, missing, located, s)
    if not votes:
        return None
    facts = {str(a) for a in state.facts}
    tops = _tops(facts, located)
    votes = {o: v for o, v in votes.items() if tops.get(o, o) not in done and v > 1e-3}
    if not votes:
        return None
    best = max(sorted(votes), key=lambda o: votes[o])
    top = tops.get(best, best)
    if top == TABLE:
        return None
    return (f"grab({top})", f"reveal: the pile of {best} may hide "
                            f"{', '.join(missing)} in every view")


def _hider_votes(memory: ObjectMemory, cals: Mapping[str, StereoCalibration],
                 missing: list[str], located: Mapping[str, np.ndarray],
                 s: LookSettings) -> dict[str, float]:
    """Located object -> the summed weight of the free places in the pile region where it may
    hide a ``missing`` object (hidden in every view that frames the place; a place near where
    a lost object was last believed to be weighs most)."""
    others = [(memory.specs[o], p) for o, p in located.items()]
    (x0, x1), (y0, y1) = PILE_REGION
    votes: dict[str, float] = {}
    for oid in missing:
        spec = memory.specs[oid]
        last = memory.track(oid).last_position
        for x in np.arange(x0, x1 + 1e-9, s.search_step_m):
            for y in np.arange(y0, y1 + 1e-9, s.search_step_m):
                if not in_pile_region((x, y)):
                    continue
                pos = np.array([x, y, spec.height_m / 2])
                if any(np.linalg.norm(pos[:2] - p[:2]) < spec.radius_m + memory.specs[o].radius_m
                       for o, p in located.items()):
                    continue  # occupied
                hider = None
                for cal in cals.values():
                    if stereo_fraction(cal, spec.radius_m, spec.height_m, pos) < 0.98:
                        continue  # not in this view at all: says nothing
                    if not hidden_by_others(cal, spec, pos, others, s.partly_hidden):
                        hider = None
                        break  # this view would have shown it
                    hider = _nearest_hider(cal, pos, located)
                if hider is not None:
                    # a lost object is most likely near where it was last believed to be
                    w = 1.0 if last is None else float(np.exp(
                        -np.sum((pos[:2] - last[:2]) ** 2) / (2 * s.lost_spread_m ** 2)))
                    votes[hider] = votes.get(hider, 0.0) + w
    return votes


def _nearest_hider(cal: StereoCalibration, pos: np.ndarray,
                   located: Mapping[str, np.ndarray]) -> str | None:
    """The located object nearest to the line of sight from the left eye to ``pos`` and in
    front of it."""
    eye = cal.left.position
    ray = pos - eye
    dist = float(np.linalg.norm(ray))
    ray /= dist
    best, best_d = None, np.inf
    for o, p in located.items():
        v = p - eye
        along = float(v @ ray)
        if not 0 < along < dist:
            continue
        off = float(np.linalg.norm(v - along * ray))
        if off < best_d:
            best, best_d = o, off
    return best
