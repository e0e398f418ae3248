"""The exact oracle: value iteration over the reachable states of a ground model.

Reachability: breadth-first search from the initial state over the successors of every action
that some ground rule covers (:class:`pbi.reasoning.mdp.Transitions`; noise counted as no
change); goal states are absorbing and not expanded. More than ``max_states`` reachable states
is an error. With ``abstract`` (the default) states are searched under the key that clears
their irrelevant atoms (:class:`pbi.reasoning.mdp.Abstraction`): equivalent states have the same
values, so the values are those of the full search over far fewer states where atoms stop
mattering (a used spare tyre behind a one-way road).

Values: the optimal probability of reaching the goal,

    V_0(s) = [s ∈ G],    V_{k+1}(s) = 1 if s ∈ G, else max_a Σ_{s'} P(s'|s,a) V_k(s')

(0 when no action applies: a dead end). ``horizon=h`` gives V_h(s_0), the optimal probability of
reaching the goal within h actions — what an episode of at most h steps can achieve. Without a
horizon the iteration runs to the undiscounted limit V_∞ = lim_k V_k (the least fixed point:
the optimal probability of ever reaching the goal), stopping when max |V_{k+1} − V_k| < ``tol``.
V_k is increasing in k, so stopping early under-estimates V_∞ by less than the remaining mass.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from pbi.errors import PbiError
from pbi.reasoning.goals import GroundGoal
from pbi.reasoning.ground import GroundModel
from pbi.reasoning.mdp import Abstraction, Transitions

log = logging.getLogger(__name__)

MAX_STATES = 200_000


@dataclass(frozen=True)
class ValueIterationResult:
    value: float  # V at the initial state
    states: int  # reachable states
    iterations: int
    horizon: int | None


def reachable(model: GroundModel, goal: GroundGoal, initial: int, max_states: int = MAX_STATES,
              abstraction: Abstraction | None = None
              ) -> tuple[list[int], list[tuple[int, int, float, int]]]:
    """States reachable from ``initial`` (index 0) and the (state, action, p, next) table."""
    transitions = Transitions(model)
    keys = abstraction.keys if abstraction is not None else list
    initial = keys([initial])[0]
    index = {initial: 0}
    states = [initial]
    rows: list[tuple[int, int, float, int]] = []
    layer = [initial]
    while layer:
        expand = [s for s in layer if not goal.satisfied(model, s)]
        succ = [transitions.successors(s) for s in expand]
        raw = [s2 for table in succ for _, dist in table for _, s2 in dist]
        mapped = dict(zip(raw, keys(raw), strict=True))
        nxt = []
        for s, table in zip(expand, succ, strict=True):
            i = index[s]
            for a, dist in table:
                for p, s2 in dist:
                    s2 = mapped[s2]
                    j = index.get(s2)
                    if j is None:
                        if len(states) >= max_states:
                            raise PbiError(
                                f"value iteration: more than {max_states} reachable states; "
                                "the problem is too large for the exact oracle")
                        j = index[s2] = len(states)
                        states.append(s2)
                        nxt.append(s2)
                    rows.append((i, a, p, j))
        layer = nxt
    return states, rows


def optimal_goal_probability(model: GroundModel, goal: GroundGoal, initial: int,
                             horizon: int | None = None, tol: float = 1e-10,
                             max_iterations: int = 1_000_000,
                             max_states: int = MAX_STATES,
                             abstract: bool = True) -> ValueIterationResult:
    """V_h(s_0) or V_∞(s_0) (see the module docstring); with ``abstract``, over the states with
    their irrelevant atoms cleared."""
    abstraction = None
    if abstract and goal.kind in ("literals", "any"):
        abstraction = Abstraction(model, goal.atoms(model))
    states, rows = reachable(model, goal, initial, max_states, abstraction)
    n = len(states)
    is_goal = np.array([goal.satisfied(model, s) for s in states], dtype=bool)
    pairs: dict[tuple[int, int], int] = {}
    pr, pc, pv, owner = [], [], [], []
    for i, a, p, j in rows:
        k = pairs.get((i, a))
        if k is None:
            k = pairs[(i, a)] = len(pairs)
            owner.append(i)
        pr.append(k)
        pc.append(j)
        pv.append(p)
    m = len(pairs)
    T = sp.csr_matrix((pv, (pr, pc)), shape=(m, n))
    owner_arr = np.array(owner, dtype=np.int64)
    v = is_goal.astype(float)
    it = 0
    limit = horizon if horizon is not None else max_iterations
    while it < limit:
        q = T @ v if m else np.zeros(0)
        best = np.zeros(n)
        if m:
            np.maximum.at(best, owner_arr, q)
        new = np.where(is_goal, 1.0, best)
        it += 1
        delta = float(np.max(np.abs(new - v))) if n else 0.0
        v = new
        if horizon is None and delta < tol:
            break
    log.info("value iteration: %d states, %d state-action pairs, %d iterations, V = %.6f",
             n, m, it, v[0])
    return ValueIterationResult(float(v[0]), n, it, horizon)
