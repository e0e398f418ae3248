"""The main job behind ``make demo``: the most complete end-to-end run pbi has.

In the paper's scene the robot grabs r1 from the top of the pile (g1, r1) and puts it on r2:
AICO plans the reach/pre-grasp on the internal model, Eq. 8 follows the plan with its backward
messages, the hand closes by the tactile task variable, the arm lifts, AICO plans the place,
the hand releases and the arm retracts — all through the robot interface. It writes under the
output folder:

- ``video.mp4`` (overview camera), ``left.png``, ``right.png``, ``overview.png``, and
  ``scene.png`` (the left eye and the overview side by side, before the motion);
- ``tactile.png``: the fingertip tactile signals while closing and releasing (the paper's
  Fig. 5);
- ``summary.json``: what ran, with timings and the motor routines' results.
"""

from __future__ import annotations

import json
import logging
import os
import tempfile
import time
from pathlib import Path

import numpy as np

from pbi.world.scene import PAPER_SCENE, load_scene
from pbi.world.sim_robot import SimConfig, SimRobot
from pbi.world.video import VideoRecorder

log = logging.getLogger(__name__)

REPO = Path(__file__).resolve().parents[1]


def write_json_atomic(path: Path, obj) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    with os.fdopen(fd, "w") as f:
        json.dump(obj, f, indent=2)
        f.write("\n")
    os.replace(tmp, path)


def run_demo(out: str | os.PathLike, seed: int = 0, scenario: str | None = None,
             grab_id: str = "r1", onto_id: str = "r2") -> dict:
    import imageio.v3 as iio

    from pbi.cli.grasp import result_summary
    from pbi.control.prior import internal_model_from_scene
    from pbi.grasp.plots import plot_closing
    from pbi.grasp.routines import MotorParameters, grab, puton

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    scene = load_scene(scenario or PAPER_SCENE)
    t_wall = time.perf_counter()
    robot = SimRobot(scene, SimConfig(), seed=seed)
    recorder = VideoRecorder("overview", fps=25)
    robot.step_callbacks.append(recorder)
    results = []
    try:
        frame = robot.capture_stereo()
        iio.imwrite(out / "left.png", frame.left)
        iio.imwrite(out / "right.png", frame.right)
        overview = robot.render("overview")
        iio.imwrite(out / "overview.png", overview)
        iio.imwrite(out / "scene.png", np.hstack([frame.left, overview]))

        belief = internal_model_from_scene(scene)
        params = MotorParameters()
        g = grab(robot, belief, grab_id, params)
        results.append(g)
        u = puton(robot, belief, onto_id, params) if g.success else None
        if u is not None:
            results.append(u)
        for _ in range(50):  # let the video show the result
            robot.step()
        video = recorder.save(out / "video.mp4")
        if g.tactile is not None:
            plot_closing(g.tactile, params.tactile.tip_target, out / "tactile.png",
                         release=u.tactile if u is not None else None,
                         title=f"closing on {grab_id}: fingertip tactile signals")
    finally:
        robot.close()
    summary = {
        "scenario": str(Path(scenario) if scenario else PAPER_SCENE.relative_to(REPO)),
        "seed": seed,
        "actions": [result_summary(r) for r in results],
        "success": all(r.success for r in results) and len(results) == 2,
        "simulated_s": round(robot.time_s(), 3),
        "wall_s": round(time.perf_counter() - t_wall, 3),
        "commands": robot.command_report(),
        "video": str(video),
    }
    written = ["left.png", "right.png", "overview.png", "scene.png", "video.mp4", "tactile.png",
               "summary.json"]
    summary["outputs"] = [name for name in written
                          if (out / name).exists() or name == "summary.json"]
    write_json_atomic(out / "summary.json", summary)
    return summary
