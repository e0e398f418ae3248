"""PRADA and A-PRADA (Lang and Toussaint, ICML 2009; JAIR 39, 2010): planning by approximate
inference in the dynamic Bayesian network of a ground model.

Factored frontier
-----------------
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
the ``final`` objective of :mod:`pbi.reasoning.planner`); V_0 is the value of doing nothing.
The best prefix over all samples gives the plan and its first action; when no prefix beats V_0
the planner answers no action. A-PRADA then repeatedly deletes the single action whose removal
improves the plan's value most, while some deletion improves it.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass

import numpy as np

from pbi.reasoning.ground import GroundModel, compare
from pbi.reasoning.planner import Decision, already_reached, objective_weights

log = logging.getLogger(__name__)

LOG_FLOOR = 1e-12


@dataclass
class _Arrays:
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


def _arrays(model: GroundModel) -> _Arrays:
    cached = model._cache.get("prada")
    if cached is not None:
        return cached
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
    arr = _Arrays(
        L, D, K, np.array(ctx_idx, dtype=np.int64), np.array(ctx_pos, dtype=bool),
        np.array(ctx_start, dtype=np.int64), rule_action, np.array(act_ids, dtype=np.int64),
        act_start, act_pos, act_rules, keep, noise, t_idx, t_alpha, t_beta, t_g1, t_g2,
        model.dynamic_atoms().astype(float), np.array(none_idx, dtype=np.int64),
        np.array(none_start, dtype=np.int64), np.array(none_ids, dtype=np.int64),
        above_ids, height_ids, on_matrix_idx)
    model._cache["prada"] = arr
    return arr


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

    def __init__(self, model: GroundModel, noise_spread: float = 0.01):
        self.model = model
        self.a = _arrays(model)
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


@dataclass(frozen=True)
class PradaSettings:
    horizon: int = 5
    samples: int = 500
    gamma: float = 0.95
    noise_spread: float = 0.01
    time_limit_s: float | None = None
    objective: str = "discounted"


class Prada:
    """PRADA; with ``adaptive`` A-PRADA (see the module docstring)."""

    def __init__(self, settings: PradaSettings | None = None, seed: int = 0,
                 adaptive: bool = False):
        self.settings = settings or PradaSettings()
        self.rng = np.random.default_rng(seed)
        self.adaptive = adaptive
        self.name = "a-prada" if adaptive else "prada"

    def _tails(self) -> tuple[np.ndarray, np.ndarray, float]:
        s = self.settings
        w, tail, cost = objective_weights(s.horizon, s.gamma, s.objective)
        return np.array(w[1:]), np.array(tail), cost  # w_t for t = 1..H, Σ_{t>k} w_t

    def evaluate(self, ff: FactoredFrontier, goal, b0: np.ndarray,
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

    def decide(self, model: GroundModel, goal, bits: int) -> Decision:
        start = time.perf_counter()
        if (reached := already_reached(model, goal, bits, start)) is not None:
            return reached
        s = self.settings
        H, N = s.horizon, s.samples
        ff = FactoredFrontier(model, s.noise_spread)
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

    def _shorten(self, ff, goal, b0, plan: list[int], value: float) -> tuple[list[int], float]:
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
