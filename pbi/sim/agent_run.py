"""One run of the agent on a scene: what ``pbi agent`` and ``make demo`` do.

:func:`run_on_scene` builds the executor for the scene (the simulated robot with perception by
default; see :mod:`pbi.sim.executor`), the planner (in this process, or the planner service in
a child process), runs the loop of :mod:`pbi.agent.loop` and writes the run folder:
``steps.jsonl``, ``summary.json``, for the simulated robot ``video.mp4`` and what the report
records (:mod:`pbi.report.record`), and at the end ``report.html`` (:mod:`pbi.report.page`),
built from those files after the run.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from pbi.agent.loop import (
    AgentSettings,
    InProcessPlanner,
    RunSummary,
    ServicePlanner,
    StepRecord,
    agent_seeds,
    run_agent,
    write_summary,
)
from pbi.errors import InputError, SettingError
from pbi.reasoning.goals import Goal
from pbi.report.page import build_report, three_sources
from pbi.report.record import RunRecorder
from pbi.sim.executor import SceneSymbolicExecutor, SimExecutor
from pbi.symbols.rules import RuleSet
from pbi.world.scene import Scene

log = logging.getLogger(__name__)

EXECUTORS = ("sim", "sim-ground-truth", "symbolic")


@dataclass(frozen=True)
class RunSettings:
    """How a run is carried out: the agent's settings, the executor (``sim``: the simulated
    robot with perception; ``sim-ground-truth``: states from the simulator's truth, for
    debugging only; ``symbolic``: successors sampled from ``world_rules``), whether to record
    the video, whether to ask the planner service in a child process, and whether to record
    the report's artifacts and write ``report.html``."""

    agent: AgentSettings = field(default_factory=AgentSettings)
    executor: str = "sim"
    video: bool = True
    planner_service: bool = False
    report: bool = True

    def __post_init__(self) -> None:
        if self.executor not in EXECUTORS:
            raise SettingError("executor", f"expected one of {', '.join(EXECUTORS)}, got "
                                           f"{self.executor!r}")


def run_on_scene(scene: Scene, goal: Goal, rules: RuleSet, out: Path, settings: RunSettings,
                 seed: int = 0, world_rules: RuleSet | None = None,
                 files: tuple[str, str] | None = None,
                 on_step: Callable[[StepRecord], None] | None = None,
                 extra: dict | None = None,
                 make_executor: Callable[[int], SimExecutor] | None = None,
                 finish: Callable[[object, RunSummary], dict] | None = None) -> RunSummary:
    """Run the agent on ``scene`` toward ``goal`` with ``rules`` and write the run folder
    ``out``. ``files``: the (rules, goal) files, which the planner service reads; ``extra``:
    more fields for ``summary.json``. A harness may build the simulated robot's executor
    itself (``make_executor(executor_seed)``, e.g. with faults) and read the world before it
    is closed (``finish(executor, summary)`` returns more fields for ``summary.json``)."""
    if out.exists() and not out.is_dir():
        raise InputError(str(out), "exists and is not a folder")
    if settings.report:
        three_sources()  # a report that cannot be built fails now, before the run, not after it
    planner_seed, executor_seed = agent_seeds(seed)
    more: dict = {}
    executor: SceneSymbolicExecutor | SimExecutor
    if make_executor is not None:
        executor = make_executor(executor_seed)
    elif settings.executor == "symbolic":
        executor = SceneSymbolicExecutor(world_rules or rules, seed=executor_seed)
    else:
        executor = SimExecutor(seed=executor_seed, ground_truth=settings.executor != "sim",
                               video=settings.video,
                               run_recorder=RunRecorder(out) if settings.report else None)
    if settings.planner_service:
        if files is None:
            raise SettingError("planner_service", "the planner service needs the rules and "
                                                  "goal files")
        planner: InProcessPlanner | ServicePlanner = ServicePlanner(
            files[0], files[1], settings.agent, planner_seed)
    else:
        planner = InProcessPlanner(rules, goal, settings.agent, planner_seed)
    try:
        summary = run_agent(executor, scene, goal, planner.decide, out,
                            settings.agent.max_steps, on_step,
                            plan_from_beliefs=settings.agent.plan_from_beliefs)
        run_files = dict(summary.files)
        if isinstance(executor, SimExecutor) and settings.video:
            video = executor.save_video(out / "video.mp4")
            if video is not None:
                run_files["video"] = video.name
        if finish is not None:
            more = finish(executor, summary)
    finally:
        if isinstance(executor, SimExecutor) and executor.run_recorder is not None:
            executor.run_recorder.save()  # also after a failure: the replay up to it
        executor.close()
        if isinstance(planner, ServicePlanner):
            planner.close()
    fields = {"goal": goal.to_json(), "seed": seed, "executor": settings.executor,
              "planner": settings.agent.planner, **(extra or {}), **more, "files": run_files}
    if isinstance(executor, SimExecutor) and executor.run_recorder is not None:
        fields["recording_s"] = round(executor.run_recorder.seconds, 3)
    write_summary(summary, out, fields)
    if settings.report:
        t0 = time.perf_counter()
        page = build_report(out)
        log.info("wrote %s in %.1f s", page, time.perf_counter() - t0)
    return summary
