"""The learner's objective for the rules of one action, with the caches that make search fast.

For a rule set R and training examples E (those of one action name),

    S(R) = Σ_{e ∈ E} log P(s'_e | s_e, a_e) − α · Σ_{r ∈ R} (|context_r| + Σ_o |o|).

An example is explained by rule r when r is the only rule of R that covers it (a unique binding
of r's deictic references); its outcome probabilities are learned from exactly those examples
(:mod:`pbi.learning.outcomes`). Every other example falls to the default rule. Hence

    S(R) = D(E) + Σ_r [ L*_r(E_r) − D(E_r) − α·|r| ],

with E_r the examples r explains, D(·) their log-likelihood under the default rule and L*_r the
maximised outcome likelihood. Bindings are cached per rule skeleton (action and context, the
outcomes being derived) and fits per explained set, so a search step only pays for what it
changes. A specialised skeleton (one literal more, over existing variables) filters its parent's
bindings instead of matching afresh.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

from pbi.learning.data import Example, default_log_likelihood
from pbi.learning.outcomes import FittedOutcomes, induce_outcomes
from pbi.symbols.likelihood import compile_check, extend_bindings, unify_action
from pbi.symbols.literal import Atom, Comparison, Literal
from pbi.symbols.rules import Rule

Binding = Mapping[str, str]
SHORTFALL_PENALTY = 1000.0


@dataclass(frozen=True)
class Skeleton:
    """A rule without outcomes: its action and context (the outcomes are induced)."""

    action: Atom
    context: tuple[Literal | Comparison, ...]

    def __hash__(self) -> int:
        h = self.__dict__.get("_hash")
        if h is None:
            h = hash((self.action, self.context))
            object.__setattr__(self, "_hash", h)
        return h

    def rule(self) -> Rule:
        r = self.__dict__.get("_rule")
        if r is None:
            r = Rule(self.action, self.context, (), 1.0)
            object.__setattr__(self, "_rule", r)
        return r

    def variables(self) -> tuple[str, ...]:
        return self.rule().variables()

    def __str__(self) -> str:
        return f"{self.action} : {', '.join(map(str, self.context)) or 'true'}"


@dataclass(frozen=True)
class RuleScore:
    """A skeleton's explained examples and its fitted outcomes within a rule set."""

    skeleton: Skeleton
    explained: tuple[int, ...]
    fit: FittedOutcomes
    gain: float


@dataclass
class ScoredSet:
    """A rule set with its score, per-rule scores, covers, and which rules cover each example."""

    rules: tuple[Skeleton, ...]
    total: float
    parts: list[RuleScore]
    covers: list[dict[int, dict[str, str]]]
    owners: dict[int, list[int]]


class ActionScorer:
    """Scores rule sets for the examples of one action."""

    def __init__(self, examples: Sequence[Example], alpha: float, p_min: float,
                 noise_floor: float, q: float, min_support: int = 1,
                 noise_prior: float = 0.0) -> None:
        self.examples = list(examples)
        self.alpha = alpha
        self.p_min = p_min
        self.noise_floor = noise_floor
        self.min_support = min_support
        self.noise_prior = noise_prior
        self._bindings: dict[Skeleton, dict[int, tuple[dict[str, str], ...]]] = {}
        self._covers: dict[Skeleton, dict[int, dict[str, str]]] = {}
        self._fits: dict[frozenset, FittedOutcomes] = {}
        self._full: dict[Skeleton, RuleScore] = {}
        self._bases: dict[tuple[Atom, int], dict[str, str] | None | bool] = {}
        self._supports: dict[tuple[Atom, Literal | Comparison], frozenset[int] | None] = {}
        self.set_q(q)

    def set_q(self, q: float) -> None:
        """Set the default rule's noise probability q (fits stay cached)."""
        self.q = q
        self._full = {}
        self.default_ll = [default_log_likelihood(e.changed, q, self.p_min)
                           for e in self.examples]
        self.default_total = sum(self.default_ll)

    # -- coverage -------------------------------------------------------------------------
    def bindings(self, sk: Skeleton, parent: Skeleton | None = None,
                 ) -> dict[int, tuple[dict[str, str], ...]]:
        """All bindings of ``sk`` per example position (only examples with at least one).

        When ``parent`` is given and its context is part of ``sk``'s, the bindings of ``sk`` are
        those of ``parent`` that satisfy the extra literals, extended over at most one new
        variable; otherwise every example is matched afresh."""
        got = self._bindings.get(sk)
        if got is not None:
            return got
        new_vars: tuple[str, ...] = ()
        usable = parent is not None and parent.action == sk.action and \
            set(parent.context) <= set(sk.context)
        if parent is not None and usable:
            new_vars = tuple(v for v in sk.variables() if v not in set(parent.variables()))
            usable = len(new_vars) <= 1
        if parent is not None and usable:
            out = self._bindings_from(sk, parent, new_vars)
        else:
            out = self._bindings_afresh(sk)
        self._bindings[sk] = out
        return out

    def _bindings_from(self, sk: Skeleton, parent: Skeleton, new_vars: tuple[str, ...]
                       ) -> dict[int, tuple[dict[str, str], ...]]:
        """:meth:`bindings` of ``sk`` from those of ``parent``: the ones that satisfy the extra
        literals, extended over ``new_vars`` (at most one)."""
        out: dict[int, tuple[dict[str, str], ...]] = {}
        pctx = set(parent.context)
        extra = [compile_check(lit) for lit in sk.context if lit not in pctx]
        for i, bs in self.bindings(parent).items():
            state = self.examples[i].exp.state
            keep: list[dict[str, str]] = []
            for b in bs:
                if new_vars:
                    used = set(b.values())
                    for obj in state.objects:
                        if obj in used:
                            continue
                        nb = dict(b)
                        nb[new_vars[0]] = obj
                        if all(c(state, nb) for c in extra):
                            keep.append(nb)
                elif all(c(state, b) for c in extra):
                    keep.append(b)
            if keep:
                out[i] = tuple(keep)
        return out

    def _bindings_afresh(self, sk: Skeleton) -> dict[int, tuple[dict[str, str], ...]]:
        """:meth:`bindings` of ``sk`` matched in every example its context can hold in."""
        out: dict[int, tuple[dict[str, str], ...]] = {}
        rule = sk.rule()
        candidates: frozenset[int] | None = None
        for lit in sk.context:
            sup = self.support(sk.action, lit)
            if sup is not None:
                candidates = sup if candidates is None else candidates & sup
        for i in range(len(self.examples)) if candidates is None else sorted(candidates):
            base = self._base(sk.action, i)
            if base is None:
                continue
            found = extend_bindings(rule, self.examples[i].exp.state, base)
            if found:
                out[i] = tuple(found)
        return out

    def _base(self, action: Atom, i: int) -> dict[str, str] | None:
        base = self._bases.get((action, i), False)
        if base is False:
            base = unify_action(action, self.examples[i].exp.action)
            self._bases[(action, i)] = base
        return base  # type: ignore[return-value]  # False marks a missing entry only

    def support(self, action: Atom, lit: Literal | Comparison) -> frozenset[int] | None:
        """The examples on which ``lit`` can hold in some binding of a rule with this action: a
        necessary condition for a rule with ``lit`` in its context to have a binding there, so
        that matching may skip the other examples. Known for a literal over the action's
        variables (it holds under the action's binding) and for a positive literal or a
        comparison with one further variable (some object other than the action's arguments
        makes it hold); None (no filter) otherwise."""
        key = (action, lit)
        if key in self._supports:
            return self._supports[key]
        args = set(action.variables())
        free = [v for v in lit.variables() if v not in args]
        got: frozenset[int] | None = None
        if len(free) <= 1 and (not free or isinstance(lit, Comparison) or lit.positive):
            check = compile_check(lit)
            keep = []
            for i, ex in enumerate(self.examples):
                base = self._base(action, i)
                if base is None:
                    continue
                state = ex.exp.state
                if not free:
                    if check(state, base):
                        keep.append(i)
                    continue
                used = set(base.values())
                b = dict(base)
                for obj in state.objects:
                    if obj not in used:
                        b[free[0]] = obj
                        if check(state, b):
                            keep.append(i)
                            break
            got = frozenset(keep)
        self._supports[key] = got
        return got

    def cover(self, sk: Skeleton, parent: Skeleton | None = None) -> dict[int, dict[str, str]]:
        """The examples ``sk`` covers (exactly one binding), with that binding."""
        got = self._covers.get(sk)
        if got is None:
            got = {i: bs[0] for i, bs in self.bindings(sk, parent).items() if len(bs) == 1}
            self._covers[sk] = got
        return got

    # -- fits and scores ------------------------------------------------------------------
    def fit(self, items: Sequence[tuple[int, Binding]]) -> FittedOutcomes:
        key = frozenset((i, tuple(sorted(b.items()))) for i, b in items)
        got = self._fits.get(key)
        if got is None:
            got = induce_outcomes([(self.examples[i], b) for i, b in sorted(
                items, key=lambda t: t[0])], self.alpha, self.p_min, self.noise_floor,
                self.min_support, self.noise_prior)
            self._fits[key] = got
        return got

    def rule_score(self, sk: Skeleton, explained: Mapping[int, Binding]) -> RuleScore:
        fit = self.fit(list(explained.items()))
        # a rule must explain at least min_support examples by its outcomes (not only by noise);
        # the shortfall is penalised steeply but finitely, so that trimming can climb out of it
        shortfall = max(0, self.min_support - fit.n_explained)
        gain = (fit.log_likelihood - sum(self.default_ll[i] for i in explained)
                - self.alpha * (len(sk.context) + fit.n_literals)
                - SHORTFALL_PENALTY * shortfall)
        return RuleScore(sk, tuple(sorted(explained)), fit, gain)

    def _score_rule(self, sk: Skeleton, cover: Mapping[int, Binding],
                    count: Callable[[int], int]) -> RuleScore:
        rs = self._full.get(sk)
        if rs is not None and all(count(i) == 1 for i in rs.explained):
            return rs
        explained = {i: b for i, b in cover.items() if count(i) == 1}
        rs = self.rule_score(sk, explained)
        if len(explained) == len(cover):
            self._full[sk] = rs
        return rs

    def scored(self, rules: Sequence[Skeleton]) -> ScoredSet:
        """S(R) with what :meth:`change` needs to score neighbours of R incrementally."""
        covers = [self.cover(sk) for sk in rules]
        owners: dict[int, list[int]] = {}
        for j, c in enumerate(covers):
            for i in c:
                owners.setdefault(i, []).append(j)
        total = self.default_total
        parts = []
        for sk, c in zip(rules, covers, strict=True):
            rs = self._score_rule(sk, c, lambda i: len(owners[i]))
            parts.append(rs)
            total += rs.gain
        return ScoredSet(tuple(rules), total, parts, covers, owners)

    def score(self, rules: Sequence[Skeleton]) -> tuple[float, list[RuleScore]]:
        """S(R) and the per-rule scores."""
        sc = self.scored(rules)
        return sc.total, sc.parts

    def change(self, base: ScoredSet, remove: frozenset[int], add: Sequence[Skeleton]) -> float:
        """S of ``base`` without the rules at indices ``remove`` and with ``add``, computed
        from what changes: only rules sharing covered examples with the removed or added ones
        are re-scored."""
        new_covers = [self.cover(sk) for sk in add]
        delta: dict[int, int] = {}
        for k in remove:
            for i in base.covers[k]:
                delta[i] = delta.get(i, 0) - 1
        for c in new_covers:
            for i in c:
                delta[i] = delta.get(i, 0) + 1
        owners = base.owners
        affected: set[int] = set()
        for i in delta:
            for j in owners.get(i, ()):
                if j not in remove:
                    affected.add(j)

        def count(i: int) -> int:
            return len(owners.get(i, ())) + delta.get(i, 0)

        total = base.total
        for k in remove:
            total -= base.parts[k].gain
        for j in sorted(affected):
            total -= base.parts[j].gain
            total += self._score_rule(base.rules[j], base.covers[j], count).gain
        for sk, c in zip(add, new_covers, strict=True):
            total += self._score_rule(sk, c, count).gain
        return total

    def standalone_gain(self, sk: Skeleton, parent: Skeleton | None = None) -> float:
        """The gain of ``sk`` explaining everything it covers."""
        rs = self._full.get(sk)
        if rs is None:
            rs = self.rule_score(sk, self.cover(sk, parent))
            self._full[sk] = rs
        return rs.gain
