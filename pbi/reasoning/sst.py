"""SST, sparse sampling trees (Kearns, Mansour, Ng, 2002), over a ground model: a baseline for
PRADA (Lang and Toussaint, JAIR 2010).

The value of an exact state s with d steps to go is estimated from b sampled successors per
action (noise as no change):

    V_0(s) = 0,
    V_d(s) = max( R(s) Σ_{k=1}^{d} γ^k,                                   (stop)
                  max_a (1/b) Σ_{i=1}^{b} [γ R(s_i) + γ V_{d−1}(s_i)] ),   s_i ~ P(·|s,a)

with goal states absorbing (V_d = Σ_{k=1}^{d} γ^k). Successors that coincide are evaluated once
with their multiplicity. The cost grows like (|A|·b)^d, so with a time limit the tree is built by
iterative deepening d = 1, 2, …, H and the deepest completed tree decides; without one it is
built to depth H directly.
"""

from __future__ import annotations

import time
from collections import Counter

import numpy as np

from pbi.reasoning.ground import GroundModel
from pbi.reasoning.planner import Decision, PlannerSettings


class _OutOfTime(Exception):
    pass


class Sst:
    """The SST planner (see the module docstring)."""

    name = "sst"

    def __init__(self, settings: PlannerSettings | None = None, seed: int = 0):
        self.settings = settings or PlannerSettings()
        self.rng = np.random.default_rng(seed)

    def decide(self, model: GroundModel, goal, bits: int) -> Decision:
        start = time.perf_counter()
        if goal.satisfied(model, bits):
            return Decision(None, (), 0.0, "the goal is already reached",
                            time.perf_counter() - start)
        s = self.settings
        g = s.gamma
        tail = [sum(g ** k for k in range(1, m + 1)) for m in range(s.horizon + 1)]
        deadline = None if s.time_limit_s is None else start + s.time_limit_s
        rewards: dict[int, float] = {}
        goals: dict[int, bool] = {}
        apps: dict[int, list[int]] = {}
        counter = [0]

        def reward(x: int) -> float:
            r = rewards.get(x)
            if r is None:
                r = rewards[x] = goal.reward_bits(model, x)
            return r

        def value(x: int, d: int) -> tuple[float, int | None]:
            counter[0] += 1
            if deadline is not None and counter[0] % 64 == 0 and time.perf_counter() > deadline:
                raise _OutOfTime
            if d == 0:
                return 0.0, None
            isg = goals.get(x)
            if isg is None:
                isg = goals[x] = goal.satisfied(model, x)
            if isg:
                return tail[d], None
            best, best_a = reward(x) * tail[d], None
            acts = apps.get(x)
            if acts is None:
                acts = apps[x] = model.applicable(x)
            for a in acts:
                samples = Counter(model.sample(x, a, self.rng) for _ in range(s.sst_branching))
                q = 0.0
                for y, m in samples.items():
                    q += m * (g * reward(y) + g * value(y, d - 1)[0])
                q /= s.sst_branching
                if q > best + 1e-12:
                    best, best_a = q, a
            return best, best_a

        result: tuple[float, int | None, int] | None = None
        depths = range(1, s.horizon + 1) if deadline is not None else [s.horizon]
        for d in depths:
            try:
                v, a = value(bits, d)
            except _OutOfTime:
                break
            result = (v, a, d)
        if result is None:
            return Decision(None, (), 0.0, "out of time before a depth-1 tree was built",
                            time.perf_counter() - start)
        v, a, d = result
        if a is None:
            return Decision(None, (), v, "no sampled plan improves on doing nothing",
                            time.perf_counter() - start)
        return Decision(model.actions[a], (model.actions[a],), v, None,
                        time.perf_counter() - start)
