"""What every planner answers, the settings the planners share, and their common objective.

A planner has ``decide(model, goal, bits) -> Decision``: given a ground model
(:mod:`pbi.reasoning.ground`), a compiled goal (:mod:`pbi.reasoning.goals`) and the exact
current state, it returns the next action and the plan it belongs to, or no action with a
reason. Replanning after every action is the caller's loop (the service, the simulator, the
agent). The planners by name are in :mod:`pbi.reasoning.registry`.

All planners of the PRADA family and the UCT and SST baselines maximise the same objective over
a horizon H,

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
from typing import Protocol

import numpy as np

from pbi.errors import InputError
from pbi.reasoning.goals import GroundGoal
from pbi.reasoning.ground import GroundModel
from pbi.reasoning.grounding import GroundingCache

OBJECTIVES = ("discounted", "final")
GOAL_REACHED = "the goal is already reached"


@dataclass(frozen=True)
class Diagnosis:
    """Why there is no plan while the goal does not hold (formats.md, "Planner service"):
    the goal literals no sampled sequence made likely, and the objects whose support is
    unknown."""

    unreached: tuple[str, ...] = ()
    unsupported: tuple[str, ...] = ()

    def to_json(self) -> dict:
        return {"unreached": list(self.unreached), "unsupported": list(self.unsupported)}


@dataclass(frozen=True)
class Decision:
    """The next ``action`` (None with a ``reason`` when there is no sensible plan; then, unless
    the goal is reached, a ``diagnosis``)."""

    action: str | None
    plan: tuple[str, ...]
    value: float
    reason: str | None
    time_s: float
    diagnosis: Diagnosis | None = None

    def to_json(self) -> dict:
        """The planner service's answer."""
        out: dict = {"action": self.action, "plan": list(self.plan),
                     "value": round(float(self.value), 6), "time_s": round(self.time_s, 6)}
        if self.action is None:
            out["reason"] = self.reason or "no plan"
            if self.diagnosis is not None:
                out["diagnosis"] = self.diagnosis.to_json()
        return out


def already_reached(model: GroundModel, goal: GroundGoal, bits: int,
                    start: float) -> Decision | None:
    """The decision of every planner in a state where the goal holds (no action), else None;
    ``start``: the ``time.perf_counter()`` at which the decision began."""
    if goal.satisfied(model, bits):
        return Decision(None, (), 0.0, GOAL_REACHED, time.perf_counter() - start)
    return None


def _positive_int(name: str, value: object) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise InputError(name, f"expected a positive integer, got {value!r}")


@dataclass(frozen=True)
class PlannerSettings:
    """Settings of the planners (defaults: DESIGN.md §7), validated once on construction.

    Shared: ``horizon`` H, ``samples`` (PRADA: sampled action sequences; UCT: iterations when
    there is no time limit), ``gamma`` γ, ``time_limit_s`` (seconds per decision; None: no
    limit), ``objective``. PRADA: ``noise_spread`` (the mass its noise outcome spreads),
    ``leaf_value`` (a relaxed-distance value at the end of the sampled sequences) and
    ``max_horizon`` (the horizon doubles up to this while no sequence reaches the goal). UCT:
    ``uct_c`` (exploration constant). SST: ``sst_branching`` (sampled successors per action).
    Errors name the setting.
    """

    horizon: int = 5
    samples: int = 500
    gamma: float = 0.95
    time_limit_s: float | None = None
    noise_spread: float = 0.01
    uct_c: float = 0.25
    sst_branching: int = 2
    objective: str = "discounted"
    leaf_value: bool = False
    max_horizon: int | None = None

    def __post_init__(self) -> None:
        _positive_int("horizon", self.horizon)
        _positive_int("samples", self.samples)
        _positive_int("sst_branching", self.sst_branching)
        if not 0 < self.gamma <= 1:
            raise InputError("gamma", f"expected a discount in (0, 1], got {self.gamma}")
        if self.time_limit_s is not None and not self.time_limit_s > 0:
            raise InputError("time_limit_s", f"expected positive seconds or none, got "
                             f"{self.time_limit_s}")
        if not 0 <= self.noise_spread <= 0.5:
            raise InputError("noise_spread", f"expected a probability in [0, 0.5], got "
                             f"{self.noise_spread}")
        if not self.uct_c >= 0:
            raise InputError("uct_c", f"expected a non-negative constant, got {self.uct_c}")
        if self.max_horizon is not None:
            _positive_int("max_horizon", self.max_horizon)
            if self.max_horizon < self.horizon:
                raise InputError("max_horizon", f"expected at least the horizon "
                                 f"({self.horizon}), got {self.max_horizon}")
        if self.objective not in OBJECTIVES:
            raise InputError("objective", f"unknown objective {self.objective!r}; expected "
                             f"one of {', '.join(OBJECTIVES)}")


def objective_weights(horizon: int, gamma: float,
                      objective: str) -> tuple[list[float], list[float], float]:
    """(w, tail, κ): w[t] the weight of R(s_t) for t = 0..H (w[0] = 0), tail[k] = Σ_{t>k} w[t],
    and the cost κ per action."""
    if objective == "discounted":
        w = [0.0] + [gamma ** t for t in range(1, horizon + 1)]
        cost = 0.0
    elif objective == "final":
        w = [0.0] * horizon + [1.0]
        cost = 1e-3
    else:
        raise InputError("objective", f"unknown objective {objective!r}; expected one of "
                         f"{', '.join(OBJECTIVES)}")
    tail = [sum(w[k + 1:]) for k in range(horizon + 1)]
    return w, tail, cost


class Planner(Protocol):
    """What the registry's planners have in common."""

    name: str
    settings: PlannerSettings
    grounding: GroundingCache

    def decide(self, model: GroundModel, goal: GroundGoal, bits: int) -> Decision:
        """The next action for the exact state ``bits`` of ``model`` towards ``goal``."""
        ...


class BasePlanner:
    """The state every planner owns: its settings, its seeded random generator and the cache
    of its relational front end (rules grounded over the states it is asked about)."""

    name = "planner"

    def __init__(self, settings: PlannerSettings | None = None, seed: int = 0) -> None:
        self.settings = settings or PlannerSettings()
        self.rng = np.random.default_rng(seed)
        self.grounding = GroundingCache()
