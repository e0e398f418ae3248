"""``pbi bench NAME [--json] [--save [FILE]]``: run a benchmark; its output ends with one JSON
object of figures.

Benchmarks live in :mod:`pbi.bench`, one module per name, each exposing
``add_arguments(parser)`` (optional), ``run(args) -> dict`` returning the figures and
``SETTING_FLAGS`` (optional: setting name -> flag, so that an invalid setting is reported with
the flag that set it).

The figures' ``machine`` names the CPU model and cores, and ``yardstick_ms`` the time of a
fixed reference workload just before and just after the benchmark (:mod:`pbi.bench.yardstick`):
how fast the machine was at the time. With ``--save`` the run is also written, atomically, as
one JSON document to ``benchmarks/results/NAME.json`` (or FILE): the figures with what they
were measured on and by (:func:`record`): the machine, the git commit of pbi's source when it
is a checkout, the command line and the date. docs/benchmarks.md quotes these files.
"""

from __future__ import annotations

import argparse
import datetime
import importlib
import json
import os
import platform
import shlex
import subprocess
import sys
from pathlib import Path
from types import ModuleType

from pbi.bench import yardstick
from pbi.cli.flags import add_engine_flags, engine_from_flags, naming_flags
from pbi.files import write_json_atomic

#: where ``--save`` writes ``NAME.json`` (relative to the working directory)
RESULTS_DIR = Path("benchmarks") / "results"

BENCHMARKS: dict[str, str] = {
    "world": "pbi.bench.world",
    "vision": "pbi.bench.vision",
    "control": "pbi.bench.control",
    "aico": "pbi.bench.aico",
    "grasp": "pbi.bench.grasp",
    "learn": "pbi.bench.learn",
    "plan": "pbi.bench.plan",
    "ippc": "pbi.bench.ippc",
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
        bp.add_argument("--save", nargs="?", const=str(RESULTS_DIR / f"{name}.json"),
                        metavar="FILE", help=f"also write the figures with the machine, commit, "
                        f"command and date to FILE (default {RESULTS_DIR / name}.json)")
        if hasattr(mod, "add_arguments"):
            mod.add_arguments(bp)
        if getattr(mod, "USES_ENGINE", False):  # numbered jobs: --ray, --ray-address
            add_engine_flags(bp)
        bp.set_defaults(func=lambda args, mod=mod, name=name: _run(name, mod, args))


def cpu_model() -> str:
    """The CPU model: /proc/cpuinfo's "model name", else lscpu's "Model name", else platform's."""
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError):
        out = ""
    for line in out.splitlines():
        if line.startswith("Model name:"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


def machine() -> dict:
    """The machine a figure was measured on, recorded with every benchmark."""
    return {
        "cpu": cpu_model(),
        "cores": os.cpu_count(),
        "python": platform.python_version(),
        "system": platform.system(),
    }


def git_commit(source: Path | None = None) -> dict | None:
    """The commit of pbi's source (or of the checkout at ``source``) and whether the checkout
    had changes (to tracked files outside :data:`RESULTS_DIR`: an earlier run's saved figures
    change nothing measured), or None when pbi does not run from a git checkout (an installed
    package)."""
    source = Path(__file__).resolve().parents[2] if source is None else source.resolve()

    def git(*args: str) -> str | None:
        try:
            out = subprocess.run(["git", "-C", str(source), *args], capture_output=True,
                                 text=True, timeout=10)
        except (OSError, subprocess.SubprocessError):
            return None
        return out.stdout.strip() if out.returncode == 0 else None

    commit = git("rev-parse", "HEAD")
    if commit is None or git("rev-parse", "--show-toplevel") != str(source):
        return None
    status = git("status", "--porcelain", "--untracked-files=no", "--", ".",
                 f":(exclude){RESULTS_DIR.as_posix()}")
    return {"commit": commit, "dirty": bool(status)}


def record(name: str, figures: dict, argv: list[str]) -> dict:
    """What ``--save`` writes: the figures and the circumstances of their measurement."""
    git = git_commit()
    return {
        "benchmark": name,
        "date": datetime.datetime.now(datetime.UTC).isoformat(timespec="seconds"),
        "command": shlex.join(["pbi", *argv]),
        "commit": git["commit"] if git else None,
        "uncommitted_changes": git["dirty"] if git else None,
        "machine": figures.get("machine", machine()),
        "figures": {k: v for k, v in figures.items() if k != "machine"},
    }


def _run(name: str, mod: ModuleType, args: argparse.Namespace) -> int:
    if getattr(mod, "USES_ENGINE", False):
        with naming_flags({"workers": "--workers"}):
            args.engine = engine_from_flags(args)
    before = yardstick.measure()
    with naming_flags(getattr(mod, "SETTING_FLAGS", {})):
        figures = mod.run(args)
    after = yardstick.measure()
    figures["machine"] = {**figures.get("machine", machine()),
                          "yardstick_ms": {"before": before.ms, "after": after.ms}}
    if not args.json:
        for key, value in figures.items():
            print(f"{key:>28}: {value}")
    print(json.dumps(figures, sort_keys=False))
    sys.stdout.flush()
    if args.save:
        write_json_atomic(args.save, record(name, figures, getattr(args, "argv", sys.argv[1:])))
        print(f"saved {args.save}", file=sys.stderr)
    return 0
