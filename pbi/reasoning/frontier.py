"""Factored-frontier inference in the dynamic Bayesian network of a ground model, as PRADA
(Lang and Toussaint, ICML 2009; JAIR 39, 2010) uses it (:mod:`pbi.reasoning.prada`).

The belief over the state at time t is a product of per-literal marginals b_t(i) = P(s_t(i)),
i over the primitive atoms (shape (L,); a batch of beliefs has shape (N, L)). Derived literals
get marginals from the belief by these approximations (they assume independence):

- ``none`` (clear(x), inhandNil()):  P = Π_{j ∈ atoms} (1 − b(j)) — exact when the atoms are
  independent;
- above(x,y): the fixpoint of
  P(above(x,y)) = 1 − (1 − b(on(x,y))) Π_z (1 − b(on(x,z))·P(above(z,y)))
  (a noisy-or over the first step of the chain), iterated |objects| times;
- height(x) op k: height(x) = Σ_y above(x,y) with independent Bernoulli terms (a Poisson-binomial
  distribution), whose probability of ``op k`` is computed by dynamic programming.

The context of ground rule r holds with probability φ_r = Π_{i ∈ pos_r} b(i) Π_{j ∈ neg_r} (1 −
b(j)). The probability that r is *the* rule that applies to its action a is

    P(r) = φ_r · Π_{r' ≠ r, a(r') = a} (1 − φ_r')            (DESIGN.md §7)

(or P(r) = φ_r for ``exclusive`` models, whose rules of one action have disjoint contexts).
The events "r applies" are disjoint, so P(s'(i) ∧ no rule applies) = b(i) − Σ_r P(r) c_r(i),
where c_r(i) = P(s(i) | r applies) is taken as 1 if i ∈ pos_r (or i is an atom of a positive
``none`` literal of the context: 0), 0 if i ∈ neg_r, and b(i) otherwise. With A = Σ_r P(r) the
next marginal of literal i is

    b'(i) = b(i) + Σ_r P(r)·[α_r(i) + (β_r(i) − (1 − ν_r))·c_r(i)] + ε (1 − 2 b(i)) η·[i dynamic],

    α_r(i) = Σ_{o: i ∈ add_o} p_o,   β_r(i) = Σ_{o: i ∉ add_o ∪ del_o} p_o,
    η = (1 − A) ν_d + Σ_r P(r) ν_r,

with ν_r the rule's and ν_d the default rule's noise probability: an outcome sets i (add), clears
it (delete) or keeps it (as given the context), and the noise outcome keeps the literal but
"spreads a small mass", flipping it with probability ε = ``noise_spread`` if some outcome ever
changes it. For one step from a product belief this is exact when the probabilities P(r) and
c_r(i) are: e.g. when an action has one rule, or its rules' contexts use disjoint independent
literals that the other rules do not change, and the noise outcome changes nothing (ε = 0).
Vectorised: φ for all rules at once is a product over
the concatenated context entries (``np.multiply.reduceat``), the exclusion products a sum of
logs per action (``np.add.reduceat``), and the outcome impacts a scatter over the literals each
rule touches (``np.bincount``), for all N sampled sequences together.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pbi.reasoning.ground import GroundModel, compare

LOG_FLOOR = 1e-12


@dataclass(frozen=True)
class FrontierArrays:
    """A ground model compiled for :class:`FactoredFrontier` (index arrays over its rules)."""

    L: int
    D: int
    K: int
    ctx_idx: np.ndarray  # (E,) indices into the extended literal vector
    ctx_pos: np.ndarray  # (E,) bool
    ctx_start: np.ndarray  # (R,)
    rule_action: np.ndarray  # (R,) position of the rule's action among act_ids
    act_ids: np.ndarray  # (A',) model action index of each action that has rules
    act_start: np.ndarray  # (A',) first rule of each such action
    act_pos: dict  # model action index -> position in act_ids
    act_rules: np.ndarray  # (A', Kmax) rule indices, padded with R (a dummy rule)
    keep: np.ndarray  # (R+1,) 1 - p_noise
    noise: np.ndarray  # (R+1,) p_noise
    t_idx: np.ndarray  # (R+1, T) touched literal indices, padded with L (a scratch column)
    t_alpha: np.ndarray
    t_beta: np.ndarray
    t_g1: np.ndarray
    t_g2: np.ndarray
    dyn: np.ndarray  # (L,) float, 1 where some outcome changes the atom
    none_idx: np.ndarray
    none_start: np.ndarray
    none_ids: np.ndarray  # derived positions of kind none
    above_ids: list
    height_ids: list
    on_matrix_idx: np.ndarray  # (n, n) atom index of on(x,y) or -1


def compile_frontier(model: GroundModel) -> FrontierArrays:
    """The index arrays of :class:`FactoredFrontier` for ``model``."""
    L, D = model.n_atoms, len(model.derived)
    K = L + D + 2
    TRUE, FALSE = L + D, L + D + 1
    ctx_idx: list[int] = []
    ctx_pos: list[bool] = []
    ctx_start: list[int] = []
    touched: list[list[tuple[int, float, float, float, float]]] = []
    R = len(model.rules)
    for r in model.rules:
        ctx_start.append(len(ctx_idx))
        ctx_idx.append(TRUE)
        ctx_pos.append(True)
        for i in r.pos:
            ctx_idx.append(i)
            ctx_pos.append(True)
        for i in r.neg:
            ctx_idx.append(i)
            ctx_pos.append(False)
        lits = set(i for i in r.pos + r.neg if i < L)
        for o in r.outcomes:
            lits.update(o.add)
            lits.update(o.delete)
        known_false = set(i for i in r.neg if i < L)
        for d in r.pos:
            if d >= L and model.derived[d - L].kind == "none":
                known_false.update(model.derived[d - L].atoms)
        rows = []
        for i in sorted(lits):
            alpha = sum(o.p for o in r.outcomes if i in o.add)
            beta = sum(o.p for o in r.outcomes if i not in o.add and i not in o.delete)
            g1 = 1.0 if i in r.pos else 0.0
            g2 = 0.0 if (i in r.pos or i in known_false) else 1.0
            rows.append((i, alpha, beta, g1, g2))
        touched.append(rows)
    T = max((len(t) for t in touched), default=1) or 1
    t_idx = np.full((R + 1, T), L, dtype=np.int64)
    t_alpha = np.zeros((R + 1, T))
    t_beta = np.zeros((R + 1, T))
    t_g1 = np.zeros((R + 1, T))
    t_g2 = np.zeros((R + 1, T))
    for k, rows in enumerate(touched):
        for j, (i, a, b, g1, g2) in enumerate(rows):
            t_idx[k, j], t_alpha[k, j], t_beta[k, j], t_g1[k, j], t_g2[k, j] = i, a, b, g1, g2
    act_ids = sorted({r.action for r in model.rules})
    act_pos = {a: k for k, a in enumerate(act_ids)}
    rule_action = np.array([act_pos[r.action] for r in model.rules], dtype=np.int64)
    act_start = np.array([model.rules_of(a)[0] for a in act_ids], dtype=np.int64)
    kmax = max((len(model.rules_of(a)) for a in act_ids), default=1)
    act_rules = np.full((len(act_ids), kmax), R, dtype=np.int64)
    for k, a in enumerate(act_ids):
        rs = model.rules_of(a)
        act_rules[k, : len(rs)] = rs
    keep = np.array([1.0 - r.p_noise for r in model.rules] + [0.0])
    noise = np.array([r.p_noise for r in model.rules] + [0.0])
    none_idx: list[int] = []
    none_start: list[int] = []
    none_ids: list[int] = []
    above_ids: list[int] = []
    height_ids: list[int] = []
    for d, spec in enumerate(model.derived):
        if spec.kind == "none":
            none_ids.append(d)
            none_start.append(len(none_idx))
            none_idx.append(FALSE)
            none_idx.extend(spec.atoms)
        elif spec.kind == "above":
            above_ids.append(d)
        else:
            height_ids.append(d)
    n = len(model.objects)
    on_matrix_idx = np.full((n, n), -1, dtype=np.int64)
    for a, x, y in zip(model.on.atom, model.on.upper, model.on.lower, strict=True):
        on_matrix_idx[x, y] = a
    return FrontierArrays(
        L, D, K, np.array(ctx_idx, dtype=np.int64), np.array(ctx_pos, dtype=bool),
        np.array(ctx_start, dtype=np.int64), rule_action, np.array(act_ids, dtype=np.int64),
        act_start, act_pos, act_rules, keep, noise, t_idx, t_alpha, t_beta, t_g1, t_g2,
        model.dynamic_atoms().astype(float), np.array(none_idx, dtype=np.int64),
        np.array(none_start, dtype=np.int64), np.array(none_ids, dtype=np.int64),
        above_ids, height_ids, on_matrix_idx)


def _poisson_binomial_cdf(p: np.ndarray) -> np.ndarray:
    """P(Σ Bernoulli(p_j) = k) for k = 0..m; ``p`` (N, m) → (N, m+1)."""
    N, m = p.shape
    dist = np.zeros((N, m + 1))
    dist[:, 0] = 1.0
    for j in range(m):
        q = p[:, j : j + 1]
        dist[:, 1:] = dist[:, 1:] * (1 - q) + dist[:, :-1] * q
        dist[:, 0] *= 1 - q[:, 0]
    return dist


class FactoredFrontier:
    """Factored-frontier inference on a ground model (see the module docstring)."""

    def __init__(self, model: GroundModel, noise_spread: float = 0.01,
                 arrays: FrontierArrays | None = None) -> None:
        self.model = model
        self.a = arrays if arrays is not None else compile_frontier(model)
        self.noise_spread = noise_spread

    def extend(self, b: np.ndarray) -> np.ndarray:
        """Marginals of atoms, derived literals, TRUE and FALSE: (N, L) → (N, K)."""
        a = self.a
        N = b.shape[0]
        ext = np.empty((N, a.K))
        ext[:, : a.L] = b
        ext[:, a.L + a.D] = 1.0
        ext[:, a.L + a.D + 1] = 0.0
        if len(a.none_ids):
            vals = np.multiply.reduceat(1.0 - ext[:, a.none_idx], a.none_start, axis=1)
            ext[:, a.L + a.none_ids] = vals
        if a.above_ids or a.height_ids:
            above = self._above(b)
            for d in a.above_ids:
                spec = self.model.derived[d]
                ext[:, a.L + d] = above[:, spec.x, spec.y]
            for d in a.height_ids:
                spec = self.model.derived[d]
                dist = _poisson_binomial_cdf(np.delete(above[:, spec.x, :], spec.x, axis=1))
                ks = np.arange(dist.shape[1])
                mask = np.array([compare(int(k), spec.op, spec.value) for k in ks], dtype=float)
                ext[:, a.L + d] = dist @ mask
        return ext

    def _above(self, b: np.ndarray) -> np.ndarray:
        a = self.a
        n = a.on_matrix_idx.shape[0]
        N = b.shape[0]
        on = np.zeros((N, n, n))
        mask = a.on_matrix_idx >= 0
        on[:, mask] = b[:, a.on_matrix_idx[mask]]
        above = on.copy()
        for _ in range(n):
            # 1 - above(x,y) = (1 - on(x,y)) Π_z (1 - on(x,z) above(z,y))
            prod = np.exp(np.log(np.clip(1.0 - on[:, :, :, None] * above[:, None, :, :],
                                         LOG_FLOOR, 1.0)).sum(axis=2))
            new = 1.0 - (1.0 - on) * prod
            if np.allclose(new, above, atol=1e-9):
                above = new
                break
            above = new
        idx = np.arange(n)
        above[:, idx, idx] = 0.0
        return above

    def applicability(self, ext: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """P(r applies) (N, R) and action weights w(a) = Σ_{r of a} P(r) (N, A')."""
        a = self.a
        if len(a.ctx_start) == 0:
            return np.zeros((ext.shape[0], 0)), np.zeros((ext.shape[0], 0))
        vals = ext[:, a.ctx_idx]
        f = np.where(a.ctx_pos, vals, 1.0 - vals)
        phi = np.multiply.reduceat(f, a.ctx_start, axis=1)
        if self.model.exclusive:
            p = phi
        else:
            l1m = np.log(np.clip(1.0 - phi, LOG_FLOOR, 1.0))
            s = np.add.reduceat(l1m, a.act_start, axis=1)
            p = phi * np.exp(s[:, a.rule_action] - l1m)
        w = np.add.reduceat(p, a.act_start, axis=1)
        return p, w

    def step(self, b: np.ndarray, ext: np.ndarray, p_rule: np.ndarray,
             actions: np.ndarray) -> np.ndarray:
        """The next beliefs (N, L) after ``actions`` (N,) positions in ``act_ids`` (−1: none)."""
        a = self.a
        N, L = b.shape
        act = np.where(actions >= 0, actions, 0)
        rules = a.act_rules[act]  # (N, Kmax)
        rules = np.where((actions >= 0)[:, None], rules, len(a.keep) - 1)
        p_pad = np.concatenate([p_rule, np.zeros((N, 1))], axis=1)
        pr = np.take_along_axis(p_pad, rules, axis=1)  # (N, Kmax)
        A = pr.sum(axis=1)
        nd = self.model.default_p_noise
        noise_coef = (1.0 - A) * nd + (pr * a.noise[rules]).sum(axis=1)
        none = actions < 0
        noise_coef[none] = 0.0
        out = b + (noise_coef * self.noise_spread)[:, None] * (1.0 - 2.0 * b) * a.dyn
        idx = a.t_idx[rules]  # (N, Kmax, T)
        bpad = np.concatenate([b, np.zeros((N, 1))], axis=1)
        bt = np.take_along_axis(bpad[:, None, :], idx, axis=2)
        ct = a.t_g1[rules] + a.t_g2[rules] * bt
        delta = pr[:, :, None] * (a.t_alpha[rules]
                                  + (a.t_beta[rules] - a.keep[rules][:, :, None]) * ct)
        delta[none] = 0.0
        flat = (np.arange(N)[:, None, None] * (L + 1) + idx).ravel()
        add = np.bincount(flat, weights=delta.ravel(), minlength=N * (L + 1))
        out += add.reshape(N, L + 1)[:, :L]
        np.clip(out, 0.0, 1.0, out=out)
        return out


