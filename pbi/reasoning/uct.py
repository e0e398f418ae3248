"""UCT (Kocsis and Szepesvári, 2006) over a ground model, sampling outcomes: a baseline for PRADA
(Lang and Toussaint, JAIR 2010).

A search tree over (exact state, depth) nodes. Each iteration descends from the root choosing

    a* = argmax_a  Q(s,d,a) + c·Σγ · sqrt(ln n(s,d) / n(s,d,a))      (untried actions first),

samples the successor s' ~ P(·|s,a) of the ground model (noise as no change), and at the first
new node finishes with a uniformly random rollout to depth H. The return of the step from depth
d is w_{d+1} R(s') − κ + (return from s'), so the root's Q estimates Σ_{t=1}^{H} w_t R(s_t) − κ·k
(w_t = γ^t and κ = 0 by default; :mod:`pbi.reasoning.decision`). Besides the applicable actions
every node has ``stop`` (value R(s) Σ_{t>d} w_t: do nothing more), and goal states are
absorbing with reward 1. The exploration constant is c scaled by the largest possible return
Σ_t w_t. The search runs for ``time_limit_s`` seconds, or
``samples`` iterations without a time limit.
"""

from __future__ import annotations

import math
import time

import numpy as np

from pbi.reasoning.decision import (
    BasePlanner,
    Decision,
    PlannerSettings,
    already_reached,
    objective_weights,
)
from pbi.reasoning.goals import GroundGoal
from pbi.reasoning.ground import GroundModel

STOP = -1


class _Search:
    def __init__(self, model: GroundModel, goal: GroundGoal, settings: PlannerSettings,
                 rng: np.random.Generator) -> None:
        self.model = model
        self.goal = goal
        self.s = settings
        self.rng = rng
        self.H = settings.horizon
        self.w, self.tail, self.cost = objective_weights(settings.horizon, settings.gamma,
                                                         settings.objective)
        self.c = settings.uct_c * self.tail[0]
        self.nodes: dict[tuple[int, int], dict] = {}
        self._reward: dict[int, float] = {}
        self._goal: dict[int, bool] = {}
        self._app: dict[int, list[int]] = {}

    def reward(self, bits: int) -> float:
        r = self._reward.get(bits)
        if r is None:
            r = self._reward[bits] = self.goal.reward_bits(self.model, bits)
        return r

    def is_goal(self, bits: int) -> bool:
        g = self._goal.get(bits)
        if g is None:
            g = self._goal[bits] = self.goal.satisfied(self.model, bits)
        return g

    def actions(self, bits: int) -> list[int]:
        a = self._app.get(bits)
        if a is None:
            a = self._app[bits] = self.model.applicable(bits)
        return a

    def rollout(self, bits: int, d: int) -> float:
        total = 0.0
        while d < self.H:
            if self.is_goal(bits):
                return total + self.tail[d]
            acts = self.actions(bits)
            if not acts:
                return total + self.reward(bits) * self.tail[d]
            a = acts[int(self.rng.integers(len(acts)))]
            bits = self.model.sample(bits, a, self.rng)
            d += 1
            total += self.w[d] * self.reward(bits) - self.cost
        return total

    def simulate(self, bits: int, d: int) -> float:
        if d >= self.H:
            return 0.0
        if self.is_goal(bits):
            return self.tail[d]
        key = (bits, d)
        node = self.nodes.get(key)
        if node is None:
            acts = [STOP] + self.actions(bits)
            node = self.nodes[key] = {"n": 0, "acts": acts, "na": [0] * len(acts),
                                      "q": [0.0] * len(acts)}
            return self.rollout(bits, d)
        n = node["n"]
        best, best_k = -math.inf, 0
        for k in range(len(node["acts"])):
            na = node["na"][k]
            if na == 0:
                score = math.inf
            else:
                score = node["q"][k] + self.c * math.sqrt(math.log(n + 1) / na)
            if score > best:
                best, best_k = score, k
        a = node["acts"][best_k]
        if a == STOP:
            ret = self.reward(bits) * self.tail[d]
        else:
            nxt = self.model.sample(bits, a, self.rng)
            ret = self.w[d + 1] * self.reward(nxt) - self.cost + self.simulate(nxt, d + 1)
        node["n"] = n + 1
        node["na"][best_k] += 1
        node["q"][best_k] += (ret - node["q"][best_k]) / node["na"][best_k]
        return ret

    def plan(self, bits: int) -> list[int]:
        out = []
        d = 0
        while d < self.H:
            node = self.nodes.get((bits, d))
            if node is None or node["n"] == 0:
                break
            k = max(range(len(node["acts"])), key=lambda k: (node["na"][k], node["q"][k]))
            a = node["acts"][k]
            if a == STOP:
                break
            out.append(a)
            dist = self.model.outcomes(bits, a)
            bits = max(dist)[1]
            d += 1
        return out


class Uct(BasePlanner):
    """The UCT planner (see the module docstring)."""

    name = "uct"

    def decide(self, model: GroundModel, goal: GroundGoal, bits: int) -> Decision:
        """The next action from the exact state ``bits`` (see the module docstring)."""
        start = time.perf_counter()
        if (reached := already_reached(model, goal, bits, start)) is not None:
            return reached
        search = _Search(model, goal, self.settings, self.rng)
        limit = self.settings.time_limit_s
        it = 0
        while True:
            search.simulate(bits, 0)
            it += 1
            if limit is not None:
                if time.perf_counter() - start >= limit:
                    break
            elif it >= self.settings.samples:
                break
        root = search.nodes[(bits, 0)]
        k = max(range(len(root["acts"])), key=lambda k: root["q"][k] if root["na"][k] else
                -math.inf)
        value = root["q"][k]
        if root["acts"][k] == STOP:
            return Decision(None, (), value, "no plan found improves on doing nothing",
                            time.perf_counter() - start)
        plan = [root["acts"][k]]
        nxt = max(model.outcomes(bits, plan[0]))[1]
        plan += search.plan(nxt)[: self.settings.horizon - 1] if (nxt, 1) in search.nodes else []
        names = tuple(model.actions[a] for a in plan)
        return Decision(names[0], names, value, None, time.perf_counter() - start)
