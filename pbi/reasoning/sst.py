"""SST, sparse sampling trees (Kearns, Mansour, Ng, 2002), over a ground model: a baseline for
PRADA (Lang and Toussaint, JAIR 2010).

The value of an exact state s with d steps to go is estimated from b sampled successors per
action (noise as no change):

    V_0(s) = 0,    (t = H − d the time of s)
    V_d(s) = max( R(s) Σ_{t'>t} w_{t'},                                        (stop)
                  max_a (1/b) Σ_{i=1}^{b} [w_{t+1} R(s_i) + V_{d−1}(s_i)] − κ ),  s_i ~ P(·|s,a)

with w_t = γ^t and κ = 0 by default (:mod:`pbi.reasoning.decision`) and goal states absorbing
(V_d = Σ_{t'>t} w_{t'}). Successors that coincide are evaluated once
with their multiplicity. The cost grows like (|A|·b)^d, so with a time limit the tree is built by
iterative deepening d = 1, 2, …, H and the deepest completed tree decides; without one it is
built to depth H directly.
"""

from __future__ import annotations

import time
from collections import Counter

from pbi.reasoning.decision import (
    BasePlanner,
    Decision,
    already_reached,
    objective_weights,
)
from pbi.reasoning.goals import GroundGoal
from pbi.reasoning.ground import GroundModel


class _OutOfTime(Exception):
    pass


class Sst(BasePlanner):
    """The SST planner (see the module docstring)."""

    name = "sst"

    # C901 kept, docs/architecture.md (Code checks): its recursion is a closure over the memo tables
    def decide(self, model: GroundModel, goal: GroundGoal, bits: int) -> Decision:  # noqa: C901
        """The next action from the exact state ``bits`` (see the module docstring)."""
        start = time.perf_counter()
        if (reached := already_reached(model, goal, bits, start)) is not None:
            return reached
        s = self.settings
        H = s.horizon
        w, tail_from, cost = objective_weights(H, s.gamma, s.objective)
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
            # d steps to go: the state is at time t = H − d
            if d == 0:
                return 0.0, None
            t = H - d
            isg = goals.get(x)
            if isg is None:
                isg = goals[x] = goal.satisfied(model, x)
            if isg:
                return tail_from[t], None
            best, best_a = reward(x) * tail_from[t], None
            acts = apps.get(x)
            if acts is None:
                acts = apps[x] = model.applicable(x)
            for a in acts:
                samples = Counter(model.sample(x, a, self.rng) for _ in range(s.sst_branching))
                q = 0.0
                for y, m in samples.items():
                    q += m * (w[t + 1] * reward(y) + value(y, d - 1)[0])
                q = q / s.sst_branching - cost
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
