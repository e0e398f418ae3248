"""The learner recovers rule sets that data were sampled from (held-out likelihood gap)."""

from __future__ import annotations

import json

import pytest

from pbi.learning.search import LearnerConfig, learn_rules
from pbi.learning.synthetic import DOMAINS, sample_experiences
from pbi.symbols.experience import Experience
from pbi.symbols.likelihood import mean_log_likelihood
from pbi.symbols.literal import Atom
from pbi.symbols.rules import RuleSet
from pbi.symbols.state import State

# (domain, training transitions, allowed held-out gap in nats per transition)
CASES = [("blocks", 500, 0.1), ("switches", 400, 0.15), ("rooms", 1000, 0.15)]


@pytest.mark.parametrize("name, n, max_gap", CASES)
def test_held_out_likelihood_close_to_the_true_rules(name, n, max_gap):
    domain = DOMAINS[name]
    train = sample_experiences(domain, n, seed=1)
    test = sample_experiences(domain, 1000, seed=2)
    learned = learn_rules(train, LearnerConfig(seed=0))
    gap = mean_log_likelihood(domain.rules, test) - mean_log_likelihood(learned, test)
    assert gap <= max_gap, f"{name}: gap {gap:.4f}\n{learned}"
    # the output is a valid pbi-rules/1 rule set
    assert RuleSet.from_json(json.loads(json.dumps(learned.to_json()))) == learned


def test_without_rules_only_the_default_is_learned():
    # nothing ever changes: the default rule explains everything and no rule pays its literals;
    # its noise is the MAP estimate with one prior noise count, (0 + 1) / (20 + 1)
    s = State(("a", "b"), frozenset({Atom("block", ("a",)), Atom("on", ("a", "b"))}))
    exps = [Experience(s, Atom("poke", ("a",)), s)] * 20
    rules = learn_rules(exps)
    assert rules.rules == () and rules.default_p_noise == pytest.approx(1 / 21)
    rules = learn_rules(exps, LearnerConfig(noise_prior=0.0))
    assert rules.default_p_noise == pytest.approx(1e-3)  # the floor


def test_learning_is_deterministic_for_a_seed():
    train = sample_experiences(DOMAINS["switches"], 200, seed=4)
    a = learn_rules(train, LearnerConfig(seed=3))
    b = learn_rules(train, LearnerConfig(seed=3))
    assert a == b


def _rename(exp: Experience, names: dict[str, str]) -> Experience:
    def state(s: State) -> State:
        return State(s.objects, frozenset(Atom(names.get(a.name, a.name), a.args) for a in s.facts),
                     {Atom(names.get(t.name, t.name), t.args): v for t, v in s.values.items()})

    return Experience(state(exp.state), Atom(names.get(exp.action.name, exp.action.name),
                                             exp.action.args), state(exp.next))


def test_learner_knows_no_domain_names():
    # renaming every symbol of the domain (none is derived) changes nothing but the names
    names = {"switch": "zq", "lamp": "kk", "wired": "rel", "lit": "glow", "dusty": "m",
             "power": "fx", "weight": "fy", "flip": "act1", "dust": "act2"}
    train = sample_experiences(DOMAINS["switches"], 300, seed=5)
    renamed = [_rename(e, names) for e in train]
    a = learn_rules(train)
    b = learn_rules(renamed)
    assert len(a.rules) == len(b.rules)
    assert mean_log_likelihood(a, train) == pytest.approx(mean_log_likelihood(b, renamed),
                                                           abs=1e-9)


def test_same_rules_in_another_process_with_other_string_hashes(tmp_path):
    # set iteration order changes with PYTHONHASHSEED; learning must not depend on it
    import os
    import subprocess
    import sys

    code = ("import sys; from pbi.learning.synthetic import DOMAINS, sample_experiences; "
            "from pbi.learning.search import learn_rules; from pbi.symbols.rules import "
            "dumps_rules; sys.stdout.write(dumps_rules(learn_rules(sample_experiences("
            "DOMAINS['rooms'], 150, seed=3))))")
    outs = []
    for h in ("1", "2"):
        env = dict(os.environ, PYTHONHASHSEED=h)
        env["PYTHONPATH"] = os.pathsep.join(sys.path)
        res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, check=True)
        outs.append(res.stdout)
    assert outs[0] == outs[1] and '"format": "pbi-rules/1"' in outs[0]
