"""The scorer's matching shortcuts give exactly the bindings of plain matching."""

from __future__ import annotations

import random

from hypothesis import given, settings
from hypothesis import strategies as st

from pbi.learning.data import by_action, prepare, vocabulary
from pbi.learning.operators import add_lits, add_refs, drop_lits, specific_skeleton
from pbi.learning.score import ActionScorer, Skeleton
from pbi.learning.synthetic import DOMAINS, sample_experiences
from pbi.symbols.likelihood import covering_bindings

EXAMPLES = prepare(sample_experiences(DOMAINS["blocks"], 120, seed=4))
VOCAB = vocabulary(EXAMPLES)
GROUPS = by_action(EXAMPLES)


def _plain(examples, sk: Skeleton) -> dict[int, set]:
    out = {}
    for i, ex in enumerate(examples):
        bs = covering_bindings(sk.rule(), ex.exp.state, ex.exp.action)
        if bs:
            out[i] = _set(bs)
    return out


def _set(bindings) -> set:  # the order of bindings carries no meaning
    return {tuple(sorted(b.items())) for b in bindings}


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10**6))
def test_bindings_with_supports_and_parents_equal_plain_matching(seed):
    rnd = random.Random(seed)
    key = sorted(GROUPS)[seed % len(GROUPS)]
    examples = GROUPS[key]
    scorer = ActionScorer(examples, 0.5, 1e-10, 1e-3, 0.01)
    sk = specific_skeleton(examples[rnd.randrange(len(examples))], VOCAB)
    for _ in range(rnd.randrange(6)):  # generalise a few times, then specialise
        children = list(drop_lits(sk))
        if not children:
            break
        sk = rnd.choice(children)
    got = scorer.bindings(sk)
    assert {i: _set(b) for i, b in got.items()} == _plain(examples, sk)
    children = list(add_lits(sk, VOCAB)) + list(add_refs(sk, VOCAB))
    for child in rnd.sample(children, min(4, len(children))):
        filtered = scorer.bindings(child, parent=sk)
        assert {i: _set(b) for i, b in filtered.items()} == _plain(examples, child)
