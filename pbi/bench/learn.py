"""Rule learning: time to learn from 500 and 2000 experiences, held-out gap to the true rules.

For each synthetic domain of :mod:`pbi.learning.synthetic`, sample N training transitions (seed
``--seed``) and ``--test`` held-out transitions (another seed) from the true rules, learn with the
default settings, and report the learning time and the gap

    gap = mean log P_true(s'|s,a) − mean log P_learned(s'|s,a)   (nats per held-out transition).

Goals: 500 experiences in ≤ 10 s, gap ≤ 0.1.
"""

from __future__ import annotations

import argparse
import logging
import time

from pbi.learning.search import LearnerConfig, learn_rules
from pbi.learning.synthetic import DOMAINS, sample_experiences
from pbi.symbols.likelihood import mean_log_likelihood

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sizes", type=int, nargs="+", default=[500, 2000],
                        help="training set sizes (default 500 2000)")
    parser.add_argument("--test", type=int, default=2000, help="held-out transitions")
    parser.add_argument("--domains", nargs="+", default=sorted(DOMAINS), choices=sorted(DOMAINS),
                        help="synthetic domains (default all)")


def run(args: argparse.Namespace) -> dict:
    figures: dict = {}
    worst_gap: dict[int, float] = {}
    worst_time: dict[int, float] = {}
    for name in args.domains:
        domain = DOMAINS[name]
        test = sample_experiences(domain, args.test, args.seed + 1_000_003)
        true_ll = mean_log_likelihood(domain.rules, test)
        for n in args.sizes:
            train = sample_experiences(domain, n, args.seed)
            t0 = time.perf_counter()
            rules = learn_rules(train, LearnerConfig(seed=args.seed))
            dt = time.perf_counter() - t0
            gap = true_ll - mean_log_likelihood(rules, test)
            log.info("%s n=%d: %.2f s, %d rules, gap %.4f", name, n, dt, len(rules.rules), gap)
            figures[f"{name}_{n}_time_s"] = round(dt, 3)
            figures[f"{name}_{n}_gap_nats"] = round(gap, 4)
            figures[f"{name}_{n}_rules"] = len(rules.rules)
            worst_gap[n] = max(worst_gap.get(n, float("-inf")), gap)
            worst_time[n] = max(worst_time.get(n, 0.0), dt)
        figures[f"{name}_true_rules"] = len(domain.rules.rules)
    for n in args.sizes:
        figures[f"max_time_{n}_s"] = round(worst_time[n], 3)
        figures[f"max_gap_{n}_nats"] = round(worst_gap[n], 4)
    figures["test_transitions"] = args.test
    figures["seed"] = args.seed
    return figures
