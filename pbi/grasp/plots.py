"""Pictures of grasping: the fingertip tactile signals during closing (the paper's Fig. 5)."""

from __future__ import annotations

import os
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
from numpy.typing import ArrayLike

from pbi.grasp.tactile import TactileTrace

FINGER_LABELS = ("finger 1", "finger 2 (thumb)", "finger 3")


def plot_closing(trace: TactileTrace, target: ArrayLike, path: str | os.PathLike,
                 release: TactileTrace | None = None, title: str | None = None,
                 xlabel: str = "time since closing started [s]") -> Path:
    """Fingertip signals y_i over time while closing (and, if given, while releasing)."""

    matplotlib.use("Agg")

    path = Path(path)
    panels = 2 if release is not None else 1
    fig, axes = plt.subplots(1, panels, figsize=(5.5 * panels, 3.6), constrained_layout=True,
                             squeeze=False)
    t0 = trace.time_s[0] if len(trace.time_s) else 0.0
    ax = axes[0, 0]
    for k in range(3):
        ax.plot(trace.time_s - t0, trace.fingertips[:, k], label=FINGER_LABELS[k])
    for y in np.unique(np.asarray(target, float)):
        ax.axhline(y, color="k", linestyle=":", linewidth=1)
    ax.set(xlabel=xlabel, ylabel="tactile signal y = (Σ cells)^0.7",
           title=title or "closing: fingertip tactile signals")
    ax.legend(fontsize=8)
    if release is not None:
        ax = axes[0, 1]
        r0 = release.time_s[0] if len(release.time_s) else 0.0
        for k in range(6):
            ax.plot(release.time_s - r0, release.scalars[:, k], linewidth=1)
        ax.set(xlabel="time since release started [s]", ylabel="y of all six arrays",
               title="releasing: TAC -> 0, then COL -> 0")
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    os.replace(tmp, path)
    return path
