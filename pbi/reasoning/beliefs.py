"""Planning from a belief state (formats.md, "Beliefs (optional, in a state)"), and the
diagnosis of a ``no_plan``.

The initial belief over a ground model's atoms is the product of the state's marginals
(:meth:`pbi.symbols.state.State.marginal`): 1 for a fact, its belief for an uncertain atom,
0 otherwise, each at most the presence of the atom's objects — a hypothesised object's
literals are scaled by its presence. PRADA's factored frontier starts from these marginals
directly (:meth:`pbi.reasoning.prada.Prada.decide_from`); every marginal 0 or 1 gives exactly
the exact state's vector, so the decision equals the decision from the facts. The planners
that search over exact states (LRTDP, UCT, SST) decide for the most likely state of the
factored belief, whose atoms are those with a marginal of at least ½. The goal counts as
reached only when it is certain under the belief (its probability, the product of its
literals' marginals, is 1).

Diagnosis. ``unreached``: the goal literals that no sampled sequence made likely (marginal ≥ ½
somewhere along a sequence; PRADA reports them), or for the planners that do not sample
sequences, the goal literals whose marginal is below ½ now. ``unsupported``: the objects other
than tables, not in hand and not off the table, whose support is not certain — the
probabilities of their ``on`` atoms sum to less than 1 (a hypothesised support, a belief, or
nothing seen below them).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from pbi.reasoning.decision import GOAL_REACHED, Decision, Diagnosis, Planner
from pbi.reasoning.frontier import FactoredFrontier
from pbi.reasoning.goals import GroundGoal
from pbi.reasoning.ground import GroundModel
from pbi.reasoning.prada import Prada
from pbi.symbols.state import State

CERTAIN = 1.0 - 1e-9
LIKELY = 0.5


def marginals(model: GroundModel, state: State) -> np.ndarray:
    """The state's marginals of the model's atoms (L,)."""
    b = np.zeros(model.n_atoms)
    for a in state.facts:
        i = model.atom_index(str(a))
        if i is not None:
            b[i] = state.marginal(a)
    for a in state.beliefs:
        i = model.atom_index(str(a))
        if i is not None:
            b[i] = state.marginal(a)
    return b


def most_likely_bits(b: np.ndarray) -> int:
    """The most likely exact state of a factored belief: the atoms with marginal ≥ ½."""
    return sum(1 << int(i) for i in np.flatnonzero(b >= LIKELY))


def unsupported(state: State) -> tuple[str, ...]:
    """The objects whose support is not certain (see the module docstring)."""
    special = {a.args[0] for a in state.facts if a.name in ("table", "inhand", "out")
               and len(a.args) == 1}
    support: dict[str, float] = {}
    for a in list(state.facts) + list(state.beliefs):
        if a.name == "on" and len(a.args) == 2:
            support[a.args[0]] = support.get(a.args[0], 0.0) + state.marginal(a)
    return tuple(x for x in state.objects
                 if x not in special and support.get(x, 0.0) < CERTAIN)


def unreached_now(model: GroundModel, goal: GroundGoal, ext: np.ndarray) -> tuple[str, ...]:
    """The goal literals whose marginal is below ½ under the belief ``ext`` (1, K)."""
    if goal.kind == "clearance":
        return () if goal.reward_belief(ext)[0] >= LIKELY else ("clearance",)
    m = goal.literal_marginals(ext)[0]
    return tuple(n for n, p in zip(goal.literal_names(model), m, strict=True) if p < LIKELY)


def decide_from_belief(planner: Planner, model: GroundModel, goal: GroundGoal,
                       state: State) -> Decision:
    """The planner's decision for a state with beliefs (see the module docstring)."""
    start = time.perf_counter()
    b = marginals(model, state)
    ext = FactoredFrontier(model).extend(b[None, :])
    if goal.probability(ext)[0] >= CERTAIN:
        return Decision(None, (), 0.0, GOAL_REACHED, time.perf_counter() - start)
    if isinstance(planner, Prada):
        return planner.decide_from(model, goal, b, start)
    return planner.decide(model, goal, most_likely_bits(b))


def with_diagnosis(decision: Decision, model: GroundModel, goal: GroundGoal, state: State,
                   bits: int) -> Decision:
    """``decision`` with its diagnosis completed when it gives no action and the goal is not
    reached."""
    if decision.action is not None or decision.reason == GOAL_REACHED:
        return decision
    unreached = decision.diagnosis.unreached if decision.diagnosis is not None else None
    if unreached is None:
        ff = FactoredFrontier(model)
        b = marginals(model, state) if state.uncertain else model.vector(bits)
        unreached = unreached_now(model, goal, ff.extend(b[None, :]))
    return replace(decision, diagnosis=Diagnosis(unreached, unsupported(state)))
