"""``pbi demo``: the main end-to-end run (what ``make demo`` calls)."""

from __future__ import annotations

import argparse
import json


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="run the main end-to-end job and write its outputs")
    p.add_argument("--out", default="runs/demo", help="output folder (default runs/demo)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--scenario", help="scene file (default scenarios/paper_clearance.yaml)")
    p.set_defaults(func=cmd_demo)


def cmd_demo(args) -> int:
    from pbi.demo import run_demo

    summary = run_demo(args.out, seed=args.seed, scenario=args.scenario)
    print(json.dumps(summary, indent=2))
    print(f"outputs in {args.out}/")
    return 0
