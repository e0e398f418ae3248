"""IPPC: success rates of the planners on PPDDL problems of the probabilistic competitions'
domains, against the optimum where value iteration can run.

Every folder of ``--dir`` (default: the problems packaged in ``pbi/data/ppddl``) is a domain: its
problems are the ``p*.pddl`` files, read with the folder's ``domain.pddl`` when there is one
(otherwise each file holds the domain and the problem). For each problem and planner,
``--episodes`` closed-loop episodes of at most ``--max-steps`` actions are run in the
symbolic simulator (:func:`pbi.reasoning.simulator.run_ppddl_episode`), replanning after
every action; every planner meets the same sequence of outcomes for a given seed. The figures
per problem and planner: ``success_rate``, ``decision_s_median`` (seconds per decision),
``steps_mean`` and, for problems with rewards, ``reward_mean``. ``optimal_success`` is value
iteration's optimal probability of reaching the goal within ``--max-steps`` actions
(:mod:`pbi.reasoning.value_iteration`, over the states with their irrelevant atoms cleared),
or null when the problem has more than ``--vi-states`` reachable states.

Every planner gets at most ``--time-limit`` seconds per decision (PRADA stops sampling
further steps when it is up, LRTDP, UCT and SST stop searching). The PRADA family plans with
horizon ``--horizon``, ``--samples`` sampled sequences and the ``final`` objective (the goal's
probability at the horizon, as the competitions score); LRTDP runs at most ``--trials`` trials
per decision. ``--jobs`` (problem, planner) pairs run at once, in separate processes; the
figures do not depend on it (each pair has its own seeded generators), the times do when the
cores are shared. ``cpu_s`` sums the processor seconds of all pairs, a figure that other jobs
sharing the machine change little; on free cores the wall time is about ``cpu_s`` / ``--jobs``.
On a terminal a progress bar counts the finished runs (value iteration or one planner's
episodes on one problem); ``--json`` keeps it quiet.
"""

from __future__ import annotations

import argparse
import logging
import statistics
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from pbi.data import packaged_path
from pbi.errors import InputError, PbiError
from pbi.progress import tracked
from pbi.reasoning.decision import PlannerSettings
from pbi.reasoning.ppddl import GroundProblem, load_ppddl, ppddl_goal
from pbi.reasoning.registry import PLANNERS, make_planner
from pbi.reasoning.simulator import run_ppddl_episode, summarise
from pbi.reasoning.value_iteration import optimal_goal_probability

log = logging.getLogger(__name__)

DEFAULT_DIR = packaged_path("ppddl")
DEFAULT_PLANNERS = ("prada", "lrtdp")
WITHIN = 0.05
#: the flag of each planner setting, for error messages (``pbi bench`` names it)
SETTING_FLAGS = {"horizon": "--horizon", "samples": "--samples",
                 "time_limit_s": "--time-limit"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``pbi bench ippc``."""
    p.add_argument("--dir", default=str(DEFAULT_DIR),
                   help="folder of domain folders (default: the packaged pbi/data/ppddl)")
    p.add_argument("--episodes", type=int, default=30,
                   help="episodes per problem and planner (default 30)")
    p.add_argument("--planners", default=",".join(DEFAULT_PLANNERS),
                   help=f"planners to compare (default {','.join(DEFAULT_PLANNERS)})")
    p.add_argument("--problems", default=None,
                   help="only problems whose 'domain/pNN' name contains one of these "
                        "comma-separated texts")
    p.add_argument("--max-steps", type=int, default=100,
                   help="actions per episode, and value iteration's horizon (default 100)")
    p.add_argument("--vi-states", type=int, default=50_000,
                   help="value iteration only up to this many reachable states (default 50000)")
    p.add_argument("--horizon", type=int, default=10, help="PRADA horizon (default 10)")
    p.add_argument("--samples", type=int, default=500, help="PRADA samples (default 500)")
    p.add_argument("--trials", type=int, default=100,
                   help="LRTDP trials per decision at most (default 100)")
    p.add_argument("--time-limit", type=float, default=0.2, metavar="S",
                   help="seconds per decision, every planner (default 0.2)")
    p.add_argument("--jobs", type=int, default=2,
                   help="(problem, planner) pairs run at once in processes (default 2)")


@dataclass(frozen=True)
class Options:
    """What a worker needs of the command line (picklable)."""

    episodes: int
    max_steps: int
    vi_states: int
    horizon: int
    samples: int
    trials: int
    time_limit: float

    @classmethod
    def of(cls, args: argparse.Namespace) -> Options:
        return cls(args.episodes, args.max_steps, args.vi_states, args.horizon, args.samples,
                   args.trials, args.time_limit)


def _problems(root: Path, only: str | None) -> list[tuple[str, tuple[Path, ...]]]:
    if not root.is_dir():
        raise InputError(str(root), "expected a folder of domain folders")
    wanted = [w.strip() for w in only.split(",")] if only else None
    out: list[tuple[str, tuple[Path, ...]]] = []
    for dom in sorted(p for p in root.iterdir() if p.is_dir()):
        domain_file = dom / "domain.pddl"
        for prob in sorted(dom.glob("p*.pddl")):
            name = f"{dom.name}/{prob.stem}"
            if wanted and not any(w in name for w in wanted):
                continue
            out.append((name, (domain_file, prob) if domain_file.exists() else (prob,)))
    if not out:
        raise InputError(str(root), "no problems found (expected DOMAIN/pNN.pddl files)")
    return out


def _settings(name: str, args: Options) -> PlannerSettings:
    base = PlannerSettings(horizon=args.horizon, samples=args.samples, objective="final",
                           time_limit_s=args.time_limit)
    return replace(base, samples=args.trials) if name == "lrtdp" else base


def _optimum(gp: GroundProblem, args: Options) -> dict:
    t0 = time.perf_counter()
    try:
        vi = optimal_goal_probability(gp.model, ppddl_goal(gp), gp.initial,
                                      horizon=args.max_steps, max_states=args.vi_states)
    except PbiError:
        return {"optimal_success": None, "states": None,
                "vi_s": round(time.perf_counter() - t0, 2)}
    return {"optimal_success": round(vi.value, 4), "states": vi.states,
            "vi_s": round(time.perf_counter() - t0, 2)}


def _task(kind: str, paths: tuple[Path, ...], name: str, args: Options, seed: int) -> dict:
    """One unit of work: the optimum of a problem, or one planner's episodes on it."""
    cpu0 = time.process_time()
    gp = load_ppddl(*paths)
    out = _optimum(gp, args) if kind == "optimum" else _run_planner(name, gp, args, seed)
    out["cpu_s"] = round(time.process_time() - cpu0, 2)
    return out


def _run_planner(name: str, gp: GroundProblem, args: Options, seed: int) -> dict:
    planner = make_planner(name, _settings(name, args), seed=seed)
    goal = ppddl_goal(gp)
    world = np.random.default_rng(seed + 1)
    t0 = time.perf_counter()
    results = [run_ppddl_episode(planner, gp, goal, world, args.max_steps)
               for _ in range(args.episodes)]
    fig = summarise(results)
    out = {"success_rate": round(fig["success_rate"], 4),
           "decision_s_median": round(fig["decision_s_median"], 5),
           "decision_s_max": round(fig["decision_s_max"], 4),
           "steps_mean": round(fig["steps_mean"], 2),
           "wall_s": round(time.perf_counter() - t0, 2)}
    if gp.goal_reward is not None or any(o.reward for r in gp.model.rules for o in r.outcomes):
        out["reward_mean"] = round(statistics.fmean(r.reward for r in results), 2)
    return out


def run(args: argparse.Namespace) -> dict:
    """The figures of ``pbi bench ippc``."""
    names = [x.strip() for x in args.planners.split(",") if x.strip()]
    for n in names:
        if n not in PLANNERS:
            raise InputError("--planners", f"unknown planner {n!r}; expected some of "
                             f"{', '.join(PLANNERS)}")
    if args.episodes < 1 or args.max_steps < 1:
        raise InputError("--episodes", "expected positive --episodes and --max-steps")
    if args.jobs < 1:
        raise InputError("--jobs", f"expected a positive integer, got {args.jobs}")
    options = Options.of(args)
    if args.trials < 1:
        raise InputError("--trials", f"expected a positive integer, got {args.trials}")
    for n in names:
        _settings(n, options)  # a bad setting is reported before any work starts
    t_start = time.perf_counter()
    found = _problems(Path(args.dir), args.problems)
    for _, paths in found:
        load_ppddl(*paths)  # report a bad file before any work starts
    tasks = []
    for k, (pname, paths) in enumerate(found):
        tasks.append((pname, "optimum", paths, "", k))
        tasks.extend((pname, "episodes", paths, name, k) for name in names)
    problems: dict = {pname: {} for pname, _ in found}
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        futures = {pool.submit(_task, kind, paths, name, options, args.seed * 1000 + k):
                   (pname, kind, name) for pname, kind, paths, name, k in tasks}
        for future in tracked(as_completed(futures), "bench ippc", args.json,
                              total=len(futures), unit="run"):
            pname, kind, name = futures[future]
            result = future.result()
            if kind == "optimum":
                problems[pname].update(result)
            else:
                problems[pname][name] = result
            log.info("%s %s: %s", pname, name or kind, result)
    problems = {p: {k: v for k, v in sorted(e.items(), key=lambda kv: _order(kv[0], names))}
                for p, e in problems.items()}
    cpu = sum(e.get("cpu_s", 0.0) for p in problems.values() for e in
              [p] + [p[n] for n in names])
    return {"episodes": args.episodes, "max_steps": args.max_steps, "planners": names,
            "time_limit_s": args.time_limit, "problems": problems,
            **_headline(problems, names), "wall_s": round(time.perf_counter() - t_start, 1),
            "cpu_s": round(cpu, 1), "jobs": args.jobs}


def _order(key: str, names: list[str]) -> int:
    fixed = ("optimal_success", "states", "vi_s", "cpu_s")
    return names.index(key) + len(fixed) if key in names else fixed.index(key)


def _headline(problems: dict, names: list[str]) -> dict:
    head: dict = {}
    for name in names:
        rates = [p[name]["success_rate"] for p in problems.values()]
        gaps = [p["optimal_success"] - p[name]["success_rate"] for p in problems.values()
                if p["optimal_success"] is not None]
        tri = [p[name]["success_rate"] for n, p in problems.items()
               if n.startswith("triangle-tireworld/")]
        head[name] = {
            "success_mean": round(statistics.fmean(rates), 4),
            "within_0.05_of_optimum": f"{sum(g <= WITHIN + 1e-9 for g in gaps)}/{len(gaps)}",
            "largest_gap_to_optimum": round(max(gaps), 4) if gaps else None,
            "triangle_tireworld_min": min(tri) if tri else None,
            "decision_s_median": round(statistics.median(
                p[name]["decision_s_median"] for p in problems.values()), 5),
        }
    return {"summary": head}
