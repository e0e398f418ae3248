"""``pbi simulate``: closed-loop episodes of a planner in the symbolic simulator.

- ``pbi simulate --rules R --goal G --state S --planner P --episodes N --seed K [--json]``:
  the world samples its transitions from rule set R (noise model: the pile topples, see
  :mod:`pbi.reasoning.simulator`).
- ``pbi simulate --ppddl FILE [FILE] --planner P --episodes N --seed K [--json]
  [--optimal]``: the world is the grounded PPDDL problem; ``--optimal`` adds the value-iteration
  optimum ``optimal_success`` (the optimal probability of reaching the goal within
  ``--max-steps`` actions).

The output ends with one JSON object holding at least ``episodes``, ``success_rate``,
``steps_mean`` and ``decision_s_median``; with ``--json`` it is the only output. A progress bar
over the episodes goes to stderr when it is a terminal (not with ``--json``).
"""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np
from tqdm import tqdm

from pbi.cli.plan import add_planner_arguments, planner_from_args, ppddl_files
from pbi.errors import InputError
from pbi.progress import progress_bar
from pbi.reasoning.goals import Goal, GroundGoal, load_goal
from pbi.reasoning.ppddl import load_ppddl, ppddl_goal
from pbi.reasoning.simulator import EpisodeResult, run_episode, run_ppddl_episode, summarise
from pbi.reasoning.value_iteration import optimal_goal_probability
from pbi.symbols.rules import load_rules
from pbi.symbols.state import load_state


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``pbi simulate``."""
    p = sub.add_parser("simulate", help="run planner episodes in the symbolic simulator")
    p.add_argument("--rules", help="rules file (pbi-rules/1): the world's dynamics")
    p.add_argument("--goal", help="goal file")
    p.add_argument("--state", help="initial state file")
    p.add_argument("--ppddl", nargs="+", metavar="FILE",
                   help="simulate a PPDDL problem instead: DOMAIN PROBLEM, or one file holding "
                        "both")
    p.add_argument("--episodes", type=int, default=10, help="episodes (default 10)")
    p.add_argument("--max-steps", type=int, default=None,
                   help="actions per episode (default 50; 40 for PPDDL)")
    p.add_argument("--optimal", action="store_true",
                   help="PPDDL: add the value-iteration optimum optimal_success")
    p.add_argument("--json", action="store_true", help="print only the JSON figures")
    add_planner_arguments(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``pbi simulate``: the episodes and their figures."""
    if args.episodes < 1:
        raise InputError("--episodes", f"expected a positive integer, got {args.episodes}")
    world_seed, planner_seed = np.random.SeedSequence(args.seed).spawn(2)
    rng = np.random.default_rng(world_seed)
    planner = planner_from_args(args, seed=int(planner_seed.generate_state(1)[0]))
    results = []
    extra: dict = {}
    bar = progress_bar(args.episodes, "simulate", quiet=args.json, unit="episode")
    goal: GroundGoal | Goal  # a PPDDL problem's ground goal, else a rule set's goal
    if args.ppddl:
        max_steps = args.max_steps or 40
        problem = load_ppddl(*ppddl_files(args.ppddl))
        goal = ppddl_goal(problem)
        for k in range(args.episodes):
            r = run_ppddl_episode(planner, problem, goal, rng, max_steps)
            results.append(r)
            _progress(args, bar, k, r)
        extra["problem"] = problem.name
        if problem.goal_reward is not None or problem.metric is not None:
            extra["reward_mean"] = sum(r.reward for r in results) / len(results)
        if args.optimal:
            vi = optimal_goal_probability(problem.model, goal, problem.initial,
                                          horizon=max_steps)
            extra["optimal_success"] = vi.value
            extra["optimal_states"] = vi.states
    else:
        if args.optimal:
            raise InputError("--optimal", "the value-iteration optimum needs --ppddl")
        if not (args.rules and args.goal and args.state):
            raise InputError("pbi simulate", "expected --rules, --goal and --state (or --ppddl "
                             "FILE [FILE])")
        max_steps = args.max_steps or 50
        rules = load_rules(args.rules)
        goal = load_goal(args.goal)
        state = load_state(args.state)
        for k in range(args.episodes):
            r = run_episode(planner, rules, goal, state, rng, max_steps)
            results.append(r)
            _progress(args, bar, k, r)
    bar.close()
    figures = {"planner": args.planner, **summarise(results), "max_steps": max_steps, **extra}
    if not args.json:
        for key, value in figures.items():
            print(f"{key:>20}: {value}")
    print(json.dumps(figures))
    return 0


def _progress(args: argparse.Namespace, bar: tqdm, k: int, r: EpisodeResult) -> None:
    bar.update(1)
    if not args.json:  # above the bar (stderr), on stdout
        bar.write(f"episode {k + 1}: {'success' if r.success else 'failure'} after {r.steps} "
                  f"actions: {' '.join(r.actions)}", file=sys.stdout)
