"""Greedy search over NID rule sets (Pasula, Zettlemoyer and Kaelbling 2007, §5.2).

Objective (docs/learning.md): maximise

    S(R) = Σ_e log P(s'_e | s_e, a_e) − α · (number of literals in all rules of R)

with P the likelihood of docs/formats.md. Rules of different actions never compete for an
example, so given the default rule's noise probability q the objective splits into one term per
action name, searched separately (:class:`~pbi.learning.score.ActionScorer`). Each search starts
from the default rule alone (no rules) and repeatedly applies the operators of
:mod:`pbi.learning.operators` to every rule, moving to the best candidate rule set while S
increases. New and generalised rules are tried both added to the set and replacing the rules
whose coverage they overlap (Pasula's ExplainExamples). q is then re-estimated by maximum
a-posteriori on the examples left to the default rule, q = (n_changed + λ) / (n_default + λ)
(λ = ``noise_prior``, at least ``noise_floor``), and the search is continued from its result under
the new q until q settles. The first search assumes q = 0.1 × the fraction of changed examples.

Beyond the paper: ``min_support`` (a change set other than "no change" becomes a candidate
outcome only when that many examples show it, and a rule must explain that many examples by its
outcomes), ``noise_prior`` and ``noise_floor`` (see :mod:`pbi.learning.outcomes`). With
p_min = 1e-10 a single noise event is worth ≈ 23 nats to explain, far more than α per literal;
without ``min_support`` the learner writes a rule for every noise event.

The search is deterministic for a seed: the seed only orders the examples ExplainExamples tries.
"""

from __future__ import annotations

import logging
import random
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass

from pbi.learning.data import Example, Vocabulary, by_action, prepare, vocabulary
from pbi.learning.operators import (
    add_lits,
    add_refs,
    change_ranges,
    drop_lits,
    drop_refs,
    merge_rules,
    specific_skeleton,
    split_on_lits,
)
from pbi.learning.score import ActionScorer, RuleScore, ScoredSet, Skeleton
from pbi.symbols.experience import Experience
from pbi.symbols.rules import Rule, RuleSet

log = logging.getLogger(__name__)
# the first search assumes the default rule explains a tenth of the changes as noise
INITIAL_Q_FACTOR = 0.1


@dataclass(frozen=True)
class LearnerConfig:
    """Settings of the learner; the defaults are those of docs/learning.md."""

    alpha: float = 0.5
    p_min: float = 1e-10
    seed: int = 0
    noise_floor: float = 1e-3
    min_support: int = 3
    noise_prior: float = 1.0
    max_steps: int = 200
    explain_per_step: int = 6
    q_passes: int = 3


@dataclass(frozen=True)
class Progress:
    """One step of the search, reported to the progress callback."""

    action: str
    step: int
    score: float
    n_rules: int
    elapsed_s: float
    operator: str


ProgressCallback = Callable[[Progress], None]


def learn_rules(
    exps: Iterable[Experience],
    config: LearnerConfig | None = None,
    progress: ProgressCallback | None = None,
) -> RuleSet:
    """Learn an NID rule set from experiences."""
    cfg = config or LearnerConfig()
    examples = prepare(exps)
    if not examples:
        return RuleSet((), cfg.noise_floor, cfg.p_min)
    vocab = vocabulary(examples)
    groups = by_action(examples)
    n_changed = sum(e.changed for e in examples)
    q = _clip(INITIAL_Q_FACTOR * n_changed / len(examples), cfg.noise_floor)
    t0 = time.perf_counter()
    searches = {key: _ActionSearch(key, exs, vocab, cfg, q, t0, progress)
                for key, exs in groups.items()}
    results: dict[tuple[str, int], list[RuleScore]] = {}
    for _ in range(max(1, cfg.q_passes)):
        for key, search in searches.items():
            search.scorer.set_q(q)
            results[key] = search.run()
        n_def = n_def_changed = 0
        for key, parts in results.items():
            explained = {i for p in parts for i in p.explained}
            for i, ex in enumerate(groups[key]):
                if i not in explained:
                    n_def += 1
                    n_def_changed += ex.changed
        new_q = _clip((n_def_changed + cfg.noise_prior) / (n_def + cfg.noise_prior),
                      cfg.noise_floor)
        log.info("default rule: %d examples, %d changed, q %.4g -> %.4g", n_def, n_def_changed,
                 q, new_q)
        if abs(new_q - q) <= 1e-3 * max(q, 1e-9):
            q = new_q
            break
        q = new_q
    rules: list[Rule] = []
    for key in groups:
        for part in results[key]:
            fit = part.fit
            rules.append(Rule(part.skeleton.action, part.skeleton.context, fit.outcomes,
                              fit.p_noise))
    return RuleSet(tuple(rules), q, cfg.p_min)


def _clip(q: float, floor: float) -> float:
    return min(max(q, floor), 1.0 - floor)


class _ActionSearch:
    """The greedy search for the rules of one action; it keeps its state between q passes."""

    def __init__(self, key: tuple[str, int], examples: Sequence[Example], vocab: Vocabulary,
                 cfg: LearnerConfig, q: float, t0: float,
                 progress: ProgressCallback | None) -> None:
        self.name = f"{key[0]}/{key[1]}"
        self.examples = examples
        self.vocab = vocab
        self.cfg = cfg
        self.t0 = t0
        self.progress = progress
        self.scorer = ActionScorer(examples, cfg.alpha, cfg.p_min, cfg.noise_floor, q,
                                   cfg.min_support, cfg.noise_prior)
        self.rules: tuple[Skeleton, ...] = ()
        order = list(range(len(examples)))
        random.Random(f"{cfg.seed}:{self.name}").shuffle(order)
        self.order = order
        self._trimmed: dict[int, Skeleton | None] = {}

    def run(self) -> list[RuleScore]:
        sc = self.scorer
        current = sc.scored(self.rules)
        self._report(0, current.total, "start")
        for step in range(1, self.cfg.max_steps + 1):
            best: tuple[float, frozenset[int], tuple[Skeleton, ...], str] | None = None
            for remove, add, op in self._candidates(current):
                s = sc.change(current, remove, add)
                if s > current.total + 1e-9 and (best is None or s > best[0] + 1e-12):
                    best = (s, remove, add, op)
            if best is None:
                break
            _, remove, add, op = best
            self.rules = tuple(r for j, r in enumerate(self.rules) if j not in remove) + add
            current = sc.scored(self.rules)
            self._report(step, current.total, op)
        return current.parts

    def _report(self, step: int, score: float, op: str) -> None:
        p = Progress(self.name, step, score, len(self.rules), time.perf_counter() - self.t0, op)
        log.debug("%s step %d: %s -> score %.3f, %d rules", p.action, step, op, score,
                  p.n_rules)
        if self.progress is not None:
            self.progress(p)

    # -- candidate rule sets --------------------------------------------------------------
    def _candidates(self, current: ScoredSet,
                    ) -> Iterable[tuple[frozenset[int], tuple[Skeleton, ...], str]]:
        """Neighbours of the current rule set as (indices to remove, rules to add, operator)."""
        rules = self.rules
        sc = self.scorer
        none: frozenset[int] = frozenset()
        for new in self._explain(current.parts):
            yield none, (new,), "ExplainExamples"
            yield self._overlapping(current, None, (new,)), (new,), "ExplainExamples"
        for k in range(len(rules)):
            yield frozenset((k,)), (), "DropRules"
        for k in range(len(rules)):
            for j in range(k + 1, len(rules)):
                merged = merge_rules(rules[k], rules[j])
                if merged is not None:
                    yield self._overlapping(current, k, (merged,)) | {j}, (merged,), "MergeRules"
        for k, sk in enumerate(rules):
            only = frozenset((k,))
            for new in drop_lits(sk):
                yield only, (new,), "DropLits"
                yield self._overlapping(current, k, (new,)), (new,), "DropLits"
            for new in drop_refs(sk):
                yield self._overlapping(current, k, (new,)), (new,), "DropRefs"
            for new in change_ranges(sk, self.vocab):
                # the rule without the comparison is a DropLits candidate: filter its bindings
                kept = set(sk.context)
                sc.bindings(new, parent=Skeleton(sk.action, tuple(c for c in new.context
                                                                  if c in kept)))
                yield self._overlapping(current, k, (new,)), (new,), "ChangeRanges"
            for new in add_lits(sk, self.vocab):
                sc.bindings(new, parent=sk)
                yield only, (new,), "AddLits"
            for new in add_refs(sk, self.vocab):
                sc.bindings(new, parent=sk)
                yield only, (new,), "AddRefs"
            for a, b in split_on_lits(sk, self.vocab):
                sc.bindings(a, parent=sk)
                sc.bindings(b, parent=sk)
                yield only, (a, b), "SplitOnLits"

    def _overlapping(self, current: ScoredSet, k: int | None,
                     new: tuple[Skeleton, ...]) -> frozenset[int]:
        """Rule ``k`` and the rules of the set whose coverage overlaps that of ``new``."""
        out = set() if k is None else {k}
        for sk in new:
            for i in self.scorer.cover(sk):
                out.update(current.owners.get(i, ()))
        return frozenset(out)

    def _explain(self, parts: list[RuleScore]) -> list[Skeleton]:
        """Trimmed most-specific rules for a few examples the rule set leaves to the default."""
        explained = {i for p in parts for i in p.explained}
        seen: set = set()
        out: list[Skeleton] = []
        for i in self.order:
            if i in explained:
                continue
            ex = self.examples[i]
            sig = self._signature(ex)
            if sig in seen:
                continue
            seen.add(sig)
            sk = self._trim(i)
            if sk is not None and sk not in out and sk not in self.rules:
                out.append(sk)
            if len(seen) >= self.cfg.explain_per_step:
                break
        return out

    def _signature(self, ex: Example) -> tuple:
        args = {o: f"#{j}" for j, o in enumerate(ex.exp.action.args)}
        return (
            frozenset((a.name, tuple(args.get(o, "?") for o in a.args)) for a in ex.added),
            frozenset((a.name, tuple(args.get(o, "?") for o in a.args)) for a in ex.removed),
        )

    def _trim(self, i: int) -> Skeleton | None:
        key = i
        if key in self._trimmed:
            return self._trimmed[key]
        sc = self.scorer
        sk = specific_skeleton(self.examples[i], self.vocab)
        cover = sc.cover(sk)
        result: Skeleton | None = None
        if i in cover:
            gain = sc.standalone_gain(sk)
            while True:
                best = None
                for new in drop_lits(sk):
                    g = sc.standalone_gain(new)
                    if g > gain + 1e-9 and (best is None or g > best[0] + 1e-12):
                        best = (g, new)
                if best is None:
                    break
                gain, sk = best
            result = sk if gain > 0 else None
        self._trimmed[key] = result
        return result
