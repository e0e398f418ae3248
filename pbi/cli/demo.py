"""``pbi demo``: the main end-to-end run (what ``make demo`` calls): the agent clears up the
paper's scene."""

from __future__ import annotations

import argparse

from pbi.agent.loop import StepRecord
from pbi.demo import run_demo
from pbi.progress import progress_bar


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="run the main end-to-end job and write its outputs")
    p.add_argument("--out", default="runs/demo", help="output folder (default runs/demo)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--scenario",
                   help="scene file or packaged scenario name (default paper_clearance)")
    p.add_argument("--max-steps", type=int, default=8, help="action budget (default 8)")
    p.set_defaults(func=cmd_demo)


def cmd_demo(args: argparse.Namespace) -> int:
    bar = progress_bar(args.max_steps, "demo", unit="action")

    def step(rec: StepRecord) -> None:
        ok = rec.result.get("success")
        bar.set_postfix_str(f"{rec.decision['action']} "
                            f"{'ok' if ok else rec.result.get('reason')}", refresh=False)
        bar.update(1)

    with bar:
        summary = run_demo(args.out, seed=args.seed, scenario=args.scenario,
                           max_steps=args.max_steps, on_step=step)
    print(f"agent: {summary.outcome} after {summary.steps} actions "
          f"({', '.join(summary.actions) or '-'})")
    outcome = ("the goal holds" if summary.goal_reached
               else "the goal does not hold (see summary.json)")
    print(f"demo finished: {outcome}; outputs in {args.out}/, the run's report in "
          f"{args.out}/report.html")
    return 0
