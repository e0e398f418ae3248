"""The main job behind ``make demo``: the most complete end-to-end run pbi has.

The agent clears up the paper's scene (``paper_clearance``: the clearance goal,
every colour in one single-coloured pile): it perceives the table with the stereo camera,
abstracts what it sees into a relational state, plans with the agent's default planner (PRADA,
:data:`pbi.reasoning.registry.AGENT_PLANNER`) over the NID rules learned in simulation (the
packaged ``blocksworld`` rules), executes the chosen grab/puton with AICO, Eq. 8 and
tactile feedback, perceives again and replans, until the goal holds on what it perceives or
the step budget is spent. It writes under the output folder:

- ``left.png``, ``right.png``, ``overview.png``, ``scene.png`` (the left eye and the overview
  side by side) of the scene before the run;
- the agent's ``steps.jsonl`` (state, decision, motor result and timings of every step),
  ``video.mp4`` and ``summary.json`` (see docs/agent.md);
- ``final.png`` (the video's last frame) and ``before_after.png`` (the overview before the run
  beside it);
- ``report.html``: the run's report (:mod:`pbi.report.page`), with what it is drawn from.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable
from pathlib import Path

import imageio.v2 as imageio
import imageio.v3 as iio
import numpy as np

from pbi.agent.loop import AgentSettings, RunSummary, StepRecord
from pbi.data import packaged_path
from pbi.files import write_json_atomic
from pbi.reasoning.goals import load_goal
from pbi.sim.agent_run import RunSettings, run_on_scene
from pbi.symbols.rules import load_rules
from pbi.world.scene import PAPER_SCENE, Scene, load_scene
from pbi.world.sim_robot import SimRobot

log = logging.getLogger(__name__)

LEARNED_RULES = packaged_path("rules", "blocksworld.json")


def write_scene_images(scene: Scene, out: Path, seed: int) -> None:
    """What the stereo camera and the overview camera see before anything moves."""
    robot = SimRobot(scene, seed=seed)
    try:
        frame = robot.capture_stereo()
        overview = robot.render("overview")
    finally:
        robot.close()
    iio.imwrite(out / "left.png", frame.left)
    iio.imwrite(out / "right.png", frame.right)
    iio.imwrite(out / "overview.png", overview)
    iio.imwrite(out / "scene.png", np.hstack([frame.left, overview]))


def run_demo(out: str | os.PathLike, seed: int = 0, scenario: str | None = None,
             max_steps: int = 8, on_step: Callable[[StepRecord], None] | None = None
             ) -> RunSummary:
    """Run the demo and return the agent's summary; ``on_step`` is called after each action."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    scenario = str(scenario or PAPER_SCENE)
    scene = load_scene(scenario)
    write_scene_images(scene, out, seed)
    goal_path = out / "goal.json"
    write_json_atomic(goal_path, {"builtin": "clearance"})
    summary = run_on_scene(scene, load_goal(goal_path), load_rules(LEARNED_RULES), out,
                           RunSettings(AgentSettings(max_steps=max_steps)), seed=seed,
                           on_step=on_step,
                           extra={"scenario": scenario, "rules": str(LEARNED_RULES)})
    write_before_after(out)
    return summary


def write_before_after(out: Path) -> None:
    """``final.png``: the video's last frame; ``before_after.png``: the overview before the run
    beside it."""
    video = out / "video.mp4"
    if not video.exists():
        return
    final = None
    # bound before the with, as in pbi.world.video; iter_data() is what iterating the reader
    # does (imageio's stubs type the reader's __iter__ as returning an array)
    reader = imageio.get_reader(video)
    with reader:
        for frame in reader.iter_data():
            final = frame
    if final is None:
        return
    iio.imwrite(out / "final.png", final)
    before = iio.imread(out / "overview.png")
    if before.shape == final.shape:
        iio.imwrite(out / "before_after.png", np.hstack([before, final]))
