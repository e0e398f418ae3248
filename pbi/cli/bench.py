"""``pbi bench NAME [--json]``: run a benchmark; its output ends with one JSON object.

Benchmarks live in :mod:`pbi.bench`, one module per name, each exposing
``add_arguments(parser)`` (optional) and ``run(args) -> dict`` returning the figures.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import platform
import sys

BENCHMARKS: dict[str, str] = {
    "world": "pbi.bench.world",
    "vision": "pbi.bench.vision",
    "control": "pbi.bench.control",
    "aico": "pbi.bench.aico",
    "grasp": "pbi.bench.grasp",
    "learn": "pbi.bench.learn",
    "plan": "pbi.bench.plan",
    "agent": "pbi.bench.agent",
}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="run a benchmark and print its figures")
    bsub = p.add_subparsers(dest="bench", metavar="NAME")
    bsub.required = True
    for name, module in BENCHMARKS.items():
        mod = importlib.import_module(module)
        bp = bsub.add_parser(name, help=(mod.__doc__ or "").strip().splitlines()[0])
        bp.add_argument("--json", action="store_true", help="print only the JSON figures")
        bp.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
        if hasattr(mod, "add_arguments"):
            mod.add_arguments(bp)
        bp.set_defaults(func=lambda args, mod=mod: _run(mod, args))


def machine() -> dict:
    """The machine a figure was measured on, recorded with every benchmark."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "system": platform.system(),
    }


def _run(mod, args) -> int:
    figures = mod.run(args)
    figures.setdefault("machine", machine())
    if not args.json:
        for key, value in figures.items():
            print(f"{key:>28}: {value}")
    print(json.dumps(figures, sort_keys=False))
    sys.stdout.flush()
    return 0
