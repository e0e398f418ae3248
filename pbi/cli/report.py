"""``pbi report RUN_DIR``: (re)build a run folder's ``report.html`` from its logs alone
(:mod:`pbi.report.page`)."""

from __future__ import annotations

import argparse
import json
import time

from pbi.report.page import build_report


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="build report.html of a run folder (pbi agent, make demo)")
    p.add_argument("run_dir", metavar="RUN_DIR", help="the run folder (holds steps.jsonl)")
    p.add_argument("--json", action="store_true",
                   help="print one JSON object (the page, its build time)")
    p.set_defaults(func=cmd_report)


def cmd_report(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    path = build_report(args.run_dir)
    seconds = time.perf_counter() - t0
    if args.json:
        print(json.dumps({"report": str(path), "report_s": round(seconds, 3)}))
    else:
        print(f"wrote {path} in {seconds:.1f} s (open it in a browser: file://{path.resolve()})")
    return 0
