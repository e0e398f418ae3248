"""A trajectory problem: task variables scheduled over the time slices t = 0..T.

A :class:`Problem` is what AICO (:mod:`pbi.motion.aico`) solves: the start state x0 = (q0,
qdot0) (2n,), the horizon T, the phase-space model of Eq. 8 (:class:`~pbi.control.eq8.PhaseSpace`),
the internal model (the kinematic model and the belief the tasks are evaluated with) and the
scheduled tasks. A :class:`ScheduledTask` gives a task variable its precisions per slice,
rho_t and nu_t (T+1,), which enter slice t's cost rho_t |y* - phi(q_t)|^2 + nu_t |ydot* - J
qdot_t|^2; a collision task may also count a different subset of its pairs at each slice
(``pair_masks``): the task evaluated at slice t is then :meth:`ScheduledTask.task_at` (t), the
collision task with that slice's mask.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from pbi.belief.belief import Belief
from pbi.belief.kinematic_model import KinematicModel
from pbi.control.eq8 import PhaseSpace
from pbi.control.tasks.base import TaskVariable
from pbi.control.tasks.collision import CollisionCost


@dataclass
class ScheduledTask:
    """A task variable with its precisions per time slice: ``rho`` (T+1,), ``nu`` (T+1,).

    ``live`` tasks (COL, LIM) are evaluated at the current state again when the trajectory is
    executed; the others' messages along the plan are folded into the feedback law.
    ``pair_masks`` (T+1, K) bool, for a collision task: which of its pairs count at each slice.
    """

    task: TaskVariable
    rho: np.ndarray
    nu: np.ndarray
    live: bool = False
    pair_masks: np.ndarray | None = None
    #: per slice, the task evaluated there (one task per distinct pair mask)
    _by_slice: list[TaskVariable] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.pair_masks is None:
            self._by_slice = [self.task] * len(self.rho)
            return
        if not isinstance(self.task, CollisionCost):
            raise ValueError("pair_masks: only a collision task has pairs to mask")
        masks = np.asarray(self.pair_masks, bool)
        if masks.shape != (len(self.rho), len(self.task.pairs)):
            raise ValueError(f"pair_masks: expected shape {(len(self.rho), len(self.task.pairs))}"
                             f", got {masks.shape}")
        masks.setflags(write=False)
        self.pair_masks = masks
        variants: dict[bytes, TaskVariable] = {}
        self._by_slice = []
        for row in masks:
            key = row.tobytes()
            if key not in variants:
                variants[key] = self.task.with_pair_mask(row)
            self._by_slice.append(variants[key])

    def active(self, t: int) -> bool:
        return self.rho[t] > 0.0 or self.nu[t] > 0.0

    def task_at(self, t: int) -> TaskVariable:
        """The task variable as slice t evaluates it (with that slice's pair mask)."""
        return self._by_slice[t]


@dataclass
class Problem:
    """A trajectory problem: the internal model (``model``, ``belief``), start state x0 (2n,),
    horizon T, scheduled tasks, the phase-space model."""

    model: KinematicModel
    belief: Belief
    x0: np.ndarray
    T: int
    tasks: list[ScheduledTask]
    phase: PhaseSpace
    name: str = "problem"
    #: for reports: what the problem is about (object ids, targets)
    info: dict = field(default_factory=dict)

    def schedule(self, task: TaskVariable, rho: ArrayLike = 0.0, nu: ArrayLike = 0.0,
                 live: bool = False, pair_masks: np.ndarray | None = None) -> ScheduledTask:
        """Add ``task`` with precisions per slice (scalars or arrays of T+1) and, for a
        collision task, the pairs it counts per slice (``pair_masks`` (T+1, K))."""
        st = ScheduledTask(task, _profile(rho, self.T), _profile(nu, self.T), live, pair_masks)
        self.tasks.append(st)
        return st


def _profile(value: ArrayLike, T: int) -> np.ndarray:
    arr = np.asarray(value, float)
    if arr.ndim == 0:
        return np.full(T + 1, float(arr))
    if arr.shape != (T + 1,):
        raise ValueError(f"precision profile: expected {T + 1} values, got {arr.shape}")
    return arr.copy()


def final_only(value: float, T: int, last: int = 1) -> np.ndarray:
    """A precision profile that is ``value`` on the last ``last`` slices and 0 before."""
    p = np.zeros(T + 1)
    p[T + 1 - last:] = value
    return p
