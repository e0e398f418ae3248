"""``pbi learn``: learn NID rules from experiences (Pasula, Zettlemoyer and Kaelbling 2007).

Reads a JSON Lines file of experiences, runs the greedy rule-set search of
:mod:`pbi.learning.search` and writes a "pbi-rules/1" file atomically. A progress bar (search
steps, the current action and score) goes to stderr when it is a terminal.
"""

from __future__ import annotations

import argparse
import itertools
import math
import sys
import time

from pbi.errors import InputError
from pbi.learning.search import LearnerConfig, Progress, learn_rules
from pbi.progress import progress_bar
from pbi.symbols.experience import read_experiences
from pbi.symbols.likelihood import mean_log_likelihood
from pbi.symbols.rules import save_rules


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("learn", help="learn NID rules from experiences (JSON Lines)")
    p.add_argument("--experiences", required=True, metavar="FILE.jsonl",
                   help="experiences, one transition a line")
    p.add_argument("--out", required=True, metavar="RULES.json", help="rules to write")
    p.add_argument("--first", type=int, metavar="N",
                   help="learn from the file's first N experiences only (default: all)")
    defaults = LearnerConfig()
    p.add_argument("--alpha", type=float, default=defaults.alpha,
                   help=f"penalty per literal (default {defaults.alpha})")
    p.add_argument("--p-min", type=float, default=defaults.p_min,
                   help=f"likelihood of any successor under noise (default {defaults.p_min:g})")
    p.add_argument("--seed", type=int, default=defaults.seed, help="random seed (default 0)")
    p.add_argument("--min-support", type=int, default=defaults.min_support,
                   help="examples a rule's outcomes must explain "
                        f"(default {defaults.min_support})")
    p.add_argument("--quiet", action="store_true", help="no progress bar or closing line on stderr")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not math.isfinite(args.alpha) or args.alpha < 0:
        raise InputError("--alpha", f"expected a number ≥ 0, got {args.alpha}")
    if not (0 < args.p_min <= 1):
        raise InputError("--p-min", f"expected a probability in (0, 1], got {args.p_min}")
    if args.min_support < 1:
        raise InputError("--min-support", f"expected an integer ≥ 1, got {args.min_support}")
    if args.first is not None and args.first < 1:
        raise InputError("--first", f"expected an integer ≥ 1, got {args.first}")
    exps = list(itertools.islice(read_experiences(args.experiences), args.first))
    if args.first is not None and len(exps) < args.first:
        raise InputError(args.experiences, f"holds {len(exps)} experiences, fewer than "
                                           f"--first {args.first}")
    if not exps:
        raise InputError(args.experiences, "contains no experiences")
    cfg = LearnerConfig(alpha=args.alpha, p_min=args.p_min, seed=args.seed,
                        min_support=args.min_support)
    t0 = time.perf_counter()

    bar = progress_bar(None, "learn", quiet=args.quiet, unit="step")

    def show(p: Progress) -> None:
        bar.set_postfix_str(f"{p.action} {p.operator} score {p.score:.3f} rules {p.n_rules}",
                            refresh=False)
        bar.update(1)

    with bar:
        rules = learn_rules(exps, cfg, progress=show)
    save_rules(rules, args.out)
    if not args.quiet:
        ll = mean_log_likelihood(rules, exps)
        print(f"learn: {len(rules.rules)} rules from {len(exps)} experiences in "
              f"{time.perf_counter() - t0:.1f} s; mean log-likelihood {ll:.4f}; wrote {args.out}",
              file=sys.stderr)
    return 0
