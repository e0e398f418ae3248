"""``pbi plan``: the next action for a relational state, as a one-shot answer or as a service.

- ``pbi plan --rules R --goal G --serve [--planner P] [--seed N]``: JSON Lines on stdin/stdout
  (formats.md, "Planner service"): one request ``{"state": STATE}`` (with an optional
  ``"exclude": [ACTION, ...]``, actions the plan must not contain) a line, one answer a
  line, flushed; a malformed request is answered with ``{"error": "..."}`` and the service keeps
  serving; end of input ends it with status 0.
- ``pbi plan --rules R --goal G --state S``: one answer for the state in file S.
- ``pbi plan --ppddl FILE [FILE]``: one answer for the initial state of a PPDDL problem (a
  domain file and a problem file, or one file holding both).
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
from typing import TextIO

from pbi.cli.flags import naming_flags
from pbi.errors import InputError, PbiError
from pbi.reasoning.decision import OBJECTIVES, Planner, PlannerSettings
from pbi.reasoning.goals import Goal, load_goal
from pbi.reasoning.ppddl import load_ppddl, ppddl_goal
from pbi.reasoning.registry import (
    DEFAULT_PLANNER,
    SEARCH_TIME_LIMIT_S,
    default_settings,
    make_planner,
    plan_state,
    planner_names,
)
from pbi.symbols.literal import parse_atom
from pbi.symbols.rules import RuleSet, load_rules
from pbi.symbols.state import State, load_state

log = logging.getLogger(__name__)

# the flag of each planner setting, for error messages
SETTING_FLAGS = {"horizon": "--horizon", "samples": "--samples", "gamma": "--gamma",
                 "time_limit_s": "--time-limit", "objective": "--objective"}


def add_planner_arguments(p: argparse.ArgumentParser) -> None:
    """The planner options shared by ``pbi plan`` and ``pbi simulate``."""
    p.add_argument("--planner", choices=planner_names(), default=DEFAULT_PLANNER,
                   help=f"planner (default {DEFAULT_PLANNER})")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--horizon", type=int, default=None,
                   help="planning horizon (default 5; 10 with --ppddl)")
    p.add_argument("--samples", type=int, default=500,
                   help="PRADA: sampled action sequences; UCT: iterations without a time limit "
                        "(default 500)")
    p.add_argument("--gamma", type=float, default=0.95, help="discount (default 0.95)")
    p.add_argument("--objective", choices=OBJECTIVES, default=None,
                   help="discounted reward sum (default) or the goal reward at the horizon "
                        "(final; the default with --ppddl)")
    p.add_argument("--time-limit", type=float, default=None, metavar="S",
                   help=f"seconds per decision (UCT, SST and LRTDP default "
                        f"{SEARCH_TIME_LIMIT_S}; PRADA stops sampling early when given)")


def settings_from_args(args: argparse.Namespace) -> PlannerSettings:
    """The planner settings the flags ask for; an invalid setting is reported with its flag."""
    ppddl = bool(getattr(args, "ppddl", None))
    horizon = args.horizon if args.horizon is not None else 10 if ppddl else 5
    objective = args.objective or ("final" if ppddl else "discounted")
    changes: dict = {"horizon": horizon, "samples": args.samples, "gamma": args.gamma,
                     "objective": objective}
    if args.time_limit is not None:
        changes["time_limit_s"] = args.time_limit
    with naming_flags(SETTING_FLAGS):
        return default_settings(args.planner, **changes)


def ppddl_files(files: list[str]) -> list[str]:
    """The one or two files of ``--ppddl``."""
    if len(files) > 2:
        raise InputError("--ppddl", f"expected DOMAIN PROBLEM or one file holding both, got "
                         f"{len(files)} files")
    return files


def planner_from_args(args: argparse.Namespace, seed: int | None = None) -> Planner:
    """The planner the flags ask for, seeded with ``--seed`` (or ``seed``)."""
    return make_planner(args.planner, settings_from_args(args),
                        seed=args.seed if seed is None else seed)


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``pbi plan``."""
    p = sub.add_parser("plan", help="plan the next action (one-shot or as a JSON-lines service)")
    p.add_argument("--rules", help="rules file (pbi-rules/1)")
    p.add_argument("--goal", help="goal file")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument("--serve", action="store_true",
                      help="answer JSON-lines requests on stdin until end of input")
    mode.add_argument("--state", help="state file: print one answer for it")
    mode.add_argument("--ppddl", nargs="+", metavar="FILE",
                      help="plan for the initial state of a PPDDL problem: DOMAIN PROBLEM, or "
                           "one file holding both")
    add_planner_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``pbi plan``: one answer, or the service until end of input."""
    planner = planner_from_args(args)
    if args.ppddl:
        problem = load_ppddl(*ppddl_files(args.ppddl))
        decision = planner.decide(problem.model, ppddl_goal(problem), problem.initial)
        print(json.dumps(decision.to_json()))
        return 0
    if not args.rules or not args.goal:
        raise InputError("pbi plan", "expected --rules and --goal (or --ppddl FILE [FILE])")
    if not args.serve and not args.state:
        raise InputError("pbi plan", "expected --serve, --state FILE or --ppddl FILE [FILE]")
    rules = load_rules(args.rules)
    goal = load_goal(args.goal)
    if args.state:
        decision = plan_state(planner, rules, goal, load_state(args.state))
        print(json.dumps(decision.to_json()))
        return 0
    serve(planner, rules, goal, sys.stdin, sys.stdout)
    return 0


def answer(planner: Planner, rules: RuleSet, goal: Goal, line: str, number: int) -> dict:
    """The answer object for one request line (an ``error`` object when it is malformed)."""
    where = f"request {number}"
    try:
        try:
            obj = json.loads(line)
        except json.JSONDecodeError as exc:
            raise InputError(where, f"not valid JSON ({exc.msg}); expected "
                             '{"state": STATE}') from None
        if not isinstance(obj, dict) or "state" not in obj:
            raise InputError(where, 'expected an object {"state": STATE}')
        state = State.from_json(obj["state"], f"{where}: state")
        exclude = excluded_actions(obj.get("exclude", []), state, f"{where}: exclude")
        return plan_state(planner, rules, goal, state, exclude).to_json()
    except PbiError as exc:
        return {"error": str(exc)}
    except Exception as exc:  # keep serving; the traceback goes to the log
        log.exception("%s: planning failed", where)
        return {"error": f"{where}: planning failed: {type(exc).__name__}: {exc}"}


def excluded_actions(value: object, state: State, where: str) -> list[str]:
    """A request's optional ``exclude``: ground actions on the state's objects the plan must
    not contain (formats.md, "The planner service")."""
    if not isinstance(value, list):
        raise InputError(where, f'expected a list of ground actions such as ["grab(a)"], got '
                                f"{value!r}")
    known = set(state.objects)
    out = []
    for i, text in enumerate(value):
        atom = parse_atom(text, f"{where}[{i}]")
        if not atom.is_ground() or not set(atom.args) <= known:
            raise InputError(f"{where}[{i}]", f"expected a ground action on the state's "
                                              f"objects, got {text!r}")
        out.append(str(atom))
    return out


def serve(planner: Planner, rules: RuleSet, goal: Goal, stdin: TextIO, stdout: TextIO) -> None:
    """Answer each line of ``stdin`` with one line on ``stdout`` until end of input."""
    for number, line in enumerate(stdin, start=1):
        out = answer(planner, rules, goal, line, number)
        stdout.write(json.dumps(out) + "\n")
        stdout.flush()
