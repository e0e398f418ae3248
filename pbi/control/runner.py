"""Running Eq. 8 against a :class:`~pbi.robot.interface.Robot` at 100 Hz.

Every control period (10 ms) the runner reads the joints, computes one Eq. 8 step from the
controller's state x_{t-1} = (q, qdot), sends the arm part of q_t as the position reference
(100 Hz), and every tenth period sends the hand's velocities (10 Hz): the hand part of qdot_t
plus a correction that closes half the gap between the hand's reference and its measured
angles within one hand period.

State. The PID lags the reference by a few periods, so feeding the measured angles back as
x_{t-1} would fight the lag. The default (``state="reference"``) integrates the controller on
its own reference state, as an internal simulator does, and re-synchronises a joint with its
measurement when the two drift further apart than ``resync_rad`` (a blocked finger, a
collision). ``state="measured"`` uses the measured angles and velocities every step (for
force-like loops such as tactile grasping).

When a tactile task variable is active, the robot's latest tactile scalars go into the step's
configuration (TAC's phi). The clearance logged each period is that of the collision task at
the step's configuration (the proximities the task computed). Objects are known only through
the internal model (the robot's belief); the runner never looks at the simulator's state.
"""

from __future__ import annotations

import gc
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from pbi.belief.belief import Belief
from pbi.belief.configuration import Configuration
from pbi.belief.distances import CollisionPairs
from pbi.belief.kinematic_model import KinematicModel
from pbi.control.eq8 import BackwardMessage, ControlParameters, PhaseSpace, eq8_step
from pbi.control.tasks import CollisionCost, Tactile, TaskVariable
from pbi.robot.description import ARM_DOF, DOF
from pbi.robot.interface import CONTROL_PERIOD_S, HAND_PERIOD_S, Robot

log = logging.getLogger(__name__)

HAND_EVERY = int(round(HAND_PERIOD_S / CONTROL_PERIOD_S))


@dataclass(frozen=True)
class RunLog:
    """What a controller run did, one row per control period.

    ``time_s`` (N,); ``q_ref`` (N, 14) the controller's q_t; ``q`` (N, 14) measured joints
    after the period; ``step_ms`` (N,) wall time of the Eq. 8 step (task evaluation, collision
    queries and solve); ``clearance_m`` (N,) the smallest distance among collision pairs inside
    the margin (the margin when none is); ``missed`` (N,) periods that overran their real-time
    deadline (only when paced); ``stop`` why the run ended.
    """

    time_s: np.ndarray
    q_ref: np.ndarray
    q: np.ndarray
    step_ms: np.ndarray
    clearance_m: np.ndarray
    missed: np.ndarray
    stop: str


class Controller:
    """Eq. 8 with a set of task variables on the internal model (the kinematic model and the
    belief), holding its state x (2n,) and the configuration its steps evaluate the tasks on
    (``configuration``: at the last step's linearisation point)."""

    def __init__(self, model: KinematicModel, belief: Belief, tasks: list[TaskVariable],
                 params: ControlParameters | None = None, linearise_at: str = "prediction") -> None:
        self.configuration = Configuration(model, belief)
        self.linearise_at = linearise_at
        self.tasks = list(tasks)
        self.phase = PhaseSpace(params)
        self.x = np.r_[self.configuration.q, np.zeros(DOF)]

    def reset(self, q: np.ndarray, qdot: np.ndarray | None = None) -> None:
        self.x = np.r_[np.asarray(q, float), np.zeros(DOF) if qdot is None else qdot]

    def step(self, backward: BackwardMessage | None = None,
             tactile_scalars: np.ndarray | None = None) -> np.ndarray:
        """x_t from x_{t-1} = self.x (``tactile_scalars``: the latest tactile reading, for
        TAC); returns and stores it."""
        self.x = eq8_step(self.phase, self.tasks, self.configuration, self.x, backward,
                          self.linearise_at, tactile_scalars)
        return self.x

    def collision_task(self) -> CollisionCost | None:
        return next((t for t in self.tasks if isinstance(t, CollisionCost)), None)


def run_controller(robot: Robot, controller: Controller, max_steps: int,
                   until: Callable[[Controller, int], bool] | None = None,
                   backward: Callable[[int], BackwardMessage | None] | None = None,
                   state: str = "reference", resync_rad: float = 0.1,
                   realtime: bool = False,
                   before_step: Callable[[Controller, int], None] | None = None,
                   hand_offset: np.ndarray | None = None) -> RunLog:
    """Run ``controller`` on ``robot`` for at most ``max_steps`` periods of 10 ms.

    ``until(controller, k)`` ends the run when true (checked after each period);
    ``backward(k)`` gives the backward message for step k (AICO feedback execution);
    ``hand_offset`` (7,) is added to the hand's reference (a grip that keeps squeezing what it
    holds); ``before_step(controller, k)`` may change targets and precisions; ``realtime``
    paces the loop to the wall clock and counts the periods that overran.
    """
    if state not in ("reference", "measured"):
        raise ValueError(f"state: expected 'reference' or 'measured', got {state!r}")
    j = robot.read_joints()
    controller.reset(j.q, j.qdot if state == "measured" else None)
    times: list[float] = []
    q_ref: list[np.ndarray] = []
    q_meas: list[np.ndarray] = []
    step_ms: list[float] = []
    clear: list[float] = []
    missed: list[bool] = []
    stop = "max_steps"
    gc_was_enabled = gc.isenabled()
    if realtime:
        gc.disable()  # no collector pauses inside a paced loop (collected after it)
    try:
        stop = _loop(robot, controller, max_steps, until, backward, state, resync_rad, realtime,
                     before_step, hand_offset, times, q_ref, q_meas, step_ms, clear, missed)
    finally:
        if realtime and gc_was_enabled:
            gc.enable()
    return RunLog(np.array(times), np.array(q_ref), np.array(q_meas), np.array(step_ms),
                  np.array(clear), np.array(missed, bool), stop)


def _loop(robot: Robot, controller: Controller, max_steps: int,
          until: Callable[[Controller, int], bool] | None,
          backward: Callable[[int], BackwardMessage | None] | None, state: str,
          resync_rad: float, realtime: bool,
          before_step: Callable[[Controller, int], None] | None, hand_offset: np.ndarray | None,
          times: list[float], q_ref: list[np.ndarray], q_meas: list[np.ndarray],
          step_ms: list[float], clear: list[float], missed: list[bool]) -> str:
    n = DOF
    t_next = time.perf_counter()
    for k in range(max_steps):
        j = robot.read_joints()
        if state == "measured":
            controller.x = np.r_[j.q, j.qdot]
        else:
            drift = np.abs(j.q - controller.x[:n]) > resync_rad
            if np.any(drift):
                controller.x[:n][drift] = j.q[drift]
                controller.x[n:][drift] = j.qdot[drift]
        reading = None
        if any(isinstance(t, Tactile) and t.active for t in controller.tasks):
            reading = robot.read_tactile().scalars
        if before_step is not None:
            before_step(controller, k)
        t0 = time.perf_counter()
        x = controller.step(backward(k) if backward is not None else None, reading)
        step_ms.append((time.perf_counter() - t0) * 1e3)
        robot.send_arm_positions(x[:ARM_DOF])
        if k % HAND_EVERY == 0:
            ref = x[ARM_DOF:n] if hand_offset is None else x[ARM_DOF:n] + hand_offset
            hand = x[n + ARM_DOF:] + 0.5 * (ref - j.q[ARM_DOF:]) / HAND_PERIOD_S
            robot.send_hand_velocities(hand)
        robot.step()
        if realtime:
            t_next += CONTROL_PERIOD_S
            now = time.perf_counter()
            missed.append(now > t_next)
            if now < t_next:
                time.sleep(t_next - now)
            else:
                t_next = now
        else:
            missed.append(False)
        jm = robot.read_joints()
        times.append(jm.time_s)
        q_ref.append(x[:n].copy())
        q_meas.append(jm.q.copy())
        col = controller.collision_task()
        clear.append(col.clearance(controller.configuration) if col is not None else np.inf)
        if until is not None and until(controller, k):
            return "until"
    return "max_steps"


def trajectory_clearance(model: KinematicModel, belief: Belief, q_rows: np.ndarray,
                         pairs: CollisionPairs, horizon_m: float = 0.2) -> float:
    """Smallest distance over ``pairs`` along joint configurations ``q_rows`` (N, 14).

    Evaluated on the internal model (the robot's belief about the objects); capped at
    ``horizon_m``.
    """
    best = horizon_m
    configuration = Configuration(model, belief)
    for q in q_rows:
        configuration.update(q)
        best = min(best, configuration.min_distance(pairs, horizon_m))
    return float(best)
