"""``pbi agent``: the full loop on a scene — perceive, plan with learned rules, grab/puton,
perceive again, replan — until the goal holds, no sensible plan exists or the step budget ends.

Writes into ``--out``: ``steps.jsonl`` (one line per step), ``summary.json``, for the
simulated robot ``video.mp4`` and the report's recordings, and ``report.html``
(:func:`pbi.sim.agent_run.run_on_scene`; ``pbi report DIR`` rebuilds the page).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pbi.agent.loop import AgentSettings, StepRecord
from pbi.cli.flags import naming_flags
from pbi.reasoning.goals import load_goal
from pbi.reasoning.planner import PLANNERS, PlannerSettings
from pbi.sim.agent_run import EXECUTORS, RunSettings, run_on_scene
from pbi.symbols.rules import load_rules
from pbi.world.scene import load_scene

FLAGS = {"max_steps": "--max-steps", "planner": "--planner", "horizon": "--horizon",
         "samples": "--samples", "executor": "--executor"}


def register(sub: argparse._SubParsersAction) -> None:
    d = AgentSettings()
    p = sub.add_parser("agent", help="run the perceive-plan-act loop on a scene")
    p.add_argument("--scenario", required=True, help="scene file or packaged scenario name")
    p.add_argument("--goal", required=True, metavar="GOAL.json", help="goal file")
    p.add_argument("--rules", required=True, metavar="RULES.json",
                   help="rules to plan with (file or packaged name)")
    p.add_argument("--out", required=True, metavar="DIR", help="run folder")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--max-steps", type=int, default=d.max_steps,
                   help=f"action budget (default {d.max_steps})")
    p.add_argument("--planner", choices=PLANNERS, default=d.planner,
                   help=f"planner (default {d.planner})")
    p.add_argument("--horizon", type=int, default=d.planning.horizon,
                   help=f"planning horizon (default {d.planning.horizon})")
    p.add_argument("--samples", type=int, default=d.planning.samples,
                   help=f"sampled action sequences per decision (default {d.planning.samples})")
    p.add_argument("--planner-service", action="store_true",
                   help="ask a `pbi plan --serve` child process instead of planning in-process")
    p.add_argument("--executor", choices=EXECUTORS, default="sim",
                   help="sim: robot + perception + grab/puton (default); sim-ground-truth: "
                        "states from the simulator's ground truth (debugging only); symbolic: "
                        "successors sampled from --world-rules")
    p.add_argument("--world-rules", metavar="RULES.json",
                   help="rules the symbolic executor samples from (default: --rules)")
    p.add_argument("--no-video", action="store_true", help="do not record video.mp4")
    p.add_argument("--no-report", action="store_true",
                   help="record nothing for the report and write no report.html")
    p.set_defaults(func=run)


def _show(rec: StepRecord) -> None:
    ok = rec.result.get("success")
    tail = "" if ok is None else (" ok" if ok else f" failed ({rec.result.get('reason')})")
    print(f"agent: step {rec.step}: {rec.decision['action']}{tail}  plan "
          f"{rec.plan_s:.2f} s, act {rec.act_s:.1f} s", file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> int:
    with naming_flags(FLAGS):
        planning = PlannerSettings(horizon=args.horizon, samples=args.samples)
        settings = RunSettings(AgentSettings(args.max_steps, args.planner, planning),
                               executor=args.executor, video=not args.no_video,
                               planner_service=args.planner_service,
                               report=not args.no_report)
    scene = load_scene(args.scenario)
    goal = load_goal(args.goal)
    rules = load_rules(args.rules)
    world_rules = load_rules(args.world_rules) if args.world_rules else None
    out = Path(args.out)
    summary = run_on_scene(scene, goal, rules, out, settings, seed=args.seed,
                           world_rules=world_rules, files=(args.rules, args.goal),
                           on_step=_show,
                           extra={"scenario": args.scenario, "rules": args.rules})
    print(f"agent: {summary.outcome} after {summary.steps} actions "
          f"({', '.join(summary.actions) or '-'}); wrote {out / 'summary.json'}"
          + ("" if args.no_report else f" and {out / 'report.html'}"))
    return 0 if summary.goal_reached else 1
