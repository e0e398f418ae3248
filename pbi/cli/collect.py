"""``pbi collect``: experiences (s, a, s') from random actions biased toward towers.

Runs :func:`pbi.sim.collect.collect`: episodes on randomised scenes, appended to a JSON Lines
file as they happen; running the same command again resumes an interrupted collection. The
episodes run on a local process pool (``--workers``) or as Ray tasks (``--ray``, ``--ray-address``;
:mod:`pbi.sim.engine`), and the file is the same for either. A progress bar goes to stderr when
it is a terminal (:mod:`pbi.progress`).
"""

from __future__ import annotations

import argparse
import sys

from pbi.cli.flags import add_engine_flags, engine_from_flags, naming_flags
from pbi.errors import InputError
from pbi.progress import progress_bar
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
    p.add_argument("--workers", type=int, default=1,
                   help="episodes at a time: worker processes, or Ray tasks (default 1)")
    add_engine_flags(p)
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
    p.add_argument("--p-grab-covered", type=float, default=d.policy.p_grab_covered,
                   help="probability that a grab aims at an object with another on top "
                        f"(default {d.policy.p_grab_covered})")
    p.add_argument("--p-hard-support", type=float, default=d.policy.p_hard_support,
                   help="probability that a puton aims at a tall, small or narrow support or "
                        f"the held object's own pile (default {d.policy.p_hard_support})")
    p.add_argument("--executor", choices=ExecutorSpec.KINDS, default="sim",
                   help="sim: robot + perception + grab/puton (default); sim-ground-truth: the "
                        "same with states from the simulator's ground truth (debugging only); "
                        "symbolic: successors sampled from --world-rules")
    p.add_argument("--world-rules", metavar="RULES.json",
                   help="the rules the symbolic executor samples from")
    p.add_argument("--quiet", action="store_true", help="no progress bar or closing line on stderr")
    p.set_defaults(func=run)


FLAGS = {"n": "--n", "workers": "--workers", "ray_address": "--ray-address",
         "episode_length": "--episode-length",
         "objects_min..objects_max": "--objects", "tower_bias": "--tower-bias",
         "p_off_policy": "--p-off-policy", "p_grab_covered": "--p-grab-covered",
         "p_hard_support": "--p-hard-support", "kind": "--executor", "rules": "--world-rules"}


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
        engine = engine_from_flags(args)
        spec = ExecutorSpec(args.executor, args.world_rules)
        cfg = CollectConfig(seed=args.seed, episode_length=args.episode_length,
                            objects_min=lo, objects_max=hi,
                            policy=CollectionPolicy(args.tower_bias, args.p_off_policy,
                                                    args.p_grab_covered, args.p_hard_support),
                            executor=spec)
    if spec.kind == "symbolic":
        load_rules(args.world_rules)  # bad files fail here, before any worker starts

    bar = progress_bar(args.n, "collect", quiet=args.quiet, unit="transition")

    def show(p: Progress) -> None:
        if bar.n == 0 and p.done > p.written_now:  # resumed: what the file held already
            bar.n = bar.initial = p.done - p.written_now
        bar.update(p.done - bar.n)

    with bar, naming_flags(FLAGS):
        written = collect(args.n, args.out, cfg, progress=show, engine=engine)
    if not args.quiet:
        print(f"collect: wrote {written} transitions; {args.out} holds {args.n}",
              file=sys.stderr)
    return 0
