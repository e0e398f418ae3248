"""Rule learning: time to learn from 500 and 2000 experiences, held-out gap to the true rules.

For each synthetic domain of :mod:`pbi.learning.synthetic` and each training size N, sample N
training transitions from the true rules (``--repeats`` times, seeds ``seed``, ``seed+1``, …) and
``--test`` held-out transitions (a seed of their own), learn with the default settings, and report
the mean learning time and the mean and worst gap

    gap = mean log P_true(s'|s,a) − mean log P_learned(s'|s,a)   (nats per held-out transition).

A negative gap means the learned rules predict the held-out data better than the true rules do
(they model some regularities of the noise). Goals: 500 experiences in ≤ 10 s, gap ≤ 0.1.
"""

from __future__ import annotations

import argparse
import logging
import statistics
import time

from pbi.learning.search import LearnerConfig, learn_rules
from pbi.learning.synthetic import DOMAINS, sample_experiences
from pbi.progress import tracked
from pbi.symbols.likelihood import mean_log_likelihood

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--sizes", type=int, nargs="+", default=[500, 2000],
                        help="training set sizes (default 500 2000)")
    parser.add_argument("--repeats", type=int, default=3,
                        help="training samples per domain and size (default 3)")
    parser.add_argument("--test", type=int, default=2000, help="held-out transitions")
    parser.add_argument("--domains", nargs="+", default=sorted(DOMAINS), choices=sorted(DOMAINS),
                        help="synthetic domains (default all)")
    parser.add_argument("--alpha", type=float, default=LearnerConfig.alpha,
                        help=f"penalty per literal (default {LearnerConfig.alpha})")


def run(args: argparse.Namespace) -> dict:
    figures: dict = {}
    all_gaps: dict[int, list[float]] = {n: [] for n in args.sizes}
    all_times: dict[int, list[float]] = {n: [] for n in args.sizes}
    for name in args.domains:
        domain = DOMAINS[name]
        test = sample_experiences(domain, args.test, args.seed + 1_000_003)
        true_ll = mean_log_likelihood(domain.rules, test)
        for n in args.sizes:
            gaps, times, sizes = [], [], []
            for r in tracked(range(args.repeats), f"bench learn {name} n={n}", args.json,
                             unit="sample"):
                train = sample_experiences(domain, n, args.seed + r)
                t0 = time.perf_counter()
                rules = learn_rules(train, LearnerConfig(alpha=args.alpha, seed=args.seed))
                times.append(time.perf_counter() - t0)
                gaps.append(true_ll - mean_log_likelihood(rules, test))
                sizes.append(len(rules.rules))
                log.info("%s n=%d sample %d: %.2f s, %d rules, gap %.4f", name, n, r,
                         times[-1], sizes[-1], gaps[-1])
            figures[f"{name}_{n}_time_s_mean"] = round(statistics.fmean(times), 3)
            figures[f"{name}_{n}_gap_nats_mean"] = round(statistics.fmean(gaps), 4)
            figures[f"{name}_{n}_gap_nats_max"] = round(max(gaps), 4)
            figures[f"{name}_{n}_rules_mean"] = round(statistics.fmean(sizes), 1)
            all_gaps[n].extend(gaps)
            all_times[n].extend(times)
        figures[f"{name}_true_rules"] = len(domain.rules.rules)
    for n in args.sizes:
        figures[f"all_{n}_time_s_max"] = round(max(all_times[n]), 3)
        figures[f"all_{n}_gap_nats_mean"] = round(statistics.fmean(all_gaps[n]), 4)
        figures[f"all_{n}_gap_nats_max"] = round(max(all_gaps[n]), 4)
    figures["alpha"] = args.alpha
    figures["repeats"] = args.repeats
    figures["test_transitions"] = args.test
    figures["seed"] = args.seed
    return figures
