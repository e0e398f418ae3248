"""h_add, the additive relaxed distance to a goal, of exact states.

The all-outcomes determinisation of a ground model has one deterministic action per outcome
of every ground rule; its delete relaxation keeps every literal once reached (atoms and their
negations are separate literals, so negative preconditions are relaxed the same way). The
additive heuristic (Bonet and Geffner 2001) of a literal ℓ in state s is

    c(ℓ) = 0 if ℓ holds in s,  else  min_{r achieves ℓ} [1 + Σ_{x ∈ ctx(r)} c(x)]

(∞ without an achiever), with unit action costs; a ``none`` literal (clear(x), inhandNil())
costs the sum over the negations of its atoms, and ``above``/``height`` literals one step when
they do not hold. The distance of a goal cube is the sum over its literals, of a disjunction
of cubes the least; a state whose distance is ∞ is a *dead end* of the relaxation, and so of
the problem: no sequence of actions reaches the goal from it. Costs are capped at the
dead-end value D (:data:`DEAD_END`).

Computed by Bellman-Ford sweeps over the goal's regression cone
(:class:`pbi.reasoning.regression.AchieverGraph`), vectorised over N states, until nothing
changes; models without derived literals (PPDDL) use the compiled sweeps of
:func:`pbi.reasoning.kernels.hadd_states`, which compute the same values.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pbi.reasoning.frontier import FactoredFrontier
from pbi.reasoning.ground import GroundModel
from pbi.reasoning.kernels import compressed, hadd_states
from pbi.reasoning.mdp import state_vectors
from pbi.reasoning.regression import AchieverGraph

DEAD_END = 1e5


class RelaxedDistance:
    """h_add to a goal given as disjoint cubes of model literals (see the module docstring).

    ``cubes``: (literals that must hold, literals that must not) per cube, literal indices of
    the model (atoms, then derived literals).
    """

    def __init__(self, model: GroundModel, cubes: Sequence[tuple[Sequence[int], Sequence[int]]],
                 dead_end: float = DEAD_END) -> None:
        self.model = model
        self.dead_end = dead_end
        probe = AchieverGraph(model, (), 0)
        self.cube_cols = [np.array(list(p) + [probe.negation(i) for i in n], dtype=np.int64)
                          for p, n in cubes]
        wanted = tuple(sorted({int(i) for c in self.cube_cols for i in c}))
        self.graph = AchieverGraph(model, wanted, None)
        g = self.graph
        L, D = g.L, g.D
        # literals whose cost is "one step when false": derived other than positive none
        kinds = [d.kind for d in model.derived]
        self.simple = np.array(
            [L + d for d in range(D) if kinds[d] != "none"]
            + [g.K + L + d for d in range(D)], dtype=np.int64)
        self._frontier = FactoredFrontier(model, 0.0) if D else None
        self._compiled = None
        if not D:
            La = model.n_atoms
            ctx = [list(r.pos) + [La + i for i in r.neg] for r in model.rules]
            ach = [sorted({i for o in r.outcomes for i in o.add}
                          | {La + i for o in r.outcomes for i in o.delete}) for r in model.rules]
            cube_lits = [list(p) + [La + i for i in n] for p, n in cubes]
            self._compiled = (*compressed(ctx), *compressed(ach), *compressed(cube_lits))

    def extended(self, bits: Sequence[int]) -> np.ndarray:
        """Extended marginals (N, K) of exact states (derived literals computed exactly)."""
        L = self.model.n_atoms
        atoms = state_vectors(list(bits), L).astype(float)
        if self._frontier is not None:
            return self._frontier.extend(atoms)
        ext = np.zeros((len(bits), L + 2))
        ext[:, :L] = atoms
        ext[:, L] = 1.0
        return ext

    def literal_costs(self, ext: np.ndarray) -> np.ndarray:
        """c over the value space (N, M) for the extended 0/1 vectors ``ext`` (N, K) of exact
        states."""
        g = self.graph
        D = self.dead_end
        miss = 1.0 - g.marginals(ext)
        c = miss * D
        if len(self.simple):
            c[:, self.simple] = miss[:, self.simple]
        if len(g.targets) == 0 and len(g.none_ids) == 0:
            return c
        for _ in range(len(g.wanted) + 1):
            before = c.copy()
            if len(g.targets):
                rule = 1.0 + np.add.reduceat(c[:, g.ctx_idx], g.ctx_start, axis=1)
                best = np.minimum.reduceat(rule[:, g.pair_rule], g.pair_start, axis=1)
                c[:, g.targets] = miss[:, g.targets] * np.minimum(D, best)
            if len(g.none_ids):
                c[:, g.none_ids] = np.minimum(
                    D, np.add.reduceat(c[:, g.none_idx], g.none_start, axis=1))
            if np.array_equal(c, before):
                break
        return c

    def distance(self, ext: np.ndarray) -> np.ndarray:
        """The goal's distance (N,) for the extended 0/1 vectors ``ext`` of exact states: the
        least over its cubes of the summed literal costs, capped at the dead-end value."""
        c = self.literal_costs(ext)
        if not self.cube_cols:
            return np.full(ext.shape[0], self.dead_end)
        per_cube = np.stack([c[:, cols].sum(axis=1) for cols in self.cube_cols], axis=1)
        return np.minimum(self.dead_end, per_cube.min(axis=1))

    def of_states(self, bits: Sequence[int]) -> np.ndarray:
        """h_add (N,) of exact states; the dead-end value where the goal is unreachable."""
        return self.of_vectors(state_vectors(list(bits), self.model.n_atoms))

    def of_vectors(self, states: np.ndarray) -> np.ndarray:
        """h_add (N,) of exact states given as 0/1 rows (N, L)."""
        if self._compiled is None:
            ext = self._frontier.extend(states.astype(float)) if self._frontier is not None \
                else np.concatenate([states, np.ones((len(states), 1)),
                                     np.zeros((len(states), 1))], axis=1).astype(float)
            return self.distance(ext)
        return hadd_states(np.ascontiguousarray(states, dtype=np.uint8), *self._compiled,
                           self.dead_end)
