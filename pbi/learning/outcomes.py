"""InduceOuts and LearnParameters (Pasula, Zettlemoyer and Kaelbling 2007, §5.1.2–5.1.3).

Given the examples a rule covers, each with its binding σ, an outcome o (a set of lifted literal
changes) *covers* example e when applying σ(o) to s_e gives s'_e. Because σ is injective this is

    Δ_e ⊆ o   and   every literal of o holds in s'_e under σ,

where Δ_e is the lifted change set of e (its added atoms as positive, removed atoms as negative
literals over the rule's variables; examples whose changes name objects outside σ's image can
only be explained by noise).

LearnParameters: for outcomes o_1..o_m with coverage matrix C (C_eo = 1 when o covers e), maximise
the concave log-likelihood on the simplex

    L(p, p_noise) = Σ_e log( Σ_o C_eo p_o + p_noise · p_min ),   Σ_o p_o + p_noise = 1,  p ≥ 0,

with p_noise ≥ noise_floor (so that held-out surprises stay finite). Optionally a prior
λ·log p_noise is added (a Beta(1+λ, 1) prior on the noise probability: the MAP estimate counts
λ extra noise examples), so that a rule that saw no noise in n examples keeps p_noise ≈ λ/(n+λ).
When no example is covered by two outcomes the maximiser is the frequency p_o = n_o / (N+λ),
p_noise = (n_noise + λ) / (N+λ) (then the floor is imposed by scaling the outcome masses by
1 − floor). Otherwise EM on the mixture weights:

    r_eo = C_eo p_o / P_e,  r_e,noise = p_noise p_min / P_e,
    p_o ← Σ_e r_eo / (N+λ),  p_noise ← (Σ_e r_e,noise + λ) / (N+λ),

which increases the objective monotonically and converges to its maximum (it is concave in
the weights).

InduceOuts: greedy hill climbing on L* − α · Σ_o |o| (L* the maximised likelihood), starting from
the distinct Δ_e as outcomes, with moves *remove an outcome*, *add the union of two outcomes*, and
*merge two outcomes into their union*.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from pbi.learning.data import Example
from pbi.symbols.literal import Atom, Literal
from pbi.symbols.rules import Outcome

EM_MAX_ITERATIONS = 2000
EM_TOLERANCE = 1e-10
ZERO_P = 1e-12


@dataclass(frozen=True)
class FittedOutcomes:
    """Outcomes with learned probabilities for the examples of one rule."""

    outcomes: tuple[Outcome, ...]
    p_noise: float
    log_likelihood: float
    n_literals: int
    n_explained: int = 0


def lift_changes(ex: Example, binding: Mapping[str, str]) -> frozenset[Literal] | None:
    """Δ_e over the rule's variables, or None when a change names an unbound object."""
    inverse = {obj: var for var, obj in binding.items()}
    out: list[Literal] = []
    for atoms, positive in ((ex.added, True), (ex.removed, False)):
        for a in atoms:
            try:
                args = tuple(inverse[o] for o in a.args)
            except KeyError:
                return None
            out.append(Literal(Atom(a.name, args), positive))
    return frozenset(out)


def learn_parameters(
    cover: np.ndarray, weights: np.ndarray, p_min: float, noise_floor: float,
    noise_prior: float = 0.0,
) -> tuple[np.ndarray, float, float]:
    """Maximise L + λ·log p_noise over the simplex (λ = ``noise_prior``). ``cover`` is (n, m)
    bool, ``weights`` (n,) counts.

    Returns (p (m,), p_noise, L) — L without the prior term."""
    n, m = cover.shape
    total = float(weights.sum())
    if total == 0:
        return np.zeros(m), 1.0, 0.0
    per_row = cover.sum(axis=1)
    if m == 0 or per_row.max() <= 1:
        counts = (cover * weights[:, None]).sum(axis=0).astype(float)
        p = counts / (total + noise_prior)
        p_noise = 1.0 - float(p.sum())
        if p_noise < noise_floor:
            p = p * (1.0 - noise_floor) / max(float(p.sum()), 1e-300)
            p_noise = noise_floor
    else:
        p = np.full(m, (1.0 - 0.1) / m)
        p_noise = 0.1
        c = cover.astype(float)
        prev = -math.inf
        for _ in range(EM_MAX_ITERATIONS):
            lik = c @ p + p_noise * p_min
            ratio = weights / lik
            new_p = p * (c.T @ ratio) / (total + noise_prior)
            new_noise = (p_noise * p_min * float(ratio.sum()) + noise_prior) / (total + noise_prior)
            if new_noise < noise_floor:
                new_p = new_p * (1.0 - noise_floor) / max(float(new_p.sum()), 1e-300)
                new_noise = noise_floor
            p, p_noise = new_p, new_noise
            ll = float(weights @ np.log(lik))
            if ll - prev < EM_TOLERANCE * max(1.0, abs(ll)):
                break
            prev = ll
    lik = cover.astype(float) @ p + p_noise * p_min
    with np.errstate(divide="ignore"):
        ll = float(weights @ np.log(lik))
    return p, p_noise, ll


class _Problem:
    """The examples of one rule, grouped by their change sets, for outcome coverage queries."""

    def __init__(self, items: Sequence[tuple[Example, Mapping[str, str]]]) -> None:
        self.items = items
        self.deltas: list[frozenset[Literal] | None] = [lift_changes(e, b) for e, b in items]
        self.groups: dict[frozenset[Literal], list[int]] = {}
        for i, d in enumerate(self.deltas):
            if d is not None:
                self.groups.setdefault(d, []).append(i)
        self._cover: dict[frozenset[Literal], np.ndarray] = {}

    def cover(self, o: frozenset[Literal]) -> np.ndarray:
        got = self._cover.get(o)
        if got is not None:
            return got
        col = np.zeros(len(self.items), dtype=bool)
        for d, idx in self.groups.items():
            if not d <= o:
                continue
            extra = o - d
            if not extra:
                col[idx] = True
                continue
            for i in idx:
                ex, b = self.items[i]
                nxt = ex.exp.next
                col[i] = all(nxt.holds(lit.substitute(b)) for lit in extra)
        self._cover[o] = col
        return col


def _sorted_changes(o: frozenset[Literal]) -> tuple[Literal, ...]:
    return tuple(sorted(o, key=lambda lit: (not lit.positive, str(lit.atom))))


def induce_outcomes(
    items: Sequence[tuple[Example, Mapping[str, str]]],
    alpha: float,
    p_min: float,
    noise_floor: float,
    min_support: int = 1,
    noise_prior: float = 0.0,
) -> FittedOutcomes:
    """InduceOuts followed by LearnParameters for the examples ``items`` (example, binding).

    Only change sets seen in at least ``min_support`` examples become candidate outcomes, and
    "no change", which costs no literals."""
    if not items:
        return FittedOutcomes((), 1.0, 0.0, 0)
    prob = _Problem(items)
    weights = np.ones(len(items))

    def evaluate(outs: tuple[frozenset[Literal], ...]) -> tuple[float, np.ndarray, float, float]:
        cover = np.stack([prob.cover(o) for o in outs], axis=1) if outs else \
            np.zeros((len(items), 0), dtype=bool)
        rows, counts = _compress(cover, weights)
        p, p_noise, ll = learn_parameters(rows, counts, p_min, noise_floor, noise_prior)
        return ll - alpha * sum(len(o) for o in outs), p, p_noise, ll

    candidates = [d for d, idx in prob.groups.items() if len(idx) >= min_support or not d]
    current = tuple(sorted(candidates, key=lambda d: (-len(prob.groups[d]),
                                                        _sorted_changes(d).__repr__())))
    best = evaluate(current)
    while True:
        moves: list[tuple[frozenset[Literal], ...]] = []
        for i in range(len(current)):
            moves.append(current[:i] + current[i + 1:])
        for i in range(len(current)):
            for j in range(i + 1, len(current)):
                u = current[i] | current[j]
                if u in current or any(lit.negated() in u for lit in u):
                    continue
                cu = prob.cover(u)
                if not (cu & ~prob.cover(current[i])).any() or \
                        not (cu & ~prob.cover(current[j])).any():
                    continue
                moves.append(current + (u,))
                moves.append(tuple(o for k, o in enumerate(current) if k not in (i, j)) + (u,))
        improved = None
        for mv in moves:
            res = evaluate(mv)
            if res[0] > best[0] + 1e-9 and (improved is None or res[0] > improved[1][0]):
                improved = (mv, res)
        if improved is None:
            break
        current, best = improved
    _, p, p_noise, ll = best
    explained = np.zeros(len(items), dtype=bool)
    for o, pi in zip(current, p, strict=True):
        if pi > ZERO_P:
            explained |= prob.cover(o)
    outcomes = tuple(Outcome(float(pi), _sorted_changes(o))
                     for o, pi in zip(current, p, strict=True) if pi > ZERO_P)
    # renormalise after dropping zero outcomes so that Σ p_o + p_noise = 1 exactly
    s = sum(o.p for o in outcomes) + p_noise
    outcomes = tuple(Outcome(o.p / s, o.changes) for o in outcomes)
    p_noise = p_noise / s
    return FittedOutcomes(outcomes, p_noise, ll, sum(len(o.changes) for o in outcomes),
                          int(explained.sum()))


def _compress(cover: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Merge identical coverage rows, summing their weights."""
    if cover.shape[0] == 0:
        return cover, weights
    if cover.shape[1] == 0:
        return cover[:1], np.array([weights.sum()])
    rows, inverse = np.unique(cover, axis=0, return_inverse=True)
    counts = np.bincount(inverse.ravel(), weights=weights, minlength=rows.shape[0])
    return rows, counts
