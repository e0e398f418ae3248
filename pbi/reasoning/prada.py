"""PRADA and A-PRADA (Lang and Toussaint, ICML 2009; JAIR 39, 2010): planning by approximate
inference in the dynamic Bayesian network of a ground model, with the factored frontier of
:mod:`pbi.reasoning.frontier`.

Planning
--------
From the exact current state (b_0 ∈ {0,1}^L), N action sequences of length H are sampled: at
step t each sequence draws its action with probability proportional to w_t(a) = Σ_{r of a} P(r)
under its own belief b_t (a sequence with no applicable action stops). Sequences that share an
action prefix share their belief, so the beliefs are kept once per distinct prefix (the same
sampling distribution, far fewer belief updates in the first steps). A prefix of length k,
after which nothing more is done (the belief stays), has the value

    V_k = Σ_{t=1}^{k} w_t R(b_t) + R(b_k) Σ_{t=k+1}^{H} w_t − κ k,

with R the goal's reward under a belief (:mod:`pbi.reasoning.goals`) and w_t = γ^t, κ = 0 (or
the ``final`` objective of :mod:`pbi.reasoning.decision`); V_0 is the value of doing nothing.
The best prefix over all samples gives the plan and its first action; when no prefix beats V_0
the planner answers no action. A-PRADA then repeatedly deletes the single action whose removal
improves the plan's value most, while some deletion improves it.
"""

from __future__ import annotations

import logging
import time

import numpy as np

from pbi.reasoning.decision import (
    BasePlanner,
    Decision,
    PlannerSettings,
    already_reached,
    objective_weights,
)
from pbi.reasoning.frontier import FactoredFrontier, FrontierArrays, compile_frontier
from pbi.reasoning.goals import GroundGoal
from pbi.reasoning.ground import GroundModel, ModelCache

log = logging.getLogger(__name__)


class Prada(BasePlanner):
    """PRADA; with ``adaptive`` A-PRADA (see the module docstring). Reads ``horizon``,
    ``samples``, ``gamma``, ``noise_spread``, ``time_limit_s`` and ``objective`` of its
    settings."""

    def __init__(self, settings: PlannerSettings | None = None, seed: int = 0,
                 adaptive: bool = False) -> None:
        super().__init__(settings, seed)
        self.adaptive = adaptive
        self.name = "a-prada" if adaptive else "prada"
        self._frontiers: ModelCache[FrontierArrays] = ModelCache(compile_frontier)

    def frontier(self, model: GroundModel) -> FactoredFrontier:
        """The factored frontier of ``model`` (its arrays compiled once per model)."""
        return FactoredFrontier(model, self.settings.noise_spread, self._frontiers.get(model))

    def _tails(self) -> tuple[np.ndarray, np.ndarray, float]:
        s = self.settings
        w, tail, cost = objective_weights(s.horizon, s.gamma, s.objective)
        return np.array(w[1:]), np.array(tail), cost  # w_t for t = 1..H, Σ_{t>k} w_t

    def evaluate(self, ff: FactoredFrontier, goal: GroundGoal, b0: np.ndarray,
                 plans: np.ndarray) -> np.ndarray:
        """Values of fixed plans (N, H) of positions in act_ids (−1 = nothing more)."""
        H = self.settings.horizon
        disc, tail, cost = self._tails()
        N = plans.shape[0]
        b = np.repeat(b0[None, :], N, axis=0)
        ext = ff.extend(b)
        value = np.zeros(N)
        r = goal.reward_belief(ext)
        for t in range(H):
            p, _ = ff.applicability(ext)
            b = ff.step(b, ext, p, plans[:, t])
            ext = ff.extend(b)
            r = goal.reward_belief(ext)
            value += disc[t] * r
        return value - cost * (plans >= 0).sum(axis=1)

    def decide(self, model: GroundModel, goal: GroundGoal, bits: int) -> Decision:
        """The next action from the exact state ``bits`` (see the module docstring)."""
        start = time.perf_counter()
        if (reached := already_reached(model, goal, bits, start)) is not None:
            return reached
        s = self.settings
        H, N = s.horizon, s.samples
        ff = self.frontier(model)
        a = ff.a
        if len(a.act_ids) == 0:
            return Decision(None, (), 0.0, "no rule applies to any action",
                            time.perf_counter() - start)
        disc, tail, cost = self._tails()
        b0 = model.vector(bits)
        # sequences sharing an action prefix share their belief: keep one belief per distinct
        # prefix (``pid`` maps each sequence to its prefix's row)
        b = b0[None, :]
        ext = ff.extend(b)
        r0 = float(goal.reward_belief(ext)[0])
        pid = np.zeros(N, dtype=np.int64)
        plans = np.full((N, H), -1, dtype=np.int64)
        values = np.zeros((N, H + 1))
        values[:, 0] = r0 * tail[0]
        acc = np.zeros(N)
        alive = np.ones(N, dtype=bool)
        for t in range(H):
            p, w = ff.applicability(ext)
            tot = np.where(alive, w.sum(axis=1)[pid], 0.0)
            ok = tot > 1e-12
            cum = np.cumsum(w, axis=1)[pid]
            u = self.rng.random(N) * tot
            choice = (cum < u[:, None]).sum(axis=1)
            choice = np.minimum(choice, w.shape[1] - 1)
            choice = np.where(ok, choice, -1)
            alive &= ok
            plans[:, t] = choice
            keys = pid * (w.shape[1] + 1) + (choice + 1)
            _, first, inv = np.unique(keys, return_index=True, return_inverse=True)
            parent = pid[first]
            b = ff.step(b[parent], ext[parent], p[parent], choice[first])
            ext = ff.extend(b)
            pid = inv.reshape(-1)
            r = goal.reward_belief(ext)[pid]
            acc = acc + disc[t] * r
            values[:, t + 1] = np.where(alive, acc + r * tail[t + 1] - cost * (t + 1), -np.inf)
            if s.time_limit_s is not None and time.perf_counter() - start > s.time_limit_s:
                values[:, t + 2:] = -np.inf
                break
        flat = int(np.argmax(values))
        row, k = divmod(flat, H + 1)
        best = float(values[row, k])
        if k == 0 or best <= values[0, 0] + 1e-9:
            return Decision(None, (), float(values[0, 0]),
                            "no sampled plan improves on doing nothing",
                            time.perf_counter() - start)
        plan = [int(x) for x in plans[row, :k]]
        if self.adaptive:
            plan, best = self._shorten(ff, goal, b0, plan, best)
        names = tuple(model.actions[a.act_ids[x]] for x in plan)
        return Decision(names[0], names, best, None, time.perf_counter() - start)

    def _shorten(self, ff: FactoredFrontier, goal: GroundGoal, b0: np.ndarray, plan: list[int],
                 value: float) -> tuple[list[int], float]:
        H = self.settings.horizon
        while len(plan) > 1:
            cands = [plan[:j] + plan[j + 1:] for j in range(len(plan))]
            arr = np.full((len(cands), H), -1, dtype=np.int64)
            for i, c in enumerate(cands):
                arr[i, : len(c)] = c
            vals = self.evaluate(ff, goal, b0, arr)
            j = int(np.argmax(vals))
            if vals[j] <= value + 1e-9:
                break
            plan, value = cands[j], float(vals[j])
        return plan, value
