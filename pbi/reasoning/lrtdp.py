"""LRTDP (Bonet and Geffner, ICAPS 2003) on the ground model with dead ends: success
probability first, cost second.

The problem solved is a stochastic shortest path problem with a finite penalty for dead ends
(Kolobov, Mausam and Weld's fSSPUDE): every action costs 1, goal states cost nothing more,
and in every state the planner may give up at the price D (:data:`DEAD_END`),

    V(s) = 0 for a goal state,   V(s) = min( D, min_a [1 + Σ_{s'} P(s'|s,a) V(s')] ).

A policy that reaches the goal with probability p and otherwise ends in a dead end has a value
of about (1 − p)·D + (its expected cost), so with D far above any plan's cost (10⁵ against
tens of actions) the optimal policy maximises the probability of reaching the goal first and
minimises the expected number of actions second — the competitions' criterion. A state is
known to be a dead end when the relaxed distance of the all-outcomes determinisation
(:mod:`pbi.reasoning.heuristic`) is infinite or no action applies; then V = D at once. Traps
the relaxation cannot see (the clearance goal's count sees none: an object knocked off the
table under learned rules) are found by expanding the whole reachable set of the current state
when it is small enough (:meth:`Search.find_dead_ends`): a state from which no goal state can
be reached gets V = D, instead of a value that climbs by one per backup while trials run into it.

Trials start at the current state, follow the greedy action (least Q, ties to the first
action), update V by a Bellman backup at each state — an outcome that leaves the state as it
is is summed in closed form, Q(s,a) = (1 + Σ_{s'≠s} P(s'|s,a) V(s')) / (1 − P(s|s,a)), so that
an action that works 1 time in 25 costs 25 at once instead of after hundreds of backups; an
action that never changes anything is not an option — and sample the successor; they end at a
goal, a dead end or a solved state. A state is *solved* when the greedy policy's reachable
states all have a Bellman residual below ε (the labelling procedure CheckSolved of LRTDP),
after which its value is final. Unseen states start from the heuristic h = h_add of the
relaxation (computed for all successors of a state at once), which rarely overestimates by
much compared with D, so the dead-end-aware ordering of actions is kept. Each decision runs
trials until the current state is solved, ``samples`` trials were run, or ``time_limit_s``
passed; the values and labels are kept for later decisions on the same model and goal. The
decision is the greedy action, and in a solved state the action it was labelled with: h_add
can overestimate, so values elsewhere may fall after the labelling and make an action look
better whose outcomes were never searched. The decision's ``value`` is the estimated
probability of reaching the goal under the greedy policy (P(s) = Σ_{s'} P(s'|s,a) P(s'), 1
at goals, 0 at dead ends, 1 at unexpanded states the relaxation does not call dead ends). No
action when V(s) = D: nothing applicable leads anywhere the goal can be reached from.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from collections.abc import Callable

import numpy as np
from scipy import sparse
from scipy.sparse.linalg import spsolve

from pbi.reasoning.decision import BasePlanner, Decision, PlannerSettings, already_reached
from pbi.reasoning.goals import GroundGoal, clearance_distance
from pbi.reasoning.ground import GroundModel
from pbi.reasoning.heuristic import DEAD_END, RelaxedDistance
from pbi.reasoning.mdp import Abstraction, Successors, Transitions

EPSILON = 1e-3
MAX_TRIAL_DEPTH = 1_000
SEARCHES_KEPT = 8
#: the trap analysis (:meth:`Search.find_dead_ends`) runs while the states reachable from the
#: current one are at most this many, in at most this share of a decision's time limit
MAX_CLOSURE_STATES = 20_000
CLOSURE_TIME_SHARE = 0.5
#: an analysed reachable set of at most this many states is solved exactly at once
#: (:meth:`Search.solve_exactly`) instead of by trials
MAX_EXACT_STATES = 500


def goal_distance(model: GroundModel, goal: GroundGoal) -> Callable[[list[int]], np.ndarray]:
    """The heuristic of a goal: h_add for literal goals (and disjunctions of them), the
    count-based distance of the clearance goal."""
    if goal.kind == "clearance":
        return lambda states: np.array([clearance_distance(goal, model, s) for s in states])
    if goal.kind == "any":
        cubes = [(p.pos, p.neg) for p in goal.parts if not p.impossible]
    else:
        cubes = [] if goal.impossible else [(goal.pos, goal.neg)]
    return RelaxedDistance(model, cubes, DEAD_END).of_states


class Search:
    """The values, labels and policy of one (model, goal) pair, kept across decisions."""

    def __init__(self, model: GroundModel, goal: GroundGoal) -> None:
        self.model = model
        self.goal = goal
        self.transitions = Transitions(model)
        self.abstraction = Abstraction(model, goal.atoms(model)) \
            if goal.kind != "clearance" else None
        self._succ: dict[int, Successors] = {}
        self.h = goal_distance(model, goal)
        self.value: dict[int, float] = {}
        self.success: dict[int, float] = {}
        self.greedy: dict[int, int] = {}
        self.solved: set[int] = set()
        self._goal: dict[int, bool] = {}
        self._analysed: set[int] = set()  # states whose whole reachable set was analysed
        self._too_large = False

    def is_goal(self, s: int) -> bool:
        g = self._goal.get(s)
        if g is None:
            g = self._goal[s] = self.goal.satisfied(self.model, s)
        return g

    def _see(self, states: list[int]) -> None:
        """Initial values of states never seen: 0 at goals, the heuristic elsewhere."""
        new = [s for s in dict.fromkeys(states) if s not in self.value]
        if not new:
            return
        goals = [s for s in new if self.is_goal(s)]
        for s in goals:
            self.value[s] = 0.0
            self.success[s] = 1.0
            self.solved.add(s)
        rest = [s for s in new if not self.is_goal(s)]
        if rest:
            for s, h in zip(rest, self.h(rest), strict=True):
                self.value[s] = min(DEAD_END, float(h))
                self.success[s] = 0.0 if h >= DEAD_END else 1.0
                if h >= DEAD_END:
                    self.solved.add(s)

    def key(self, s: int) -> int:
        """The state under which ``s`` is searched (its irrelevant atoms cleared)."""
        return self.abstraction.key(s) if self.abstraction is not None else s

    def successors(self, s: int) -> Successors:
        """The successor distributions of (the key) ``s``, over keys."""
        succ = self._succ.get(s)
        if succ is None:
            raw = self.transitions.successors(s)
            if self.abstraction is not None and self.abstraction.active:
                merged = []
                for a, dist in raw:
                    d: dict[int, float] = {}
                    for p, s2 in dist:
                        k = self.key(s2)
                        d[k] = d.get(k, 0.0) + p
                    merged.append((a, tuple((p, k) for k, p in d.items())))
                raw = tuple(merged)
            succ = self._succ[s] = raw
            self._see([s2 for _, dist in succ for _, s2 in dist])
        return succ

    def find_dead_ends(self, root: int, deadline: float) -> bool:
        """Expand every state reachable from ``root`` (all actions, all outcomes; goals and
        known dead ends not expanded) and give V = D to each from which no goal state can be
        reached at all. The heuristic sees such traps only where its relaxation does (the
        clearance goal's count never does: an object off the table under learned rules), and
        without this their values would climb by one per backup towards D while trials keep
        running into them. False when the reachable set exceeds :data:`MAX_CLOSURE_STATES` or
        the deadline comes first; then the search goes on without it and it is not tried again
        for this search (a new root within an analysed set needs no new analysis)."""
        if root in self._analysed or self._too_large:
            return root in self._analysed
        order, seen = [root], {root}
        i = 0
        while i < len(order):
            if len(order) > MAX_CLOSURE_STATES or time.perf_counter() > deadline:
                self._too_large = True
                return False
            x = order[i]
            i += 1
            if self.is_goal(x) or self.value.get(x, 0.0) >= DEAD_END:
                continue
            for _, dist in self.successors(x):
                for _, y in dist:
                    if y not in seen:
                        seen.add(y)
                        order.append(y)
        reaches = self._reaching_a_goal(order)
        for x in order:
            if x not in reaches:
                self.value[x], self.success[x] = DEAD_END, 0.0
                self.greedy.pop(x, None)
                self.solved.add(x)
        self._analysed.update(order)
        return True

    def analyse(self, root: int, deadline: float) -> None:
        """The traps below ``root`` (:meth:`find_dead_ends`), and an exact solution when its
        analysed reachable set is small (:meth:`solve_exactly`)."""
        if self.find_dead_ends(root, deadline) and root not in self.solved and \
                len(self._analysed) <= MAX_EXACT_STATES:
            self.solve_exactly()

    def _reaching_a_goal(self, states: list[int]) -> set[int]:
        """The states of an expanded closed set from which some outcome path leads to a goal
        (a backward search over the successor lists)."""
        pred: dict[int, set[int]] = {}
        for x in states:
            for _, dist in self._succ.get(x, ()):
                for _, y in dist:
                    pred.setdefault(y, set()).add(x)
        reaches = {x for x in states if self.is_goal(x)}
        stack = list(reaches)
        while stack:
            for x in pred.get(stack.pop(), ()):
                if x not in reaches:
                    reaches.add(x)
                    stack.append(x)
        return reaches

    def solve_exactly(self) -> None:
        """Policy iteration over the analysed reachable sets (after
        :meth:`find_dead_ends`): every policy evaluated by one sparse linear solve, improved
        where an action is better by more than 1e-9, starting from giving up everywhere (V = D,
        a proper policy, so every later one is proper too, each action costing 1). The values,
        success probabilities and actions are exact, and every state is labelled solved. Where
        the learned rules make every route risky (the clearance goal: a small chance at each
        puton of knocking an object off the table) the values are thousands of actions' worth
        and trials converge slowly, so two routes that differ by two actions are told apart only
        this way within a decision's time."""
        live = [x for x in self._analysed if not self.is_goal(x) and
                self.value.get(x, 0.0) < DEAD_END]
        if not live:
            return
        index = {x: i for i, x in enumerate(live)}
        n = len(live)
        rows: list[int] = []
        cols: list[int] = []
        owner: list[int] = []
        act: list[int] = []
        probs: list[float] = []
        const: list[float] = []
        goal_p: list[float] = []
        for i, x in enumerate(live):
            for a, dist in self.successors(x):
                if sum(p for p, y in dist if y == x) >= 1.0 - 1e-12:
                    continue  # changes nothing
                k = len(owner)
                owner.append(i)
                act.append(a)
                c = g = 0.0
                for p, y in dist:
                    j = index.get(y)
                    if j is not None:
                        rows.append(k)
                        cols.append(j)
                        probs.append(p)
                    elif self.is_goal(y):
                        g += p
                    else:
                        c += p * DEAD_END
                const.append(c)
                goal_p.append(g)
        m = len(owner)
        transition = sparse.csr_matrix((probs, (rows, cols)), shape=(m, n))
        owner_a, const_a, goal_a = np.array(owner), np.array(const), np.array(goal_p)
        policy = np.full(n, -1)  # a row of ``transition`` per state; -1: give up
        value = np.full(n, DEAD_END)
        for _ in range(1_000):
            q = 1.0 + transition @ value + const_a
            best_q = np.full(n, np.inf)
            np.minimum.at(best_q, owner_a, q)
            current = np.where(policy >= 0, q[np.maximum(policy, 0)], DEAD_END)
            better = best_q < current - 1e-9
            if not better.any():
                break
            # the first action of least Q for each state that improves
            first = np.full(n, m)
            hits = np.flatnonzero(q <= best_q[owner_a] + 1e-12)
            np.minimum.at(first, owner_a[hits], hits)
            policy = np.where(better, first, policy)
            value = self._evaluate(transition, policy, 1.0 + const_a, DEAD_END)
        success = self._evaluate(transition, policy, goal_a, 0.0)
        for i, x in enumerate(live):
            self.value[x] = float(value[i])
            self.success[x] = float(success[i])
            if policy[i] >= 0:
                self.greedy[x] = act[policy[i]]
            else:
                self.value[x] = DEAD_END
                self.greedy.pop(x, None)
            self.solved.add(x)

    @staticmethod
    def _evaluate(transition: sparse.csr_matrix, policy: np.ndarray, rhs: np.ndarray,
                  give_up: float) -> np.ndarray:
        """x = rhs[π] + P_π x on the states that act, x = ``give_up`` where they give up."""
        n = len(policy)
        acting = policy >= 0
        chosen = transition[np.maximum(policy, 0)]
        chosen = sparse.diags(acting.astype(float)) @ chosen
        b = np.where(acting, rhs[np.maximum(policy, 0)], give_up)
        return np.asarray(spsolve((sparse.identity(n, format="csr") - chosen).tocsc(), b))

    def backup(self, s: int) -> tuple[float, int | None, float]:
        """(min(D, min_a Q(s, a)), the greedy action, P under it) without storing them."""
        best, best_a, best_p = DEAD_END, None, 0.0
        for a, dist in self.successors(s):
            stay = sum(p for p, s2 in dist if s2 == s)
            if stay >= 1.0 - 1e-12:
                continue  # the action changes nothing
            # the self-loop summed in closed form: Q = (1 + Σ_{s'≠s} p V(s')) / (1 − p_stay)
            q = (1.0 + sum(p * self.value[s2] for p, s2 in dist if s2 != s)) / (1.0 - stay)
            if q < best - 1e-12:
                best, best_a = q, a
                best_p = sum(p * self.success[s2] for p, s2 in dist if s2 != s) / (1.0 - stay)
        return best, best_a, best_p

    def update(self, s: int) -> float:
        """Store the backup of ``s``; returns the residual."""
        v, a, p = self.backup(s)
        old = self.value.get(s, v)
        self.value[s], self.success[s] = v, p
        if a is None:
            self.greedy.pop(s, None)
            self.solved.add(s)  # nothing applicable: a dead end
        else:
            self.greedy[s] = a
        return abs(v - old)

    def outcomes_of(self, s: int, a: int) -> tuple[tuple[float, int], ...]:
        for b, dist in self.successors(s):
            if b == a:
                return dist
        return ()

    def trial(self, s: int, rng: np.random.Generator) -> None:
        visited: list[int] = []
        while s not in self.solved and len(visited) < MAX_TRIAL_DEPTH:
            visited.append(s)
            self.update(s)
            a = self.greedy.get(s)
            if a is None or self.value[s] >= DEAD_END:
                break
            dist = self.outcomes_of(s, a)
            u = rng.random()
            acc = 0.0
            nxt = dist[-1][1]
            for p, s2 in dist:
                acc += p
                if u < acc:
                    nxt = s2
                    break
            s = nxt
        while visited:
            if not self.check_solved(visited.pop()):
                break

    def check_solved(self, s: int) -> bool:
        """Label ``s`` and the greedy policy's states below it solved if their residuals are
        all below ε; otherwise update them (LRTDP's CheckSolved)."""
        if s in self.solved:
            return True
        ok = True
        open_, closed, seen = [s], [], {s}
        while open_:
            x = open_.pop()
            closed.append(x)
            v, a, _ = self.backup(x)
            if a is None:
                continue  # nothing applicable: a dead end, solved
            if abs(v - self.value[x]) > EPSILON:
                ok = False
                continue
            self.greedy[x] = a  # the policy labelled below is this action's
            for _, s2 in self.outcomes_of(x, a):
                if s2 not in self.solved and s2 not in seen:
                    seen.add(s2)
                    open_.append(s2)
        if ok:
            self.solved.update(closed)
        else:
            for x in reversed(closed):
                self.update(x)
        return ok


class Lrtdp(BasePlanner):
    """LRTDP with dead-end avoidance (see the module docstring). Reads ``samples`` (trials per
    decision), ``time_limit_s`` and ``horizon`` (the length of the plan it reports)."""

    name = "lrtdp"

    def __init__(self, settings: PlannerSettings | None = None, seed: int = 0) -> None:
        super().__init__(settings, seed)
        self._searches: OrderedDict[tuple[int, int], tuple[GroundModel, GroundGoal, Search]] = \
            OrderedDict()

    def search(self, model: GroundModel, goal: GroundGoal) -> Search:
        """The search of (model, goal), kept across decisions."""
        key = (id(model), id(goal))
        hit = self._searches.get(key)
        if hit is not None and hit[0] is model and hit[1] is goal:
            self._searches.move_to_end(key)
            return hit[2]
        search = Search(model, goal)
        self._searches[key] = (model, goal, search)
        while len(self._searches) > SEARCHES_KEPT:
            self._searches.popitem(last=False)
        return search

    def decide(self, model: GroundModel, goal: GroundGoal, bits: int) -> Decision:
        """The greedy action after the decision's trials (see the module docstring)."""
        start = time.perf_counter()
        if (reached := already_reached(model, goal, bits, start)) is not None:
            return reached
        s = self.settings
        search = self.search(model, goal)
        bits = search.key(bits)
        search._see([bits])
        deadline = math.inf if s.time_limit_s is None else start + s.time_limit_s
        search.analyse(bits, math.inf if s.time_limit_s is None else
                       start + CLOSURE_TIME_SHARE * s.time_limit_s)
        trials = 0
        while bits not in search.solved and trials < s.samples and \
                time.perf_counter() < deadline:
            search.trial(bits, self.rng)
            trials += 1
        if bits not in search.solved:
            search.update(bits)
        # a solved state keeps the action it was labelled with: with an inadmissible h, values
        # elsewhere can fall later and make another action look better whose outcomes were
        # never searched (and may be dead ends)
        a = search.greedy.get(bits)
        if a is None or search.value[bits] >= DEAD_END:
            return Decision(None, (), 0.0, "no applicable action leads to a state from which "
                            "the goal can be reached", time.perf_counter() - start)
        plan = self._plan(search, bits, s.horizon)
        return Decision(model.actions[a], plan, search.success.get(bits, 0.0), None,
                        time.perf_counter() - start)

    @staticmethod
    def _plan(search: Search, bits: int, horizon: int) -> tuple[str, ...]:
        """The greedy actions along the most likely outcomes, up to ``horizon`` of them."""
        out: list[str] = []
        s = bits
        while len(out) < horizon and not search.is_goal(s):
            a = search.greedy.get(s)
            if a is None:
                break
            out.append(search.model.actions[a])
            dist = search.outcomes_of(s, a)
            s = max(dist)[1] if dist else s
            if s not in search.greedy and not search.is_goal(s):
                break
        return tuple(out)
