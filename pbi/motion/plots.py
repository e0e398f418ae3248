"""Figures of AICO runs: cost against time (the paper's Fig. 4) and postures with their critical
proximities (Fig. 3).

- :func:`plot_costs`: the cost of every sweep's trajectory against the solver's wall time
  (accepted sweeps joined by a line from the warm start's cost, rejected ones as crosses),
  log scale when the costs span more than a decade.
- :func:`render_posture`: the internal model (robot and believed objects) at a configuration,
  seen by a free camera, with every collision pair closer than ``show_m`` drawn as a line between
  its witness points (red: inside the margin, orange: within ``show_m``) with dots at the ends.
"""

from __future__ import annotations

import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

import matplotlib
import matplotlib.pyplot as plt
import mujoco
import numpy as np
from matplotlib.axes import Axes
from numpy.typing import ArrayLike

from pbi.belief.configuration import Configuration
from pbi.belief.distances import CollisionPairs


class SweepCost(Protocol):
    """What :func:`plot_costs` reads of a sweep (:class:`~pbi.motion.aico.Sweep`)."""

    @property
    def wall_s(self) -> float: ...

    @property
    def cost(self) -> float: ...

    @property
    def accepted(self) -> bool: ...


class SweepCosts(Protocol):
    """What :func:`plot_costs` reads of a solve (:class:`~pbi.motion.aico.AicoResult`)."""

    @property
    def sweeps(self) -> Sequence[SweepCost]: ...

    @property
    def start_cost(self) -> float | None: ...

    @property
    def start_wall_s(self) -> float | None: ...


def plot_costs(ax: Axes, runs: Iterable[tuple[str, SweepCosts]]) -> None:
    """``runs``: (label, AicoResult) pairs drawn into one matplotlib axes; a warm start's cost
    is the first point of the line (an open circle)."""
    costs: list[float] = []
    for label, res in runs:
        acc = [(s.wall_s, s.cost) for s in res.sweeps if s.accepted]
        rej = [(s.wall_s, s.cost) for s in res.sweeps if not s.accepted]
        start = None
        if res.start_cost is not None:
            assert res.start_wall_s is not None  # set with start_cost
            start = (res.start_wall_s, res.start_cost)
            acc.insert(0, start)
        color = None
        if acc:
            (line,) = ax.plot(*zip(*acc, strict=True), "o-", ms=3, label=f"{label} (accepted)")
            color = line.get_color()
        if start is not None:
            ax.plot([start[0]], [start[1]], "o", ms=7, mfc="none", color=color,
                    label="warm start")
        if rej:
            ax.plot(*zip(*rej, strict=True), "x", color=color, label="rejected")
        costs += [c for _, c in acc + rej]
    if costs and min(costs) > 0 and max(costs) / min(costs) > 10.0:
        ax.set_yscale("log")  # a linear axis reads better over less than a decade
    ax.set_xlabel("time [s]")
    ax.set_ylabel("cost")
    ax.legend(fontsize=7)


def render_posture(configuration: Configuration, pairs: CollisionPairs, margin_m: float,
                   show_m: float = 0.05, size: tuple[int, int] = (480, 360),
                   lookat: ArrayLike | None = None,
                   renderer: mujoco.Renderer | None = None) -> np.ndarray:
    """(H, W, 3) image of the internal model at the configuration with the proximities of
    ``pairs`` closer than ``show_m`` marked; ``renderer``: one to reuse (of the kinematic
    model's ``mj_model``, ``size`` pixels), else one is made."""
    w, h = size
    own = renderer is None
    renderer = renderer or mujoco.Renderer(configuration.model.mj_model, h, w)
    try:
        opt = mujoco.MjvOption()
        opt.geomgroup[:] = 1  # the believed objects are in group 3
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        cam.lookat[:] = (lookat if lookat is not None
                         else configuration.site_position("hand_centre"))
        cam.distance, cam.azimuth, cam.elevation = 1.1, 150.0, -25.0
        renderer.update_scene(configuration.data, camera=cam, scene_option=opt)
        scn = renderer.scene
        for p in configuration.proximities(pairs, show_m, with_jacobians=False):
            rgba = np.array([1, 0, 0, 1] if p.d < margin_m else [1, 0.6, 0, 1], np.float32)
            for end in (p.p1, p.p2):
                _add(scn, mujoco.mjtGeom.mjGEOM_SPHERE, np.array([0.005, 0, 0]), end, rgba)
            if np.linalg.norm(p.p2 - p.p1) > 1e-4 and scn.ngeom < scn.maxgeom:
                g = scn.geoms[scn.ngeom]
                mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_CAPSULE, np.zeros(3), np.zeros(3),
                                    np.eye(3).ravel(), rgba)
                mujoco.mjv_connector(g, mujoco.mjtGeom.mjGEOM_CAPSULE, 0.002, p.p1, p.p2)
                g.emission = 1.0
                scn.ngeom += 1
        return renderer.render().copy()
    finally:
        if own:
            renderer.close()


def _add(scn: mujoco.MjvScene, kind: mujoco.mjtGeom, size: np.ndarray, pos: ArrayLike,
         rgba: np.ndarray) -> None:
    if scn.ngeom >= scn.maxgeom:
        return
    g = scn.geoms[scn.ngeom]
    mujoco.mjv_initGeom(g, kind, size, np.asarray(pos, float), np.eye(3).ravel(), rgba)
    g.emission = 1.0
    scn.ngeom += 1


def plan_figure(path: str | os.PathLike, rows: Sequence[Mapping[str, Any]]) -> Path:
    """Write the figure: one row per problem — cost against time, start and end postures.

    ``rows``: dicts with ``label``, ``result`` (AicoResult), ``start`` and ``end`` images.
    """
    matplotlib.use("Agg")

    fig, axes = plt.subplots(len(rows), 3, figsize=(13, 3.6 * len(rows)),
                             constrained_layout=True, squeeze=False)
    for ax_row, row in zip(axes, rows, strict=True):
        plot_costs(ax_row[0], [(row["label"], row["result"])])
        ax_row[0].set_title(f"{row['label']}: cost of the sweeps")
        for ax, key in zip(ax_row[1:], ("start", "end"), strict=True):
            ax.imshow(row[key])
            ax.set_title(f"{row['label']}: {key} posture (red: closer than the margin)",
                         fontsize=9)
            ax.axis("off")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix or '.png'}")
    fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)
    os.replace(tmp, path)
    return path
