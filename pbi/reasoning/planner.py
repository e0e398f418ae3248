"""What every planner answers, and the planners by name.

A planner has ``decide(model, goal, bits) -> Decision``: given a ground model
(:mod:`pbi.reasoning.ground`), a compiled goal (:mod:`pbi.reasoning.goals`) and the exact
current state, it returns the next action and the plan it belongs to, or no action with a
reason. Replanning after every action is the caller's loop (the service, the simulator, the
agent).

All planners maximise the same objective over a horizon H,

    V = Σ_{t=1}^{H} w_t R(s_t) − κ·(number of actions),

with R the goal's reward (1 in a goal state, less elsewhere) and a plan allowed to end early
(after which the state stays as it is). Two objectives:

- ``discounted`` (the default, DESIGN.md §7): w_t = γ^t, κ = 0 — reach the goal soon;
- ``final``: w_H = 1, all other w_t = 0, κ = 10⁻³ — maximise the goal reward at the horizon
  (for a goal, its probability within H actions, as the planning competition scores), the
  shortest such plan first.

Doing nothing has the value R(s_0) Σ_t w_t.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

PLANNERS = ("prada", "a-prada", "uct", "sst")
OBJECTIVES = ("discounted", "final")


@dataclass(frozen=True)
class Decision:
    """The next ``action`` (None with a ``reason`` when there is no sensible plan)."""

    action: str | None
    plan: tuple[str, ...]
    value: float
    reason: str | None
    time_s: float

    def to_json(self) -> dict:
        out: dict = {"action": self.action, "plan": list(self.plan),
                     "value": round(float(self.value), 6), "time_s": round(self.time_s, 6)}
        if self.action is None:
            out["reason"] = self.reason or "no plan"
        return out


def already_reached(model, goal, bits: int, start: float) -> Decision | None:
    """The decision of every planner in a state where the goal holds (no action), else None;
    ``start``: the ``time.perf_counter()`` at which the decision began."""
    if goal.satisfied(model, bits):
        return Decision(None, (), 0.0, "the goal is already reached",
                        time.perf_counter() - start)
    return None


@dataclass(frozen=True)
class PlannerSettings:
    """Settings shared by the planners (defaults: DESIGN.md §7)."""

    horizon: int = 5
    samples: int = 500
    gamma: float = 0.95
    time_limit_s: float | None = None
    noise_spread: float = 0.01
    uct_c: float = 0.25
    sst_branching: int = 2
    objective: str = "discounted"


def objective_weights(horizon: int, gamma: float, objective: str):
    """(w, tail, κ): w[t] the weight of R(s_t) for t = 0..H (w[0] = 0), tail[k] = Σ_{t>k} w[t],
    and the cost κ per action."""
    if objective == "discounted":
        w = [0.0] + [gamma ** t for t in range(1, horizon + 1)]
        cost = 0.0
    elif objective == "final":
        w = [0.0] * horizon + [1.0]
        cost = 1e-3
    else:
        raise ValueError(f"unknown objective {objective!r}; expected one of {OBJECTIVES}")
    tail = [sum(w[k + 1:]) for k in range(horizon + 1)]
    return w, tail, cost


def make_planner(name: str, settings: PlannerSettings | None = None, seed: int = 0):
    """The planner called ``name`` (one of :data:`PLANNERS`) with a seeded random generator."""
    settings = settings or PlannerSettings()
    if name in ("prada", "a-prada"):
        from pbi.reasoning.prada import Prada, PradaSettings

        return Prada(PradaSettings(settings.horizon, settings.samples, settings.gamma,
                                   settings.noise_spread, settings.time_limit_s,
                                   settings.objective),
                     seed=seed, adaptive=name == "a-prada")
    if name == "uct":
        from pbi.reasoning.uct import Uct

        return Uct(settings, seed=seed)
    if name == "sst":
        from pbi.reasoning.sst import Sst

        return Sst(settings, seed=seed)
    raise ValueError(f"unknown planner {name!r}; expected one of {', '.join(PLANNERS)}")


def plan_state(planner, rules, goal, state) -> Decision:
    """Ground ``rules`` over a relational ``state``, compile ``goal`` and decide."""
    from pbi.reasoning.goals import compile_goal, goal_literals
    from pbi.reasoning.ground import ground_rules

    model, bits = ground_rules(rules, state, goal_literals(goal, state))
    return planner.decide(model, compile_goal(goal, model, state), bits)
