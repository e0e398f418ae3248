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

Beyond the horizon (optional, both on in the registry's ``prada-leaf``)
-----------------------------------------------------------------------
*Value estimate at the end of the sequences* (``leaf_value``). At the last sampled step k of
every sequence the reward R(b_k), which the prefix value counts at step k and holds for the
rest of the horizon, is replaced by

    R̂(b) = R(b) + (1 − R(b)) · E_{s ~ b}[ γ^{h(s)} ],

with h the relaxed distance to the goal (h_add of the all-outcomes determinisation,
:mod:`pbi.reasoning.heuristic`) and the expectation over the factored belief b (a product of
the atoms' marginals), estimated from ``LEAF_SAMPLES`` states drawn from it. The gap to the
goal is taken as closed h steps later, discounted per step, in the states where that can
happen at all: a state from which the relaxation cannot reach the goal (a dead end) adds
nothing, so a belief that risks a dead end is worth less. R̂ = R at the goal and R̂ ≥ R.

*Growing horizon* (``max_horizon``). When no belief along any sampled sequence gives the goal a
probability of at least ½ (the product of its literals' marginals; the reward for the
clearance goal), the sequences are sampled again with the horizon doubled and half as many
of them (the same number of belief updates), up to ``max_horizon`` or the time limit.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from pbi.reasoning.decision import (
    BasePlanner,
    Decision,
    Diagnosis,
    PlannerSettings,
    already_reached,
    objective_weights,
)
from pbi.reasoning.frontier import FactoredFrontier, FrontierArrays, compile_frontier
from pbi.reasoning.goals import GroundGoal
from pbi.reasoning.ground import GroundModel, ModelCache
from pbi.reasoning.heuristic import RelaxedDistance

log = logging.getLogger(__name__)

REACHED = 0.5  # a sequence "reaches" the goal when the goal's probability gets to this
MIN_SAMPLES = 50  # the fewest sequences a grown horizon samples
LEAF_SAMPLES = 8  # states drawn from a belief for its value estimate


@dataclass(frozen=True)
class _Sample:
    values: np.ndarray  # (N, H + 1) values of the prefixes (−inf: not a prefix)
    plans: np.ndarray  # (N, H) positions in act_ids (−1: nothing more)
    reached: bool  # some belief along the sequences gives the goal probability ≥ REACHED
    best_marginals: np.ndarray  # per goal literal, its largest marginal along the sequences
    reached_half: bool  # the reward got to ½ somewhere (clearance)


class _GoalDistances:
    """The relaxed distances of the goals PRADA planned for, per model and goal (kept while
    the model is the planner's current one)."""

    def __init__(self) -> None:
        self._cache: ModelCache[dict[int, tuple[GroundGoal, RelaxedDistance]]] = \
            ModelCache(lambda m: {})

    def get(self, model: GroundModel, goal: GroundGoal) -> RelaxedDistance:
        per_goal = self._cache.get(model)
        hit = per_goal.get(id(goal))
        if hit is None or hit[0] is not goal:
            parts = goal.parts if goal.kind == "any" else (goal,)
            cubes = [(p.pos, p.neg) for p in parts if not p.impossible]
            hit = per_goal[id(goal)] = (goal, RelaxedDistance(model, cubes))
        return hit[1]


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
        self._leaves = _GoalDistances()

    def frontier(self, model: GroundModel) -> FactoredFrontier:
        """The factored frontier of ``model`` (its arrays compiled once per model)."""
        return FactoredFrontier(model, self.settings.noise_spread, self._frontiers.get(model))

    def _tails(self, horizon: int | None = None) -> tuple[np.ndarray, np.ndarray, float]:
        s = self.settings
        w, tail, cost = objective_weights(horizon or s.horizon, s.gamma, s.objective)
        return np.array(w[1:]), np.array(tail), cost  # w_t for t = 1..H, Σ_{t>k} w_t

    def evaluate(self, ff: FactoredFrontier, goal: GroundGoal, b0: np.ndarray,
                 plans: np.ndarray) -> np.ndarray:
        """Values of fixed plans (N, H) of positions in act_ids (−1 = nothing more)."""
        H = plans.shape[1]
        disc, tail, cost = self._tails(H)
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
        return self.decide_from(model, goal, model.vector(bits), start)

    def decide_from(self, model: GroundModel, goal: GroundGoal, b0: np.ndarray,
                    start: float | None = None) -> Decision:
        """The next action from the factored belief ``b0`` (marginals of the model's atoms)."""
        start = time.perf_counter() if start is None else start
        s = self.settings
        ff = self.frontier(model)
        a = ff.a
        if len(a.act_ids) == 0:
            return Decision(None, (), 0.0, "no rule applies to any action",
                            time.perf_counter() - start)
        leaf = self._leaf(model, goal) if s.leaf_value else None
        H, N = s.horizon, s.samples
        while True:
            sample = self._sample(ff, goal, b0, H, N, start, leaf)
            out_of_time = s.time_limit_s is not None and \
                time.perf_counter() - start > s.time_limit_s
            if sample.reached or s.max_horizon is None or H >= s.max_horizon or out_of_time:
                break
            # no sampled sequence reached the goal: look twice as far with half the sequences
            H = min(2 * H, s.max_horizon)
            N = max(MIN_SAMPLES, s.samples * s.horizon // H)
        values = sample.values
        flat = int(np.argmax(values))
        row, k = divmod(flat, H + 1)
        best = float(values[row, k])
        if k == 0 or best <= values[0, 0] + 1e-9:
            return Decision(None, (), float(values[0, 0]),
                            "no sampled plan improves on doing nothing",
                            time.perf_counter() - start,
                            Diagnosis(unreached=self._unreached(model, goal, sample)))
        plan = [int(x) for x in sample.plans[row, :k]]
        if self.adaptive:
            plan, best = self._shorten(ff, goal, b0, plan, best)
        names = tuple(model.actions[a.act_ids[x]] for x in plan)
        return Decision(names[0], names, best, None, time.perf_counter() - start)

    @staticmethod
    def _unreached(model: GroundModel, goal: GroundGoal, sample: _Sample) -> tuple[str, ...]:
        """The goal literals whose marginal no sampled sequence brought to ½ (the clearance
        goal by its name, when no sequence made it likely)."""
        if goal.kind == "clearance":
            return () if sample.reached_half else ("clearance",)
        names = goal.literal_names(model)
        return tuple(n for n, m in zip(names, sample.best_marginals, strict=True)
                     if m < REACHED)

    def _leaf(self, model: GroundModel, goal: GroundGoal) -> RelaxedDistance | None:
        """The relaxed distance of a literal goal (None for the clearance goal)."""
        if goal.kind == "clearance":
            return None
        return self._leaves.get(model, goal)

    def _leaf_value(self, leaf: RelaxedDistance, b: np.ndarray) -> np.ndarray:
        """E_{s ~ b}[γ^{h(s)}] for each belief row of ``b`` (N, L), from LEAF_SAMPLES states
        drawn from the factored belief."""
        rows = np.repeat(b, LEAF_SAMPLES, axis=0)
        states = (self.rng.random(rows.shape) < rows).astype(np.uint8)
        h = leaf.of_vectors(states)
        return (self.settings.gamma ** h).reshape(-1, LEAF_SAMPLES).mean(axis=1)

    def _sample(self, ff: FactoredFrontier, goal: GroundGoal, b0: np.ndarray, H: int, N: int,
                start: float, leaf: RelaxedDistance | None) -> _Sample:
        """N sampled sequences of H actions and the values of their prefixes."""
        s = self.settings
        disc, tail, cost = self._tails(H)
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
        best_marginals = goal.literal_marginals(ext).max(axis=0) \
            if goal.kind != "clearance" else np.zeros(0)
        reached = s.max_horizon is not None and goal.probability(ext).max() >= REACHED
        best_reward = r0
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
            r_rows = goal.reward_belief(ext)
            best_reward = max(best_reward, float(r_rows.max()))
            if best_marginals.size:
                best_marginals = np.maximum(best_marginals,
                                            goal.literal_marginals(ext).max(axis=0))
            if s.max_horizon is not None and not reached:
                reached = goal.probability(ext).max() >= REACHED
            out_of_time = s.time_limit_s is not None and \
                time.perf_counter() - start > s.time_limit_s
            if leaf is not None and (t == H - 1 or out_of_time):
                # the value estimate at the end of the sequences (module docstring)
                r_rows = r_rows + (1.0 - r_rows) * self._leaf_value(leaf, b)
            r = r_rows[pid]
            acc = acc + disc[t] * r
            values[:, t + 1] = np.where(alive, acc + r * tail[t + 1] - cost * (t + 1), -np.inf)
            if out_of_time:
                values[:, t + 2:] = -np.inf
                break
        return _Sample(values, plans, reached, best_marginals, best_reward >= REACHED)

    def _shorten(self, ff: FactoredFrontier, goal: GroundGoal, b0: np.ndarray, plan: list[int],
                 value: float) -> tuple[list[int], float]:
        H = max(self.settings.horizon, len(plan))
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
