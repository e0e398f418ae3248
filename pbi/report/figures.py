"""The paper's figures for one action of a run, drawn from what the run recorded.

- Fig. 2, the stereo matches: :func:`pbi.perception.overlay.overlay_image` on the recorded
  frame and matches (``steps/<label>/perception.npz``);
- Fig. 3, the plan's start and end postures with the collision pairs closer than 5 cm
  (red: inside the margin): :func:`pbi.motion.plots.render_posture` (:class:`PostureFigures`)
  on an internal model holding the belief recorded before the action (``steps/K/step.json``:
  the objects' believed poses and the held object, which moves with the palm) at the plan's
  first and last joints (``details.plan`` of the motor result), all collision pairs of that
  model counted, as ``pbi motion plan --plot`` draws them;
- Fig. 4, AICO's cost against wall time: :func:`pbi.motion.plots.plot_costs` on the recorded
  sweep costs;
- Fig. 5, the fingertip tactile signals while closing (a grab; the releasing of a puton):
  :func:`pbi.grasp.plots.plot_closing` on ``steps/K/tactile.npz``.

Each writes one PNG and returns its path, or None when the run did not record what
the figure needs (a symbolic run, an action not attempted, a plan that never ran).
"""

from __future__ import annotations

import io
from dataclasses import dataclass
from pathlib import Path

import cv2
import matplotlib
import matplotlib.pyplot as plt
import mujoco
import numpy as np
from matplotlib.figure import Figure

from pbi.belief.belief import Belief, ObjectShape
from pbi.belief.configuration import Configuration
from pbi.belief.kinematic_model import KinematicModel
from pbi.files import write_bytes_atomic
from pbi.grasp.plots import plot_closing
from pbi.grasp.tactile import TactileParameters, TactileTrace
from pbi.motion.plots import plot_costs, render_posture
from pbi.perception.overlay import overlay_image, save_png
from pbi.report.record import read_perception, read_tactile, step_dir
from pbi.robot.objects import COLOURS, ObjectSpec

POSTURE_SIZE = (400, 300)
SHOW_M = 0.05


@dataclass(frozen=True)
class _Sweep:
    """A recorded sweep, as :func:`plot_costs` reads it."""

    wall_s: float
    cost: float
    accepted: bool


@dataclass(frozen=True)
class _Costs:
    """A plan's recorded costs, as :func:`plot_costs` reads an AicoResult."""

    sweeps: tuple[_Sweep, ...]
    start_cost: float | None
    start_wall_s: float | None


def _save_figure(fig: Figure, path: Path) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, dpi=90, format="png")
    plt.close(fig)
    write_bytes_atomic(path, buf.getvalue())
    return path


def stereo_matches(run_dir: Path, label: int | str, specs: dict[str, ObjectSpec],
                   path: Path) -> Path | None:
    """Fig. 2 of the observation ``label`` (``"reset"`` or an action index)."""
    src = step_dir(run_dir, label) / "perception.npz"
    if not src.exists():
        return None
    p = read_perception(src)
    # the recorded perception has what overlay_image reads of a Percept
    save_png(overlay_image(p.left, p.right, p, specs), path)  # type: ignore[arg-type]
    return path


def recorded_belief(model: KinematicModel, belief: dict) -> Belief:
    """The belief recorded before an action (``belief_before`` of ``step.json``: joints,
    believed object poses, the held object), about the objects of ``model``: the held object
    grasped where it was at the recorded joints."""
    out = Belief(model.objects)
    for oid, pose in belief["objects"].items():
        out.set_object_pose(oid, np.asarray(pose["pos"], float), tuple(pose["quat"]))
    if belief.get("held"):
        q = np.asarray(belief["q"], float)
        out.hold(Configuration(model, out, q).grasp(belief["held"]))
    return out


class PostureFigures:
    """Fig. 3 of every action of a run, on one internal model of the run's objects and one
    renderer (making a renderer costs more than drawing with it)."""

    def __init__(self, specs: dict[str, ObjectSpec]) -> None:
        self.model = KinematicModel([ObjectShape(o.id, o.radius_m, o.height_m)
                                     for o in specs.values()])
        m = self.model.mj_model  # for the figure only: label colours, a brighter headlight
        for oid, spec in specs.items():
            m.geom_rgba[self.model.object_geom(oid)] = \
                [c / 255.0 for c in COLOURS[spec.colour][1]] + [0.9]
        m.vis.headlight.ambient[:] = 0.45
        m.vis.headlight.diffuse[:] = 0.55
        self._renderer: mujoco.Renderer | None = None

    def draw(self, belief: dict, plan: dict, path: Path) -> Path | None:
        """The plan's start and end postures side by side (None without a plan)."""
        if not plan.get("q_start") or not belief:
            return None
        recorded = recorded_belief(self.model, belief)
        if self._renderer is None:
            self._renderer = mujoco.Renderer(self.model.mj_model, POSTURE_SIZE[1],
                                             POSTURE_SIZE[0])
        pairs = self.model.collision_pairs(recorded.held_object)
        margin = plan.get("margin_m") or 0.03
        images = []
        for key, title in (("q_start", "start"), ("q_end", "end")):
            configuration = Configuration(self.model, recorded, np.asarray(plan[key], float))
            img = np.ascontiguousarray(render_posture(
                configuration, pairs, margin, SHOW_M, POSTURE_SIZE,
                lookat=plan.get("target"), renderer=self._renderer))
            cv2.putText(img, f"{title} posture", (8, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.6,
                        (255, 255, 255), 2, cv2.LINE_AA)
            images.append(img)
        save_png(np.hstack(images), path)
        return path

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


def costs(plan: dict, label: str, path: Path) -> Path | None:
    """Fig. 4: the cost of every sweep against AICO's wall time."""
    if not plan.get("sweep_costs"):
        return None
    matplotlib.use("Agg")
    res = _Costs(tuple(_Sweep(float(w), float(c), bool(a)) for w, c, a in plan["sweep_costs"]),
                 plan.get("start_cost"), plan.get("start_wall_s"))
    fig, ax = plt.subplots(figsize=(5.0, 3.3))
    fig.subplots_adjust(left=0.17, right=0.97, bottom=0.15, top=0.9)
    plot_costs(ax, [(label, res)])
    ax.set_title(f"AICO: {label}", fontsize=10)
    return _save_figure(fig, path)


def tactile(run_dir: Path, step: int, path: Path) -> Path | None:
    """Fig. 5: the fingertip signals while closing (grab) or releasing (puton)."""
    src = step_dir(run_dir, step) / "tactile.npz"
    if not src.exists():
        return None
    kind, t, y = read_tactile(src)
    trace = TactileTrace(t, y, None)  # type: ignore[arg-type]  # no run log was recorded
    target: tuple[float, ...]
    if kind == "closing":
        target = TactileParameters().tip_target
        title, xlabel = "closing: fingertip tactile signals", "time since closing started [s]"
    else:
        target = ()
        title, xlabel = "releasing: fingertip tactile signals", "time since release started [s]"
    return plot_closing(trace, target, path, title=title, xlabel=xlabel)


def specs_of(objects: list[dict]) -> dict[str, ObjectSpec]:
    """The scene's objects as recorded in ``objects.json``."""
    return {o["id"]: ObjectSpec(**o) for o in objects}


def figure_path(out_dir: Path, name: str) -> Path:
    out_dir.mkdir(parents=True, exist_ok=True)
    return out_dir / f"{name}.png"

