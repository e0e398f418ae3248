"""The agent loop: perceive → relational state → plan → act → perceive again → replan.

One run, for a scene, a goal and a rule set:

    s_0 = executor.reset(world)                      (perception in the view posture)
    for k = 0, 1, ..., max_steps − 1:
        if goal(s_k): stop — "goal_reached"
        d_k = planner(rules, goal, s_k)              (PRADA over the ground rules, DESIGN.md §7)
        if d_k has no action: stop — "no_plan"       (goal unreachable or nothing helps)
        s_{k+1} = executor.act(d_k.action)           (grab/puton, then perception again)
    at the end: "goal_reached" if goal(s_K) else "step_budget"

Replanning after every action is what makes the loop robust: a failed grasp, a toppled pile or
a misperceived object simply gives another state to plan from. The goal is judged on the
*perceived* state, as the agent knows no other.

Every step is one JSON line of ``steps.jsonl`` in the run folder (written and flushed as it
happens): the state, the planner's decision (action, plan, value, time), the executor's report
(for the simulated robot: the motor routine's result), the next state and the wall-clock
timings. ``summary.json`` holds the outcome. The planner is seeded with the run's seed, the
executor with a seed derived from it, so a run is reproducible.
"""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pbi.agent.executor import Executor
from pbi.errors import PbiError, SettingError
from pbi.reasoning.goals import Goal
from pbi.reasoning.planner import (
    DEFAULT_PLANNER,
    PLANNERS,
    PlannerSettings,
    make_planner,
    plan_state,
    with_time_limit,
)
from pbi.symbols.literal import parse_atom
from pbi.symbols.rules import RuleSet
from pbi.symbols.state import State, write_atomically

log = logging.getLogger(__name__)

OUTCOMES = ("goal_reached", "no_plan", "step_budget")


@dataclass(frozen=True)
class AgentSettings:
    """The loop's budget, the planner by name and its settings (defaults: DESIGN.md §7; a
    planner that searches until a time limit gets the default one when ``planning`` sets
    none)."""

    max_steps: int = 10
    planner: str = DEFAULT_PLANNER
    planning: PlannerSettings = field(default_factory=PlannerSettings)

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

    def to_json(self) -> dict:
        return {"outcome": self.outcome, "goal_reached": self.goal_reached,
                "steps": self.steps, "actions": list(self.actions), "reason": self.reason,
                "final_state": self.final_state.to_json(),
                "timings": {"wall_s": round(self.wall_s, 3),
                            "plan_s_total": round(self.plan_s_total, 3),
                            "act_s_total": round(self.act_s_total, 3)},
                "files": self.files}


class InProcessPlanner:
    """pbi.reasoning's planner (the registry's default planner unless told) called in this
    process."""

    def __init__(self, rules: RuleSet, goal, settings: AgentSettings, seed: int):
        self.rules = rules
        self.goal = goal
        self.planner = make_planner(settings.planner,
                                    with_time_limit(settings.planner, settings.planning),
                                    seed=seed)

    def decide(self, state: State) -> dict:
        return plan_state(self.planner, self.rules, self.goal, state).to_json()


def agent_seeds(seed: int) -> tuple[int, int]:
    """(planner seed, executor seed) of a run with ``seed``."""
    a, b = np.random.SeedSequence(seed).generate_state(2, np.uint32)
    return int(a), int(b)


def run_agent(executor: Executor, world: object, goal: Goal,
              decide: Callable[[State], dict], out_dir: Path, max_steps: int,
              on_step: Callable[[StepRecord], None] | None = None) -> RunSummary:
    """Run the loop (module docstring); writes ``steps.jsonl`` and ``summary.json`` in
    ``out_dir``. ``decide(state)`` returns a planner answer as in formats.md ("Planner
    service")."""
    out_dir.mkdir(parents=True, exist_ok=True)
    steps_path = out_dir / "steps.jsonl"
    t_start = time.perf_counter()
    state = executor.reset(world)
    log.info("initial state: %s", sorted(str(a) for a in state.facts))
    actions: list[str] = []
    plan_total = act_total = 0.0
    outcome, reason = "step_budget", None
    with open(steps_path, "w") as f:
        f.write(json.dumps({"step": "reset", "state": state.to_json(),
                            "result": executor.report}) + "\n")
        f.flush()
        for k in range(max_steps):
            if goal.satisfied(state):
                outcome = "goal_reached"
                break
            t0 = time.perf_counter()
            decision = decide(state)
            plan_s = time.perf_counter() - t0
            plan_total += plan_s
            action = decision.get("action")
            if action is None:
                outcome, reason = "no_plan", decision.get("reason", "no plan")
                f.write(json.dumps({"step": k, "state": state.to_json(), "action": None,
                                    "decision": decision,
                                    "timings": {"plan_s": round(plan_s, 6)}}) + "\n")
                f.flush()
                break
            t1 = time.perf_counter()
            nxt = executor.act(parse_atom(action, "planner answer: action"))
            act_s = time.perf_counter() - t1
            act_total += act_s
            rec = StepRecord(k, state, decision, dict(executor.report), nxt, plan_s, act_s)
            f.write(json.dumps(rec.to_json()) + "\n")
            f.flush()
            os.fsync(f.fileno())
            log.info("step %d: %s -> %s", k, action, executor.report.get("success", ""))
            if on_step:
                on_step(rec)
            actions.append(action)
            state = nxt
        else:
            if goal.satisfied(state):
                outcome = "goal_reached"
    summary = RunSummary(outcome, goal.satisfied(state), len(actions), tuple(actions), state,
                         reason, time.perf_counter() - t_start, plan_total, act_total,
                         {"steps": steps_path.name})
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
    def __init__(self, rules_path: str, goal_path: str, settings: AgentSettings, seed: int):
        cmd = [sys.executable, "-m", "pbi.cli.main", "plan", "--rules", str(rules_path),
               "--goal", str(goal_path), "--serve", "--planner", settings.planner,
               "--seed", str(seed), "--horizon", str(settings.planning.horizon),
               "--samples", str(settings.planning.samples),
               "--gamma", str(settings.planning.gamma)]
        if settings.planning.time_limit_s is not None:  # else the service's default limit
            cmd += ["--time-limit", str(settings.planning.time_limit_s)]
        self.process = subprocess.Popen(cmd, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                        text=True, bufsize=1)

    def decide(self, state: State) -> dict:
        assert self.process.stdin is not None and self.process.stdout is not None
        self.process.stdin.write(json.dumps({"state": state.to_json()}) + "\n")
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
