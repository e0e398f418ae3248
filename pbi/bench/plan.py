"""Planning: success rate and seconds per decision of PRADA, A-PRADA, UCT and SST.

Two parts, both in the symbolic simulator (:mod:`pbi.reasoning.simulator`), replanning after
every action:

1. clearance (the paper's "clear the desktop") from random initial piles of 6, 8 and 10 objects
   in two colours (``random_blocks_state``, seeded), with the hand-written blocks-world rules
   ``blocksworld_hand`` (packaged; or ``--rules``) as the world's dynamics and the planner's
   model; at most ``--steps-per-object`` × objects actions per episode;
2. tower goals (``on(x,y)``, ``on(y,z)`` for three random blocks) on random piles of 6 and 8
   objects, same rules;
(The PPDDL problems packaged in ``pbi/data/ppddl`` are ``pbi bench ippc``.)

Equal time per decision: PRADA runs first with its sample count; UCT and SST then get PRADA's
mean seconds per decision of the same part as their time limit (or ``--baseline-time``);
A-PRADA uses PRADA's samples plus its shortening; LRTDP searches for ``--lrtdp-time`` seconds
(or 500 trials) per decision. Every planner sees the same initial states.
"""

from __future__ import annotations

import argparse
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from pbi.data import packaged_path
from pbi.errors import InputError
from pbi.progress import tracked
from pbi.reasoning.decision import Planner, PlannerSettings
from pbi.reasoning.goals import Goal
from pbi.reasoning.registry import PLANNERS, make_planner
from pbi.reasoning.simulator import (
    EpisodeResult,
    random_blocks_state,
    run_episode,
    summarise,
)
from pbi.symbols.literal import Atom, Literal
from pbi.symbols.rules import RuleSet, load_rules
from pbi.symbols.state import State

log = logging.getLogger(__name__)

DEFAULT_RULES = packaged_path("rules", "blocksworld_hand.json")
#: the flag of each planner setting, for error messages (``pbi bench`` names it)
SETTING_FLAGS = {"horizon": "--horizon", "samples": "--samples",
                 "time_limit_s": "--baseline-time or --lrtdp-time"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``pbi bench plan``."""
    p.add_argument("--episodes", type=int, default=10,
                   help="episodes per size and planner (default 10)")
    p.add_argument("--sizes", default="6,8,10", help="clearance object counts (default 6,8,10)")
    p.add_argument("--tower-sizes", default="6,8", help="tower-goal object counts (default 6,8)")
    p.add_argument("--planners", default=",".join(PLANNERS),
                   help="planners to compare (default all)")
    p.add_argument("--rules", default=str(DEFAULT_RULES),
                   help="rules file or packaged name (default: the hand-written blocksworld_hand)")
    p.add_argument("--samples", type=int, default=500, help="PRADA samples (default 500)")
    p.add_argument("--horizon", type=int, default=5, help="horizon (default 5)")
    p.add_argument("--steps-per-object", type=int, default=5,
                   help="actions allowed per object in an episode (default 5)")
    p.add_argument("--baseline-time", type=float, default=None, metavar="S",
                   help="seconds per decision for UCT and SST (default: PRADA's mean time)")
    p.add_argument("--lrtdp-time", type=float, default=0.3, metavar="S",
                   help="seconds per decision for LRTDP (default 0.3)")


def _planners(text: str) -> list[str]:
    names = [x.strip() for x in text.split(",") if x.strip()]
    for n in names:
        if n not in PLANNERS:
            raise InputError("--planners", f"unknown planner {n!r}; expected some of "
                             f"{', '.join(PLANNERS)}")
    return sorted(names, key=lambda n: n not in ("prada",))  # PRADA first: it sets the time


def _sizes(text: str, option: str) -> list[int]:
    try:
        sizes = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise InputError(option, f"expected comma-separated integers, got {text!r}") from None
    if any(n < 2 for n in sizes):
        raise InputError(option, "every size must be at least 2")
    return sizes


@dataclass(frozen=True)
class Episodes:
    """``count`` episodes; ``run(planner, rng, k)`` runs the k-th."""

    count: int
    run: Callable[[Planner, np.random.Generator, int], EpisodeResult]


def _compare(names: list[str], settings: PlannerSettings, seed: int, episodes: Episodes,
             baseline_time: float | None = None, lrtdp_time: float = 0.3,
             quiet: bool = False) -> dict:
    """Run the episodes for each planner; UCT/SST at PRADA's time, LRTDP at ``lrtdp_time``."""
    out: dict = {}
    budget = baseline_time
    for name in names:
        s = settings
        if name in ("uct", "sst"):
            s = replace(settings, time_limit_s=budget or 0.05)
        elif name == "lrtdp":
            s = replace(settings, time_limit_s=lrtdp_time)
        planner = make_planner(name, s, seed=seed)
        rng = np.random.default_rng(seed + 1)
        t0 = time.perf_counter()
        results = [episodes.run(planner, rng, k) for k in tracked(
            range(episodes.count), f"bench plan {name}", quiet, unit="episode")]
        fig = summarise(results)
        fig["wall_s"] = round(time.perf_counter() - t0, 2)
        if name == "prada" and fig["decisions"] and baseline_time is None:
            budget = fig["decision_s_mean"]
        if name in ("uct", "sst", "lrtdp"):
            fig["time_limit_s"] = s.time_limit_s
        out[name] = {k: (round(v, 4) if isinstance(v, float) else v) for k, v in fig.items()}
        log.info("%s: %s", name, out[name])
    return out


def _blocks_states(n: int, count: int, rng: np.random.Generator,
                   goal_fn: Callable[[State, np.random.Generator], Goal]
                   ) -> list[tuple[State, Goal]]:
    out: list[tuple[State, Goal]] = []
    while len(out) < count:
        s = random_blocks_state(n, rng)
        g = goal_fn(s, rng)
        if not g.satisfied(s):
            out.append((s, g))
    return out


def _episodes(rules: RuleSet, cases: list[tuple[State, Goal]], steps: int) -> Episodes:
    """The episodes from each of ``cases`` (start state, goal), ``steps`` actions at most."""
    def run(pl: Planner, r: np.random.Generator, k: int) -> EpisodeResult:
        return run_episode(pl, rules, cases[k][1], cases[k][0], r, steps)
    return Episodes(len(cases), run)


def _tower_goal(state: State, rng: np.random.Generator) -> Goal:
    blocks = [o for o in state.objects if o != "t"]
    x, y, z = (str(b) for b in rng.choice(blocks, size=3, replace=False))
    return Goal(literals=(Literal(Atom("on", (x, y))), Literal(Atom("on", (y, z)))))


def run(args: argparse.Namespace) -> dict:
    """The figures of ``pbi bench plan``."""
    names = _planners(args.planners)
    rules = load_rules(args.rules)
    settings = PlannerSettings(horizon=args.horizon, samples=args.samples)
    figures: dict = {"rules": str(Path(args.rules).name), "episodes": args.episodes,
                     "horizon": args.horizon, "samples": args.samples}
    rng = np.random.default_rng(args.seed)
    clearance: dict = {}
    for n in _sizes(args.sizes, "--sizes"):
        cases = _blocks_states(n, args.episodes, rng, lambda s, r: Goal(builtin="clearance"))
        fn = _episodes(rules, cases, args.steps_per_object * n)
        clearance[str(n)] = _compare(names, settings, args.seed, fn, args.baseline_time,
                                     args.lrtdp_time, args.json)
    figures["clearance"] = clearance
    tower: dict = {}
    for n in _sizes(args.tower_sizes, "--tower-sizes"):
        cases = _blocks_states(n, args.episodes, rng, _tower_goal)
        fn = _episodes(rules, cases, args.steps_per_object * n)
        tower[str(n)] = _compare(names, settings, args.seed, fn, args.baseline_time,
                                     args.lrtdp_time, args.json)
    figures["tower"] = tower
    figures.update(_headline(figures, names))
    return figures


def _headline(figures: dict, names: list[str]) -> dict:
    head: dict = {}
    for part in ("clearance", "tower"):
        for name in names:
            rates = [v[name]["success_rate"] for v in figures[part].values()]
            times = [v[name]["decision_s_mean"] for v in figures[part].values()]
            if rates:
                head[f"{part}_{name}_success_min"] = min(rates)
                head[f"{part}_{name}_decision_s_max"] = max(times)
    return head
