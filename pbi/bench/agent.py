"""The agent on many scenes, judged on what it perceived and on the simulator's truth.

Each scene runs as ``pbi agent`` runs it (:func:`pbi.sim.agent_run.run_on_scene`: the simulated
robot with stereo perception, the default planner (``--planner``) over the learned rules, the
clearance goal by default). Scenes ``0 .. --scenes - 1`` are random
(:func:`pbi.world.scene.random_scene` over the whole pile region: ``--objects LO-HI`` objects,
both sizes and colours, piles up to 3 high, colours and sizes drawn so that each colour's
clearance pile is one the robot may build, at most ``MAX_PILE_HEIGHT_M``); every ``--scenario
FILE`` follows. Scene i has its own seeds (from ``--seed`` and i), so a scene's result does not
depend on which others run or on the worker count; the scenes are one function of their index
(:func:`run_scene`) mapped over ``--workers`` processes, or Ray tasks with ``--ray`` /
``--ray-address`` (:mod:`pbi.sim.engine`), results in index order.

Each run is judged twice (:mod:`pbi.sim.judge`): the goal on the agent's final perceived state
(``success_perceived``: the agent declared the goal reached) and on the simulator's true poses
(``success_true``); ``verdict_agreement`` is the fraction of runs where the two agree,
``false_goal_reached`` the runs the agent declared reached that the truth contradicts. The truth
is read only here, after the run. ``failures`` counts the runs that failed on the truth by
reason: the agent's stop (``no_plan``, ``step_budget``), a declared goal the truth contradicts
(``false_goal``), an object off the table or lying on its side (``object_off_table``,
``object_fallen``), or an error.

Timings (wall clock, noisy on a shared machine): ``plan_s_mean`` per decision,
``perceive_s_mean`` per observation (one view's frames perceived and abstracted),
``motor_compute_s_mean`` per motor routine (its planning), ``sim_s_mean`` simulated seconds
per run; ``look_s_mean``/``act_s_mean`` the wall seconds per run spent looking again (turning
the pan-tilt unit and perceiving; the looks the agent chose) and acting (the motor routines
with the moves and the perception after them); ``look_to_act`` the ratio of their sums, also
in simulated seconds (``look_to_act_sim``).

``--faults`` injects one fault per run (:mod:`pbi.sim.faults`, the kinds in turn) and adds
the figures per kind. ``--out DIR`` keeps each run's folder (``scene_NNN``) and its
``result.json`` (with the true final facts), ``report.html`` (:mod:`pbi.report`) and
``truth.jsonl``, the simulator's true relational state after the reset and after every look
and action (:class:`TruthTrace`, read by nothing but the person tracing a failure); run
again with the same ``--out`` and settings, finished scenes are read, not run again.
"""

from __future__ import annotations

import argparse
import json
import logging
import statistics
import tempfile
import time
from collections import Counter
from collections.abc import Iterable
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from pbi.agent.loop import AgentSettings, RunSummary
from pbi.data import find_file
from pbi.errors import InputError, SettingError
from pbi.files import read_json, write_json_atomic
from pbi.progress import tracked
from pbi.reasoning.goals import goal_from_json, load_goal
from pbi.reasoning.planner import PlannerSettings
from pbi.reasoning.registry import AGENT_PLANNER, planner_names
from pbi.robot.workcell import MAX_PILE_HEIGHT_M
from pbi.sim.agent_run import RunSettings, run_on_scene
from pbi.sim.engine import EngineSpec, map_indexed
from pbi.sim.executor import SimExecutor
from pbi.sim.faults import FAULT_KINDS, FaultPlan, FaultyExecutor, plan_fault
from pbi.sim.judge import truth_state, verdicts
from pbi.symbols.literal import Atom
from pbi.symbols.rules import load_rules
from pbi.symbols.state import State
from pbi.world.scene import Scene, load_scene, random_scene

log = logging.getLogger(__name__)

RULES = "blocksworld"  # the packaged learned rules (pbi/data/rules)
#: numbered jobs (the scenes) on the process pool or Ray: pbi bench adds --ray and --ray-address
USES_ENGINE = True


@dataclass(frozen=True)
class CampaignSpec:
    """What a campaign runs (module docstring); picklable, so that workers can take it."""

    seed: int = 0
    scenes: int = 10
    objects: tuple[int, int] = (4, 8)
    scenarios: tuple[str, ...] = ()
    faults: bool = False
    out: str = ""
    rules: str = RULES
    goal: dict = field(default_factory=lambda: {"builtin": "clearance"})
    max_steps: int = 24
    samples: int = 500
    horizon: int = 5
    planner: str = AGENT_PLANNER
    report: bool = False  # each run's report.html (kept with --out)

    @property
    def total(self) -> int:
        return self.scenes + len(self.scenarios)


def world_facts(state: dict) -> list[str]:
    """The facts of a relational state's JSON that the world can change (not ``block`` and
    ``table``), as the campaign records the truth."""
    return [f for f in state["facts"] if not f.startswith(("block(", "table("))]


class TruthTrace:
    """Mixed into a simulated executor by the campaign (never by the agent): after the reset
    and after every action and look, the simulator's true relational state is appended to
    ``trace_path`` (``truth.jsonl`` in the scene's folder), so that a failure judged on the truth
    can be traced to the step where the world and the belief parted."""

    trace_path: Path

    def _trace(self, after: str) -> None:
        truth = truth_state(self.robot).to_json()  # type: ignore[attr-defined]
        line = {"after": after, "facts": world_facts(truth)}
        with self.trace_path.open("a") as f:
            f.write(json.dumps(line) + "\n")

    def reset(self, scene: Scene) -> State:
        self.trace_path.unlink(missing_ok=True)
        state = super().reset(scene)  # type: ignore[misc]
        self._trace("reset")
        return state

    def act(self, action: Atom) -> State:
        state = super().act(action)  # type: ignore[misc]
        self._trace(str(action))
        return state

    def look(self, view: str) -> State:
        state = super().look(view)  # type: ignore[misc]
        self._trace(f"look {view}")
        return state


class TracedSimExecutor(TruthTrace, SimExecutor):
    """:class:`SimExecutor` with the campaign's :class:`TruthTrace`."""

    def __init__(self, trace_path: Path, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.trace_path = trace_path


class TracedFaultyExecutor(TruthTrace, FaultyExecutor):
    """:class:`FaultyExecutor` with the campaign's :class:`TruthTrace`."""

    def __init__(self, trace_path: Path, fault: FaultPlan, **kwargs: Any) -> None:
        super().__init__(fault, **kwargs)
        self.trace_path = trace_path


def scene_of(spec: CampaignSpec, index: int) -> tuple[Scene, int]:
    """Scene ``index`` of a campaign and the agent's seed for it."""
    rng = np.random.default_rng(np.random.SeedSequence([spec.seed, index]))
    agent_seed = int(rng.integers(2**31))
    if index < spec.scenes:
        lo, hi = spec.objects
        n = int(rng.integers(lo, hi + 1))
        return random_scene(n, int(rng.integers(2**31)), 3, MAX_PILE_HEIGHT_M), agent_seed
    return load_scene(spec.scenarios[index - spec.scenes]), agent_seed


def _lines(path: Path) -> list[dict]:
    if not path.is_file():
        return []
    return [json.loads(x) for x in path.read_text().splitlines() if x.strip()]


def _timings(steps: list[dict]) -> dict:
    plan, perceive, motor = [], [], []
    for line in steps:
        r = line.get("result", {}) or {}
        if "perceive_s" in r:
            perceive.append(float(r["perceive_s"]))
        if isinstance(line.get("step"), int):
            plan.append(float(line.get("timings", {}).get("plan_s", 0.0)))
            if "compute_s" in r and not r.get("not_attempted"):
                motor.append(float(r["compute_s"]))
    sim = sum(float((x.get("result") or {}).get("sim_s", 0.0)) for x in steps)
    return {"plan_s": plan, "perceive_s": perceive, "motor_compute_s": motor, "sim_s": sim}


def _failure(outcome: str, perceived: bool, true: bool, truth_state: dict) -> str | None:
    if true:
        return None
    facts = truth_state["facts"]
    if any(f.startswith("out(") for f in facts):
        return "object_off_table"
    blocks = [f[6:-1] for f in facts if f.startswith("block(")]
    held = {f[7:-1] for f in facts if f.startswith("inhand(")}
    if any(f"upright({b})" not in facts and b not in held for b in blocks):
        return "object_fallen"
    if perceived:
        return "false_goal"
    return outcome


def run_scene(spec: CampaignSpec, index: int) -> dict:
    """Run and judge scene ``index`` (module docstring); its result, also written to
    ``scene_NNN/result.json`` under ``spec.out``."""
    folder = Path(spec.out) / f"scene_{index:03d}"
    done = folder / "result.json"
    if done.is_file():
        return read_json(done)
    scene, seed = scene_of(spec, index)
    goal = goal_from_json(spec.goal, "campaign goal")
    rules = load_rules(find_file("rules", spec.rules, "--rules"))
    settings = RunSettings(AgentSettings(spec.max_steps, spec.planner,
                                         PlannerSettings(spec.horizon, spec.samples)),
                           executor="sim", video=False, report=spec.report)
    fault = plan_fault(index, spec.seed) if spec.faults else None
    judged: dict = {}

    trace = folder / "truth.jsonl"

    def make(executor_seed: int) -> SimExecutor:
        if fault is None:
            return TracedSimExecutor(trace, seed=executor_seed)
        return TracedFaultyExecutor(trace, fault, seed=executor_seed)

    def finish(executor: object, summary: RunSummary) -> dict:
        # the executor make() built, before it is closed
        assert isinstance(executor, SimExecutor) and executor.robot is not None
        judged.update(verdicts(goal, summary.final_state, executor.robot))
        if fault is not None:
            assert isinstance(executor, FaultyExecutor)
            judged["fault_applied"] = executor.applied
        return {"judged": {k: v for k, v in judged.items()}}

    t0 = time.perf_counter()
    result: dict = {"index": index, "scene": scene.name, "objects": len(scene.objects),
                    "fault": fault.to_json() if fault else None}
    try:
        summary = run_on_scene(scene, goal, rules, folder, settings, seed=seed,
                               make_executor=make, finish=finish,
                               extra={"scene": scene.to_dict()})
    except Exception as exc:  # noqa: BLE001 - a crashed run is a result of the campaign
        log.exception("scene %d failed", index)
        result.update({"error": f"{type(exc).__name__}: {exc}", "success_true": False,
                       "success_perceived": False, "failure": "error",
                       "wall_s": time.perf_counter() - t0})
        write_json_atomic(done, result)
        return result
    steps = _lines(folder / "steps.jsonl")
    true, perceived = bool(judged["true"]), bool(summary.goal_reached)
    result.update({
        "outcome": summary.outcome, "stopped_because": summary.stopped_because,
        "diagnosis": summary.diagnosis, "success_true": true, "success_perceived": perceived,
        "failure": _failure(summary.outcome, perceived, true, judged["truth_state"]),
        "truth_facts": world_facts(judged["truth_state"]),
        "fault_applied": judged.get("fault_applied"),
        "actions": summary.steps, "looks": summary.looks, "reveals": summary.reveals,
        "look_s": summary.look_s_total, "act_s": summary.act_s_total,
        "look_sim_s": summary.look_sim_s_total, "act_sim_s": summary.act_sim_s_total,
        "wall_s": time.perf_counter() - t0, **_timings(steps)})
    write_json_atomic(done, result)
    return result


def _mean(xs: Iterable[float]) -> float | None:
    xs = list(xs)
    return round(statistics.fmean(xs), 4) if xs else None


def summarise(results: list[dict]) -> dict:
    """The campaign's figures (module docstring) from the per-scene results."""
    n = len(results)
    if n == 0:
        return {"scenes": 0}
    agree = sum(r["success_true"] == r["success_perceived"] for r in results)
    ok = [r for r in results if "error" not in r]
    look = sum(r.get("look_s", 0.0) for r in ok)
    act = sum(r.get("act_s", 0.0) for r in ok)
    look_sim = sum(r.get("look_sim_s", 0.0) for r in ok)
    act_sim = sum(r.get("act_sim_s", 0.0) for r in ok)
    return {
        "scenes": n,
        "success_true": round(sum(r["success_true"] for r in results) / n, 4),
        "success_perceived": round(sum(r["success_perceived"] for r in results) / n, 4),
        "verdict_agreement": round(agree / n, 4),
        "false_goal_reached": sum(r["success_perceived"] and not r["success_true"]
                                  for r in results),
        "actions_mean": _mean(r["actions"] for r in ok),
        "failures": dict(sorted(Counter(r["failure"] for r in results
                                        if r.get("failure")).items())),
        "looks_mean": _mean(r["looks"] for r in ok),
        "reveals": sum(r.get("reveals", 0) for r in ok),
        "plan_s_mean": _mean(x for r in ok for x in r["plan_s"]),
        "perceive_s_mean": _mean(x for r in ok for x in r["perceive_s"]),
        "motor_compute_s_mean": _mean(x for r in ok for x in r["motor_compute_s"]),
        "sim_s_mean": _mean(r["sim_s"] for r in ok),
        "look_s_mean": _mean(r["look_s"] for r in ok),
        "act_s_mean": _mean(r["act_s"] for r in ok),
        "look_to_act": round(look / act, 4) if act > 0 else None,
        "look_to_act_sim": round(look_sim / act_sim, 4) if act_sim > 0 else None,
        "wall_s_mean": _mean(r["wall_s"] for r in results),
    }


def _objects(text: str) -> tuple[int, int]:
    try:
        lo, hi = (int(x) for x in text.split("-")) if "-" in text else (int(text),) * 2
    except ValueError:
        raise SettingError("--objects", f"expected LO-HI such as 4-8, got {text!r}") from None
    if not 1 <= lo <= hi <= 12:
        raise SettingError("--objects", f"expected 1 <= LO <= HI <= 12, got {text!r}")
    return lo, hi


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--scenes", type=int, default=10,
                        help="random scenes (default 10)")
    parser.add_argument("--objects", default="4-8", metavar="LO-HI",
                        help="objects per random scene (default 4-8)")
    parser.add_argument("--scenario", action="append", default=[], metavar="FILE",
                        help="a scene file or packaged scenario to run as well (repeatable)")
    parser.add_argument("--faults", action="store_true",
                        help="inject one fault per run (pushes, topples, slips, missed "
                             "detections, camera noise, late control steps)")
    parser.add_argument("--workers", type=int, default=2,
                        help="processes, or Ray tasks at once with --ray (default 2)")
    parser.add_argument("--planner", default=AGENT_PLANNER, choices=planner_names(),
                        help=f"the agent's planner (default {AGENT_PLANNER})")
    parser.add_argument("--out", metavar="DIR",
                        help="keep the run folders here (and resume from them)")
    parser.add_argument("--rules", default=RULES, metavar="RULES.json",
                        help="rules to plan with, a file or packaged name (default "
                             "blocksworld)")
    parser.add_argument("--goal", metavar="GOAL.json", help="goal (default: clearance)")
    parser.add_argument("--max-steps", type=int, default=24,
                        help="action budget per run (default 24)")
    parser.add_argument("--samples", type=int, default=500,
                        help="PRADA: sampled sequences per decision; LRTDP: trials at most "
                             "(default 500)")


def run(args: argparse.Namespace) -> dict:
    if args.scenes < 0:
        raise SettingError("--scenes", f"expected a number >= 0, got {args.scenes}")
    # the CLI maps --workers/--ray to an engine; EngineSpec checks the worker count either way
    engine = getattr(args, "engine", None) or EngineSpec(workers=args.workers)
    scenarios = [find_file("scenarios", f, "--scenario") for f in args.scenario]
    for f in scenarios:
        load_scene(f)  # a bad file fails now, not in a worker
    goal = load_goal(args.goal).to_json() if args.goal else {"builtin": "clearance"}
    rules = find_file("rules", args.rules, "--rules")
    load_rules(rules)
    tmp = None
    if args.out:
        out = Path(args.out)
    else:
        tmp = tempfile.TemporaryDirectory(prefix="pbi-bench-agent-")
        out = Path(tmp.name)
    spec = CampaignSpec(args.seed, args.scenes, _objects(args.objects),
                        tuple(str(Path(f).resolve()) for f in scenarios), args.faults,
                        str(out.resolve()), str(Path(rules).resolve()), goal,
                        args.max_steps, args.samples, planner=args.planner,
                        report=bool(args.out))
    _check_campaign(out, spec)
    t0 = time.perf_counter()
    results = []
    try:
        jobs = map_indexed(partial(run_scene, spec), range(spec.total), engine)
        for i, r in tracked(jobs, "bench agent", args.json, total=spec.total, unit="scene"):
            results.append(r)
            log.info("scene %d/%d (%s): true %s, perceived %s, %s", i + 1, spec.total,
                     r["scene"], r["success_true"], r["success_perceived"],
                     r.get("failure") or "ok")
    finally:
        if tmp is not None:
            tmp.cleanup()
    figures = {"command": _command(args), "seed": args.seed, "faults": args.faults,
               "workers": args.workers, "wall_s": round(time.perf_counter() - t0, 1)}
    if args.faults:
        figures["per_fault"] = {k: summarise([r for r in results if (r.get("fault") or {})
                                              .get("kind") == k]) for k in FAULT_KINDS}
        figures["faults_applied"] = sum(bool(r.get("fault_applied")) for r in results)
    figures["runs"] = [{k: r.get(k) for k in ("index", "scene", "objects", "success_true",
                                              "success_perceived", "failure", "actions",
                                              "looks", "fault")} for r in results]
    figures.update(summarise(results))
    return figures


def _command(args: argparse.Namespace) -> str:
    parts = [f"pbi bench agent --json --scenes {args.scenes} --seed {args.seed} "
             f"--objects {args.objects}"]
    parts += [f"--scenario {f}" for f in args.scenario]
    if args.faults:
        parts.append("--faults")
    return " ".join(parts)


def _check_campaign(out: Path, spec: CampaignSpec) -> None:
    """Keep the campaign's settings beside its runs; resuming needs the same settings."""
    path = out / "campaign.json"
    mine = asdict(spec)
    mine["objects"] = list(spec.objects)
    mine["scenarios"] = list(spec.scenarios)
    if path.is_file():
        theirs = read_json(path)
        if theirs != mine:
            diff = sorted(k for k in mine if theirs.get(k) != mine[k])
            raise InputError(str(path), f"the folder holds a campaign with other settings "
                                        f"({', '.join(diff)}); use another --out")
    else:
        out.mkdir(parents=True, exist_ok=True)
        write_json_atomic(path, mine)
