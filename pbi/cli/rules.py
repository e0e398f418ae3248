"""``pbi rules eval`` and ``pbi rules show``: evaluate and print "pbi-rules/1" files.

``eval`` prints the mean natural-log likelihood per transition, Σ log P(s'|s,a) / N, of the
experiences under the rules (docs/formats.md); with ``--json`` the output ends with one JSON
object. ``show`` prints the rules readably.
"""

from __future__ import annotations

import argparse
import json
import math

from pbi.errors import InputError
from pbi.symbols.experience import read_experiences
from pbi.symbols.likelihood import covering_rule, transition_probability
from pbi.symbols.rules import load_rules


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("rules", help="evaluate or show NID rules")
    rsub = p.add_subparsers(dest="rules_command", metavar="ACTION")
    rsub.required = True
    ev = rsub.add_parser("eval", help="mean log-likelihood per transition of experiences")
    ev.add_argument("--rules", required=True, metavar="RULES.json")
    ev.add_argument("--experiences", required=True, metavar="FILE.jsonl")
    ev.add_argument("--json", action="store_true", help="end the output with a JSON object")
    ev.set_defaults(func=run_eval)
    sh = rsub.add_parser("show", help="print rules readably")
    sh.add_argument("rules", metavar="RULES.json")
    sh.set_defaults(func=run_show)


def run_eval(args: argparse.Namespace) -> int:
    rules = load_rules(args.rules)
    n = n_default = n_impossible = 0
    total = 0.0
    for exp in read_experiences(args.experiences):
        p = transition_probability(rules, exp)
        n += 1
        n_default += covering_rule(rules, exp.state, exp.action) is None
        if p > 0:
            total += math.log(p)
        else:
            n_impossible += 1
    if n == 0:
        raise InputError(args.experiences, "contains no experiences")
    mean = total / n if n_impossible == 0 else -math.inf
    figures = {
        "mean_log_likelihood": mean if n_impossible == 0 else None,
        "n_transitions": n,
        "n_default": n_default,
        "n_impossible": n_impossible,
    }
    print(f"mean log-likelihood per transition: {mean:.6f} over {n} transitions "
          f"({n_default} by the default rule, {n_impossible} impossible)")
    if args.json:
        print(json.dumps(figures))
    return 0


def run_show(args: argparse.Namespace) -> int:
    print(load_rules(args.rules))
    return 0
