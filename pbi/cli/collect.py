"""``pbi collect``: experiences (s, a, s') from random actions biased toward towers.

Runs :func:`pbi.sim.collect.collect`: episodes on randomised scenes, appended to a JSON Lines
file as they happen; running the same command again resumes an interrupted collection. Progress
goes to stderr.
"""

from __future__ import annotations

import argparse
import sys

from pbi.cli.flags import naming_flags
from pbi.errors import InputError
from pbi.sim.collect import (
    CollectConfig,
    CollectionPolicy,
    ExecutorSpec,
    Progress,
    collect,
)
from pbi.symbols.rules import load_rules


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("collect", help="collect experiences from random actions (resumable)")
    p.add_argument("--n", type=int, required=True, help="transitions the file should hold")
    p.add_argument("--out", required=True, metavar="EXP.jsonl", help="experiences file; "
                   "an existing one collected with the same settings is resumed")
    p.add_argument("--workers", type=int, default=1, help="worker processes (default 1)")
    p.add_argument("--seed", type=int, default=0, help="collection seed (default 0)")
    d = CollectConfig()
    p.add_argument("--episode-length", type=int, default=d.episode_length,
                   help=f"actions per scene (default {d.episode_length})")
    p.add_argument("--objects", default=f"{d.objects_min}-{d.objects_max}", metavar="MIN-MAX",
                   help=f"objects per scene (default {d.objects_min}-{d.objects_max})")
    p.add_argument("--tower-bias", type=float, default=d.policy.tower_bias,
                   help="β: puton(z) has weight 1 + β·height(z) "
                        f"(default {d.policy.tower_bias})")
    p.add_argument("--p-off-policy", type=float, default=d.policy.p_off_policy,
                   help="probability of grab while holding / puton with an empty hand "
                        f"(default {d.policy.p_off_policy})")
    p.add_argument("--executor", choices=ExecutorSpec.KINDS, default="sim",
                   help="sim: robot + perception + grab/puton (default); sim-ground-truth: the "
                        "same with states from the simulator's ground truth (debugging only); "
                        "symbolic: successors sampled from --world-rules")
    p.add_argument("--world-rules", metavar="RULES.json",
                   help="the rules the symbolic executor samples from")
    p.add_argument("--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=run)


FLAGS = {"n": "--n", "workers": "--workers", "episode_length": "--episode-length",
         "objects_min..objects_max": "--objects", "tower_bias": "--tower-bias",
         "p_off_policy": "--p-off-policy", "kind": "--executor", "rules": "--world-rules"}


def _parse_range(text: str) -> tuple[int, int]:
    parts = text.split("-")
    try:
        if len(parts) == 1:
            lo = hi = int(parts[0])
        elif len(parts) == 2:
            lo, hi = int(parts[0]), int(parts[1])
        else:
            raise ValueError
    except ValueError:
        raise InputError("--objects", f"expected N or MIN-MAX (e.g. 3-6), got {text!r}") from None
    return lo, hi


def run(args: argparse.Namespace) -> int:
    lo, hi = _parse_range(args.objects)
    with naming_flags(FLAGS):
        spec = ExecutorSpec(args.executor, args.world_rules)
        cfg = CollectConfig(seed=args.seed, episode_length=args.episode_length,
                            objects_min=lo, objects_max=hi,
                            policy=CollectionPolicy(args.tower_bias, args.p_off_policy),
                            executor=spec)
    if spec.kind == "symbolic":
        load_rules(args.world_rules)  # bad files fail here, before any worker starts

    def show(p: Progress) -> None:
        if not args.quiet:
            rate = p.written_now / p.elapsed_s if p.elapsed_s > 0 else 0.0
            eta = (p.total - p.done) / rate if rate > 0 else float("nan")
            print(f"collect: {p.done:>5}/{p.total} transitions  {p.elapsed_s:8.1f} s  "
                  f"eta {eta:8.0f} s", file=sys.stderr, flush=True)

    with naming_flags(FLAGS):
        written = collect(args.n, args.out, cfg, workers=args.workers, progress=show)
    if not args.quiet:
        print(f"collect: wrote {written} transitions; {args.out} holds {args.n}",
              file=sys.stderr)
    return 0
