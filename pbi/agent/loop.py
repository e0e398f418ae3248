"""The agent loop: perceive → relational belief → plan → act → perceive again → replan.

One run, for a scene, a goal and a rule set:

    s_0 = executor.reset(world)                      (perception in the view posture)
    for k = 0, 1, ..., max_steps − 1:
        while a look can change the belief:         (pbi.agent.looking.next_look)
            s_k = executor.look(view)                (another view of the stereo rig)
        if goal(s_k): stop — "goal_reached"          (after the views a goal check asks for)
        d_k = planner(rules, goal, b_k)              (PRADA by default: DESIGN.md §7)
        (before planning, an object lying on the table is grabbed, and then put on the
         table, to stand it up: pbi.agent.standing; after a grab that found no usable motion
         plan because of a neighbour, the top of the neighbour's pile is put on the table, to
         make room: pbi.agent.room)
        (the planner is asked for a plan without the actions that were not attempted, or
         found no usable motion plan, in a state with the same facts before: they would end
         the same way again; if it answers one anyway, d_k has no action)
        if d_k has no action:                        (a diagnosis, not an end)
            look from a view not taken since the last action, else
            with an object in the hand, put it on the table (puton(t): a new grasp and a
            new state to plan from), else
            take an action that reveals a hidden object (pbi.agent.looking.reveal_action:
            a pile's top is grabbed; while the object is still not seen, it is set aside on
            the table and the next top revealed, before the planner would build again),
            else stop — "no_plan": nothing can change the belief
        s_{k+1} = executor.act(d_k.action)           (grab/puton, then perception again)
    at the end: "goal_reached" if goal(s_K) else "step_budget"

The planner gets the belief b_k itself (formats.md, "Beliefs"): the state with the marginals of
the uncertain literals and the presence of hypothesised objects, when the executor keeps one
(the robot's, :attr:`relational`); PRADA's frontier starts from those marginals, the planners
that search exact states take its most likely state (:mod:`pbi.reasoning.beliefs`).
``AgentSettings(plan_from_beliefs=False)`` gives the planner the most probable state s_k instead.
Replanning after every action is what makes the loop robust: a failed grasp, a toppled pile or
a misperceived object simply gives another state to plan from. The goal is judged on the
*perceived* state (the most probable state of the robot's belief), as the agent knows no
other; an executor that can look (the robot's) declares it reached only after the views that
:func:`~pbi.agent.looking.next_look` asks for. Executors without views (the symbolic one)
never look.

Every step is one JSON line of ``steps.jsonl`` in the run folder (written and flushed as it
happens): the state, the planner's decision (action, plan, value, time), the executor's report
(for the simulated robot: the motor routine's result and the belief), the next state and the
wall-clock timings; a look is a line ``{"step": "look", "view", "why", "state", "result"}``.
``summary.json`` holds the outcome and why the run stopped (``stopped_because``, with the
last no-plan ``diagnosis``). The planner is seeded with the run's seed, the executor with a
seed derived from it, so a run is reproducible.
"""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO, cast

import numpy as np

from pbi.agent.executor import Executor
from pbi.agent.looking import LookingExecutor, diagnosis, next_look, reveal_action, unlocated
from pbi.agent.room import make_room_action
from pbi.agent.standing import stand_up_action
from pbi.errors import PbiError, SettingError
from pbi.reasoning.goals import Goal
from pbi.reasoning.planner import (
    AGENT_PLANNER,
    PLANNERS,
    PlannerSettings,
    make_planner,
    plan_state,
    with_time_limit,
)
from pbi.robot.description import TABLE
from pbi.symbols.literal import parse_atom
from pbi.symbols.rules import RuleSet
from pbi.symbols.state import State, write_atomically

log = logging.getLogger(__name__)

OUTCOMES = ("goal_reached", "no_plan", "step_budget")
#: the "step" of a line of steps.jsonl written by a look from another view
LOOK = "look"


@dataclass(frozen=True)
class AgentSettings:
    """The loop's budget, the planner by name and its settings (defaults: DESIGN.md §7; a
    planner that searches until a time limit gets the default one when ``planning`` sets
    none)."""

    max_steps: int = 10
    planner: str = AGENT_PLANNER
    planning: PlannerSettings = field(default_factory=PlannerSettings)
    #: plan from the belief's marginals (else from its most probable state)
    plan_from_beliefs: bool = True

    def __post_init__(self) -> None:
        if not (isinstance(self.max_steps, int) and self.max_steps >= 1):
            raise SettingError("max_steps", f"expected an integer ≥ 1, got {self.max_steps}")
        if self.planner not in PLANNERS:
            raise SettingError("planner", f"expected one of {', '.join(PLANNERS)}, got "
                                          f"{self.planner!r}")


@dataclass(frozen=True)
class StepRecord:
    """One step of a run (one line of ``steps.jsonl``)."""

    step: int
    state: State
    decision: dict
    result: dict
    next: State
    plan_s: float
    act_s: float

    def to_json(self) -> dict:
        return {"step": self.step, "state": self.state.to_json(),
                "action": self.decision.get("action"), "decision": self.decision,
                "result": self.result, "next": self.next.to_json(),
                "timings": {"plan_s": round(self.plan_s, 6), "act_s": round(self.act_s, 6)}}


@dataclass(frozen=True)
class RunSummary:
    outcome: str  # one of OUTCOMES
    goal_reached: bool
    steps: int
    actions: tuple[str, ...]
    final_state: State
    reason: str | None = None  # the planner's reason when it gave no action
    wall_s: float = 0.0
    plan_s_total: float = 0.0
    act_s_total: float = 0.0
    files: dict = field(default_factory=dict)
    stopped_because: str = ""
    diagnosis: dict | None = None
    looks: int = 0
    look_s_total: float = 0.0  # wall-clock seconds of the looks
    look_sim_s_total: float = 0.0  # simulated (robot) seconds of the looks
    act_sim_s_total: float = 0.0
    reveals: int = 0

    def to_json(self) -> dict:
        return {"outcome": self.outcome, "goal_reached": self.goal_reached,
                "stopped_because": self.stopped_because, "diagnosis": self.diagnosis,
                "steps": self.steps, "actions": list(self.actions), "reason": self.reason,
                "looks": self.looks, "reveals": self.reveals,
                "final_state": self.final_state.to_json(),
                "timings": {"wall_s": round(self.wall_s, 3),
                            "plan_s_total": round(self.plan_s_total, 3),
                            "act_s_total": round(self.act_s_total, 3),
                            "act_sim_s_total": round(self.act_sim_s_total, 3),
                            "look_s_total": round(self.look_s_total, 3),
                            "look_sim_s_total": round(self.look_sim_s_total, 3)},
                "files": self.files}


class InProcessPlanner:
    """pbi.reasoning's planner (the registry's default planner unless told) called in this
    process."""

    def __init__(self, rules: RuleSet, goal: Goal, settings: AgentSettings, seed: int) -> None:
        self.rules = rules
        self.goal = goal
        self.planner = make_planner(settings.planner,
                                    with_time_limit(settings.planner, settings.planning),
                                    seed=seed)

    def decide(self, state: State, exclude: Sequence[str] = ()) -> dict:
        return plan_state(self.planner, self.rules, self.goal, state, exclude).to_json()


def agent_seeds(seed: int) -> tuple[int, int]:
    """(planner seed, executor seed) of a run with ``seed``."""
    a, b = np.random.SeedSequence(seed).generate_state(2, np.uint32)
    return int(a), int(b)


def planning_state(executor: Executor, state: State) -> State:
    """What the planner plans from: the executor's relational belief (with its marginals and
    presences) when it keeps one, else ``state``."""
    rel = getattr(executor, "relational", None)
    if rel is None:
        return state
    return State.from_json(rel.json, "belief")


Futile = dict[tuple[frozenset[str], str], str]
UNREACHABLE = "had no usable motion plan"


def _about(facts: frozenset[str], obj: str) -> frozenset[str]:
    """The facts that name ``obj``."""
    return frozenset(f for f in facts if obj in parse_atom(f).args)


def _exclusions(facts: frozenset[str], futile: Futile) -> tuple[list[str], list[str]]:
    """The actions the planner is asked to plan without, in a state with ``facts``: those that
    ended, in a state with the same facts, in a way they would end again (``here``), and the
    grabs that found no usable motion plan in another state, of an object whose own facts
    are those of then (``carried``: nothing was put on it, it was not moved; the planner
    then builds around it). A plan without ``carried`` is asked for first."""
    here = sorted({a for f, a in futile if f == facts})
    carried = sorted({a for (f, a), how in futile.items()
                      if a not in here and a.startswith("grab(") and how == UNREACHABLE
                      and _about(f, a[len("grab("):-1]) == _about(facts, a[len("grab("):-1])})
    return here, carried


def _unless_futile(decision: dict, facts: frozenset[str], futile: Futile) -> dict:
    """The planner's answer, or a no-plan answer when its action ended, in a state with the
    same facts, in a way it would end again (:func:`_note_futile`)."""
    action = decision.get("action")
    if action is None or (facts, action) not in futile:
        return decision
    return {**decision, "action": None,
            "reason": f"{action} {futile[facts, action]} the last time in this state"}


def _set_down(state: State, facts: frozenset[str], futile: Futile) -> tuple[str, str] | None:
    """puton(t) with its reason when the hand holds an object and no plan goes on from here
    (a place that found no usable motion plan keeps the object in the hand); None when the
    hand is empty or puton(t) ended as it would again in this state."""
    held = sorted(f[len("inhand("):-1] for f in facts if f.startswith("inhand("))
    action = f"puton({TABLE})"
    if not held or (facts, action) in futile:
        return None
    return action, f"set down: the hand holds {held[0]} and no plan goes on from here"


def _decide_excluding(decide: Callable[[State, Sequence[str]], dict], state: State,
                      facts: frozenset[str], futile: Futile) -> dict:
    """The planner's answer for ``state`` with the loop's exclusions (:func:`_exclusions`):
    without the carried ones too when that gives a plan, else without those of this state
    only."""
    here, carried = _exclusions(facts, futile)
    excluded = here + carried
    decision = decide(state, excluded)
    if carried and decision.get("action") is None:  # no plan around them
        excluded = here
        decision = decide(state, excluded)
    return {**decision, "excluded": excluded} if excluded else decision


#: the reflexes whose grab is followed by puton(t): the decision's key -> what the puton does
#: (a reveal's only while an object is still not located: the rest of the pile may hide it)
LIFTING = {"stand_up": "stand up: {} upright on the table",
           "make_room": "make room: {} on the table, away from the others",
           "reveal": "reveal: {} set aside on the table, as {} is still not seen"}


class _Reflexes:
    """What the loop remembers of its actions, and the reflexes below planning: standing up
    what lies on its side (:mod:`pbi.agent.standing`) and making room for a grab
    (:mod:`pbi.agent.room`)."""

    def __init__(self) -> None:
        self.futile: Futile = {}  # (a state's facts, an action) -> how it ended there
        self.obstacles: Futile = {}  # (facts, action) -> the object its plan came closest to
        self.lifted: tuple[str, str] | None = None  # an object a reflex grabbed, its key
        self.roomed: set[str] = set()  # objects moved to make room
        self.revealed: set[str] = set()  # objects grabbed to reveal a hidden one
        self.revealing = False  # the last action set aside an object a reveal lifted
        self.unblocked: str | None = None  # the grab that room is being made for
        self.room_made = False  # the last action put an object on the table to make room

    def choose(self, executor: LookingExecutor, state: State, facts: frozenset[str]
               ) -> tuple[str, str, str] | None:
        """A reflex's action with its decision key and reason, else None (then the planner
        decides): puton(t) when a reflex has just lifted an object and the hand holds it (after
        a reveal, while an object is still not located); the next reveal after such a
        set-aside, while an object is still not located (the rest of the pile may hide it,
        and the planner would put the lifted object back where it hid it); the grab that
        room was just made for; the stand-up reflex's grab; a grab that makes room. None
        too when the action ended, in a state with these facts, as it would again."""
        lifted, self.lifted = self.lifted, None
        revealing, self.revealing = self.revealing, False
        empty = not any(f.startswith("inhand(") for f in facts)
        unseen = ", ".join(unlocated(executor))
        reflex: tuple[str, str, str] | None = None
        if lifted is not None and f"inhand({lifted[0]})" in facts and (
                lifted[1] != "reveal" or unseen):
            reflex = (f"puton({TABLE})", lifted[1],
                      LIFTING[lifted[1]].format(lifted[0], unseen))
        elif revealing and unseen and empty and (
                reveal := reveal_action(executor, state, done=frozenset(self.revealed))):
            reflex = reveal[0], "reveal", reveal[1]
        elif self.unblocked is not None and self.room_made and empty:
            # the room is made: the grab it was made for, before the planner can undo it
            reflex = self.unblocked, "retry", f"{self.unblocked} again, now that there is room"
            self.unblocked = None
        elif (stand := stand_up_action(executor, state)) is not None:
            reflex = stand[0], "stand_up", stand[1]
        if reflex is None or (facts, reflex[0]) in self.futile:
            blocked = {a: o for (f, a), o in self.obstacles.items() if f == facts}
            room = make_room_action(state, blocked, self.roomed)
            if room is None:
                return None
            reflex, self.unblocked = (room[0], "make_room", room[1]), room[2]
            self.roomed.add(room[0][len("grab("):-1])
            for done in [fa for fa in self.futile if fa[1] == self.unblocked]:
                del self.futile[done]  # tried again once the room is made
        return reflex

    def after(self, facts: frozenset[str], decision: dict, action: str, report: dict) -> None:
        """Note how ``action``, taken in a state with ``facts``, ended: an action the robot did
        not attempt (a grab with a full hand, a puton with an empty one) or found no usable
        motion plan for would end the same way in a state with the same facts (with the
        object its plan came closest to, when the robot names one); a reflex's grab is
        followed by puton(t)."""
        if report.get("not_attempted"):
            self.futile[facts, action] = f"was not attempted ({report['not_attempted']})"
        elif report.get("reason") == "unreachable":
            self.futile[facts, action] = UNREACHABLE
            if report.get("obstacle"):
                self.obstacles[facts, action] = str(report["obstacle"])
        if action.startswith("grab("):
            self.lifted = next(((action[len("grab("):-1], key) for key in LIFTING
                                if key in decision), None)
            if "reveal" in decision:
                self.revealed.add(action[len("grab("):-1])
        self.room_made = "make_room" in decision and action.startswith("puton(")
        self.revealing = "reveal" in decision and action.startswith("puton(")


def run_agent(executor: Executor, world: object, goal: Goal,
              decide: Callable[[State, Sequence[str]], dict], out_dir: Path, max_steps: int,
              on_step: Callable[[StepRecord], None] | None = None,
              plan_from_beliefs: bool = True) -> RunSummary:
    """Run the loop (module docstring); writes ``steps.jsonl`` and ``summary.json`` in
    ``out_dir``. ``decide(state)`` returns a planner answer as in formats.md ("Planner
    service"); it gets the belief (:func:`planning_state`) if ``plan_from_beliefs``, and the
    actions its plan must not contain (:func:`_exclusions`)."""
    out_dir.mkdir(parents=True, exist_ok=True)
    steps_path = out_dir / "steps.jsonl"
    t_start = time.perf_counter()
    state = executor.reset(world)
    log.info("initial state: %s", sorted(str(a) for a in state.facts))
    actions: list[str] = []
    totals = {"plan": 0.0, "act": 0.0, "act_sim": 0.0, "look": 0.0, "look_sim": 0.0}
    looks = 0
    reflexes = _Reflexes()
    futile = reflexes.futile  # (a state's facts, an action) -> how the action ended there
    outcome, reason, why, diag = "step_budget", None, "", None
    can_look = callable(getattr(executor, "look", None))
    # read only when can_look: an executor that looks has what looking reads
    looker = cast(LookingExecutor, executor)

    def write(f: TextIO, obj: dict, sync: bool = False) -> None:
        f.write(json.dumps(obj) + "\n")
        f.flush()
        if sync:
            os.fsync(f.fileno())

    def look(f: TextIO, view: str, why_: str) -> State:
        nonlocal looks
        t0 = time.perf_counter()
        nxt = looker.look(view)
        totals["look"] += time.perf_counter() - t0
        totals["look_sim"] += float(executor.report.get("sim_s", 0.0))
        looks += 1
        log.info("look from %s: %s", view, why_)
        write(f, {"step": LOOK, "view": view, "why": why_, "state": nxt.to_json(),
                  "result": executor.report})
        return nxt

    with open(steps_path, "w") as f:
        write(f, {"step": "reset", "state": state.to_json(), "result": executor.report})
        k = 0
        while True:
            while can_look:
                wanted = next_look(looker, goal.satisfied(state))
                if wanted is None:
                    break
                state = look(f, wanted.view, wanted.why)
            if goal.satisfied(state):
                outcome, why = "goal_reached", "the goal holds in the perceived state"
                break
            if k >= max_steps:
                why = f"the step budget of {max_steps} actions is spent"
                break
            t0 = time.perf_counter()
            facts = frozenset(str(a) for a in state.facts)
            reflex = reflexes.choose(looker, state, facts) if can_look else None
            decision: dict
            if reflex is not None:
                decision = {"action": reflex[0], "plan": [reflex[0]], "value": 0.0,
                            "time_s": 0.0, reflex[1]: reflex[2]}
            else:
                decision = _decide_excluding(
                    decide, planning_state(executor, state) if plan_from_beliefs else state,
                    facts, futile)
            plan_s = time.perf_counter() - t0
            totals["plan"] += plan_s
            decision = _unless_futile(decision, facts, futile)
            action = decision.get("action")
            if action is None:
                diag = diagnosis(decision, getattr(executor, "relational", None))
                decision = {**decision, "diagnosis": diag}
                write(f, {"step": k, "state": state.to_json(), "action": None,
                          "decision": decision, "timings": {"plan_s": round(plan_s, 6)}})
                remaining = [v for v in getattr(executor, "views", ()) if
                             v not in looker.looked] if can_look else []
                if remaining:  # looking again may change the belief: then replan
                    state = look(f, remaining[0], "no plan: " + decision.get("reason", ""))
                    continue
                set_down = _set_down(state, facts, futile)
                reveal = set_down or (reveal_action(looker, state,
                                                    done=frozenset(reflexes.revealed))
                                      if can_look else None)
                if reveal is None:
                    outcome, reason = "no_plan", decision.get("reason", "no plan")
                    why = ("no plan, and nothing can change the belief: every view was taken"
                           " since the last action and no action reveals a hidden object"
                           if can_look else "no plan")
                    break
                action, why_reveal = reveal
                decision = {"action": action, "plan": [action], "value": 0.0, "time_s": 0.0,
                            "set_down" if set_down else "reveal": why_reveal, "diagnosis": diag}
            t1 = time.perf_counter()
            nxt = executor.act(parse_atom(action, "planner answer: action"))
            act_s = time.perf_counter() - t1
            totals["act"] += act_s
            totals["act_sim"] += float(executor.report.get("sim_s", 0.0))
            reflexes.after(facts, decision, action, executor.report)
            rec = StepRecord(k, state, decision, dict(executor.report), nxt, plan_s, act_s)
            write(f, rec.to_json(), sync=True)
            log.info("step %d: %s -> %s", k, action, executor.report.get("success", ""))
            if on_step:
                on_step(rec)
            actions.append(action)
            state = nxt
            k += 1
    summary = RunSummary(outcome, goal.satisfied(state), len(actions), tuple(actions), state,
                         reason, time.perf_counter() - t_start, totals["plan"], totals["act"],
                         {"steps": steps_path.name}, why, diag, looks, totals["look"],
                         totals["look_sim"], totals["act_sim"], len(reflexes.revealed))
    return summary


def write_summary(summary: RunSummary, out_dir: Path, extra: dict | None = None) -> Path:
    """``summary.json`` in ``out_dir`` (atomic)."""
    obj = summary.to_json()
    obj.update(extra or {})
    path = out_dir / "summary.json"
    write_atomically(path, json.dumps(obj, indent=1) + "\n")
    return path


class ServicePlanner:
    """The planner service (formats.md, "Planner service") in a child process: one request
    ``{"state": STATE}`` a line on its stdin, one answer a line on its stdout."""
    def __init__(self, rules_path: str, goal_path: str, settings: AgentSettings, seed: int) -> None:
        cmd = [sys.executable, "-m", "pbi.cli.main", "plan", "--rules", str(rules_path),
               "--goal", str(goal_path), "--serve", "--planner", settings.planner,
               "--seed", str(seed), "--horizon", str(settings.planning.horizon),
               "--samples", str(settings.planning.samples),
               "--gamma", str(settings.planning.gamma)]
        if settings.planning.time_limit_s is not None:  # else the service's default limit
            cmd += ["--time-limit", str(settings.planning.time_limit_s)]
        self.process = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                        text=True, bufsize=1)

    def decide(self, state: State, exclude: Sequence[str] = ()) -> dict:
        assert self.process.stdin is not None and self.process.stdout is not None
        request: dict = {"state": state.to_json()}
        if exclude:
            request["exclude"] = list(exclude)
        self.process.stdin.write(json.dumps(request) + "\n")
        self.process.stdin.flush()
        line = self.process.stdout.readline()
        if not line:
            raise PbiError(f"the planner service ended (exit status {self.process.wait()})")
        answer = json.loads(line)
        if "error" in answer:
            raise PbiError(f"planner service: {answer['error']}")
        return answer

    def close(self) -> None:
        if self.process.stdin:
            self.process.stdin.close()
        self.process.wait(timeout=30)
