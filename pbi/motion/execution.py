"""Executing an AICO plan with feedback: Eq. 8 with the backward messages at 100 Hz.

At step t = 1..T the controller solves Eq. 8 from its state x_{t-1} with

- the backward message of slice t combined with the planned task message of slice t for the
  non-live tasks (EFF, alignment, final velocity...), ``AicoResult.feedback(t)``: a Gaussian
  N(v_t, V_t) over x_t that summarises everything the plan wants from t on;
- the live tasks (COL and LIM) evaluated at the current state with the precisions the plan gave
  slice t.

This is a low-gain feedback law around the optimised trajectory: a disturbance is corrected
with the plan's own precisions rather than replayed at high gain, and collisions and joint
limits stay active. After T the final slice's message is held for ``settle_steps`` more steps.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pbi.belief.configuration import Configuration
from pbi.control.runner import Controller, RunLog, run_controller
from pbi.motion.aico import AicoResult
from pbi.motion.trajectory_problem import Problem
from pbi.robot.description import DOF
from pbi.robot.interface import Robot


@dataclass(frozen=True)
class ExecutionResult:
    """The run, and how closely it followed the plan: the largest and the final joint-space
    distance between measured q and the planned beliefs' q (rad), and the goal's final error."""

    log: RunLog
    tracking_max_rad: float
    tracking_final_rad: float
    final_error_m: float


def execute(robot: Robot, problem: Problem, plan: AicoResult, settle_steps: int = 50,
            hand_offset: np.ndarray | None = None) -> ExecutionResult:
    """Follow ``plan`` on ``robot`` with Eq. 8 and the plan's backward messages;
    ``hand_offset`` (7,) is added to the hand's reference (see :func:`run_controller`)."""
    T = problem.T
    live = [st for st in problem.tasks if st.live]
    ctl = Controller(problem.model, problem.belief, [st.task for st in live],
                     problem.phase.params)

    def set_live(c: Controller, k: int) -> None:
        """The live tasks as slice t evaluates them, with the plan's precisions there."""
        t = min(k + 1, T)
        c.tasks = [st.task_at(t) for st in live]
        for st, task in zip(live, c.tasks, strict=True):
            task.rho, task.nu = st.rho[t], st.nu[t]

    log = run_controller(robot, ctl, T + settle_steps,
                         backward=lambda k: plan.feedback(min(k + 1, T)),
                         before_step=set_live, hand_offset=hand_offset)
    steps = min(len(log.q), T)
    dev = np.abs(log.q[:steps] - plan.b[1:steps + 1, :DOF]).max(axis=1)
    measured = Configuration(problem.model, problem.belief, robot.read_joints().q)
    goal = problem.info["goal_task"]
    err = float(np.linalg.norm(goal.target - goal.compute(measured)[0]))
    final_dev = float(np.abs(log.q[-1] - plan.b[T, :DOF]).max())
    return ExecutionResult(log, float(dev.max()), final_dev, err)
