"""Entry point of the ``pbi`` command.

Each subcommand lives in a module of this package that defines ``register(subparsers)``; the
module adds its parser and sets ``func`` (a callable taking the parsed arguments and returning an
exit status). Modules are listed in :data:`COMMAND_MODULES`, in the order of ``pbi --help``.

Arguments that take a rule set or a scene (:data:`FILE_ARGUMENTS`) accept a path or the name of
a file shipped with pbi (``--rules blocksworld``, ``--scenario paper_clearance``); :func:`main`
turns them into paths before the command runs (:func:`pbi.data.find_file`).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

from pbi import __version__
from pbi.data import find_file
from pbi.errors import PbiError

COMMAND_MODULES = [
    "pbi.cli.demo",
    "pbi.cli.world",
    "pbi.cli.vision",
    "pbi.cli.perceive",
    "pbi.cli.control",
    "pbi.cli.motion",
    "pbi.cli.grasp",
    "pbi.cli.learn",
    "pbi.cli.rules",
    "pbi.cli.collect",
    "pbi.cli.plan",
    "pbi.cli.simulate",
    "pbi.cli.agent",
    "pbi.cli.report",
    "pbi.cli.bench",
]


#: parsed arguments naming a packaged file or a path: attribute -> (kind in pbi.data.KINDS,
#: option, the name of the argument when it is positional, as in ``pbi rules show RULES.json``)
FILE_ARGUMENTS: dict[str, tuple[str, str, str]] = {
    "scenario": ("scenarios", "--scenario", "SCENARIO"),
    "rules": ("rules", "--rules", "RULES.json"),
    "world_rules": ("rules", "--world-rules", "RULES.json"),
}


def resolve_file_arguments(args: argparse.Namespace, argv: list[str]) -> None:
    """Replace each packaged name among :data:`FILE_ARGUMENTS` by its path (paths stay)."""
    for dest, (kind, option, positional) in FILE_ARGUMENTS.items():
        text = getattr(args, dest, None)
        if isinstance(text, str):
            given = any(a == option or a.startswith(option + "=") for a in argv)
            setattr(args, dest, str(find_file(kind, text, option if given else positional)))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="pbi",
        description="pbi — planning by inference: a robot arm and hand that clears up a table.",
    )
    parser.add_argument("--version", action="version", version=f"pbi {__version__}")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    argv = sys.argv[1:] if argv is None else argv
    args = parser.parse_args(argv)
    args.argv = list(argv)  # the command line as given, for records of a run (pbi bench --save)
    logging.basicConfig(
        level=logging.WARNING - 10 * min(args.verbose, 2),
        format="%(levelname)s %(name)s: %(message)s",
    )
    try:
        resolve_file_arguments(args, argv)
        return int(args.func(args) or 0)
    except PbiError as exc:
        print(f"pbi: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pbi: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
