"""Relaxed goal regression: how close a (factored) belief is to making each literal true.

Used to shape the reward of literal goals (:mod:`pbi.reasoning.goals`). Over the ground model's
literals — atoms a, their negations ¬a, derived literals — the *regression value* is the fixpoint
of (iterated ``depth`` times, starting from the marginals m):

    V(ℓ) = max( m(ℓ),  κ · max_{r achieves ℓ} Π_{c ∈ ctx_r} V(c) )    for ℓ = a or ¬a,
    V(d) = Π_{a ∈ atoms(d)} V(¬a)                                    for a ``none`` literal d,

where r achieves a (¬a) when one of its outcomes adds (deletes) a, and κ = ½ discounts each
regression step. It is the additive heuristic of classical planning (h_add, with costs
−log V / −log κ) relaxed to ignore deletes and the other outcomes, on marginals instead of a
state: a literal two achieving actions away whose preconditions hold gets κ², one whose achiever
needs two further literals each one step away gets κ³. V(ℓ) = 1 exactly when m(ℓ) = 1, and
V ≤ max(m, κ) otherwise. Negated derived literals keep their marginal.

Only the *regression cone* of the goal is computed: the literals and rules that ``depth`` steps
of regression from the goal literals can reach. Vectorised over beliefs (N rows): the context
products are one ``np.multiply.reduceat`` over the
concatenated context entries, the best achiever one ``np.maximum.reduceat`` over (literal, rule)
pairs grouped by literal.
"""

from __future__ import annotations

import numpy as np

from pbi.reasoning.ground import GroundModel

KAPPA = 0.5
DEPTH = 4


class AchieverGraph:
    """The rules that achieve the literals of one ground model, restricted to the regression
    cone of a set of goal literals: what ``depth`` steps of regression from them can reach
    (None: all steps, until nothing new is reached; ``goal`` None: the whole model).

    Value space: ext columns 0..K−1 (atoms, derived, TRUE, FALSE, as in
    :class:`pbi.reasoning.frontier.FactoredFrontier`), then ¬a for each atom (K + a), then ¬d
    for each derived literal (K + L + d). Index arrays for vectorised sweeps: the contexts of
    the cone's rules (``ctx_idx`` grouped by ``ctx_start``, each group led by TRUE), the
    literals with achievers (``targets``) and their achieving rules (``pair_rule`` grouped by
    ``pair_start``), and the ``none`` literals of the cone with their negated atoms
    (``none_ids``; ``none_idx`` grouped by ``none_start``, each group led by TRUE).
    """

    def __init__(self, model: GroundModel, goal: tuple[int, ...] | None = None,
                 depth: int | None = DEPTH) -> None:
        L, D = model.n_atoms, len(model.derived)
        self.L, self.D = L, D
        self.K = L + D + 2
        self.M = self.K + L + D
        TRUE = L + D
        achievers: dict[int, set[int]] = {}
        for k, r in enumerate(model.rules):
            for o in r.outcomes:
                for a in o.add:
                    achievers.setdefault(a, set()).add(k)
                for a in o.delete:
                    achievers.setdefault(self.K + a, set()).add(k)
        contexts = [tuple(r.pos) + tuple(self.negation(i) for i in r.neg) for r in model.rules]
        none_of = {L + d: tuple(self.K + a for a in spec.atoms)
                   for d, spec in enumerate(model.derived) if spec.kind == "none"}
        if goal is None:
            wanted = set(achievers) | set(none_of)
            rules = set(range(len(model.rules)))
        else:
            wanted, rules = set(), set()
            frontier = set(goal)
            steps = 0
            while frontier and (depth is None or steps < depth + 1):
                steps += 1
                new: set[int] = set()
                for t in frontier - wanted:
                    wanted.add(t)
                    new.update(none_of.get(t, ()))
                    for k in achievers.get(t, ()):
                        if k not in rules:
                            rules.add(k)
                            new.update(contexts[k])
                frontier = new
        self.wanted = frozenset(wanted)
        rule_list = sorted(rules)
        self.rules = np.array(rule_list, dtype=np.int64)
        position = {k: j for j, k in enumerate(rule_list)}
        ctx_idx: list[int] = []
        ctx_start: list[int] = []
        for k in rule_list:
            ctx_start.append(len(ctx_idx))
            ctx_idx.append(TRUE)
            ctx_idx.extend(contexts[k])
        self.targets = np.array(sorted(t for t in wanted if t in achievers), dtype=np.int64)
        pair_rule: list[int] = []
        pair_start: list[int] = []
        for t in self.targets:
            pair_start.append(len(pair_rule))
            pair_rule.extend(sorted(position[k] for k in achievers[int(t)] if k in position))
        self.ctx_idx = np.array(ctx_idx, dtype=np.int64)
        self.ctx_start = np.array(ctx_start, dtype=np.int64)
        self.pair_rule = np.array(pair_rule, dtype=np.int64)
        self.pair_start = np.array(pair_start, dtype=np.int64)
        none_idx: list[int] = []
        none_start: list[int] = []
        none_ids: list[int] = []
        for d, spec in enumerate(model.derived):
            if spec.kind == "none" and L + d in wanted:
                none_ids.append(L + d)
                none_start.append(len(none_idx))
                none_idx.append(TRUE)
                none_idx.extend(self.K + a for a in spec.atoms)
        self.none_idx = np.array(none_idx, dtype=np.int64)
        self.none_start = np.array(none_start, dtype=np.int64)
        self.none_ids = np.array(none_ids, dtype=np.int64)

    def negation(self, i: int) -> int:
        """The value-space index of ¬ℓ for literal index i (atom or derived)."""
        return self.K + i if i < self.L else self.K + self.L + (i - self.L)

    def marginals(self, ext: np.ndarray) -> np.ndarray:
        """The value-space marginals (N, M) of extended marginals ``ext`` (N, K)."""
        N = ext.shape[0]
        m = np.empty((N, self.M))
        m[:, : self.K] = ext
        m[:, self.K : self.K + self.L] = 1.0 - ext[:, : self.L]
        m[:, self.K + self.L :] = 1.0 - ext[:, self.L : self.L + self.D]
        return m


class Regression:
    """Regression values for the literals of one ground model (see the module docstring), in
    the value space of :class:`AchieverGraph`."""

    def __init__(self, model: GroundModel, goal: tuple[int, ...] | None = None,
                 kappa: float = KAPPA, depth: int = DEPTH) -> None:
        self.graph = AchieverGraph(model, goal, depth)
        self.kappa = kappa
        self.depth = depth

    def negation(self, i: int) -> int:
        """The value-space index of ¬ℓ for literal index i (atom or derived)."""
        return self.graph.negation(i)

    def values(self, ext: np.ndarray) -> np.ndarray:
        """Regression values (N, M) from extended marginals ``ext`` (N, K)."""
        g = self.graph
        m = g.marginals(ext)
        v = m.copy()
        if len(g.ctx_start) == 0 or len(g.targets) == 0:
            return v
        base = m[:, g.targets]
        for _ in range(self.depth):
            ctx = np.multiply.reduceat(v[:, g.ctx_idx], g.ctx_start, axis=1)
            best = np.maximum.reduceat(ctx[:, g.pair_rule], g.pair_start, axis=1)
            v[:, g.targets] = np.maximum(base, self.kappa * best)
            if len(g.none_ids):
                v[:, g.none_ids] = np.maximum(
                    m[:, g.none_ids],
                    np.multiply.reduceat(v[:, g.none_idx], g.none_start, axis=1))
        return v
