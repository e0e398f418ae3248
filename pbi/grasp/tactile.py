"""Tactile-feedback grasping and releasing by iterating Eq. 8 (the paper's Section IV-C).

Closing. From the pre-grasp posture, the tactile task variable TAC of the three fingertip
arrays is conditioned on a non-zero target y* (the paper: (0.2, 0.2, 0.2); pbi's tactile unit:
y_i = (sum of the array's cells in MPa)^0.7, so y = 0.2 is a normal force of about 1.8 N on a
fingertip). TAC's Jacobian rows are the pad normals (moving a pad along its normal raises its
pressure), so each Eq. 8 step moves the fingers toward the object until the readings reach y*;
a finger that has reached its target holds, one that overshoots backs off. The arm and the
knuckle are held by joint-vector tasks, the distal segments turn to a slight inward pitch (so
the pads meet a cylinder's side nearly parallel to it rather than with their tips), VEL damps,
LIM keeps the fingers off their limits and COL keeps them 1.5 cm off everything but the object
being grasped.

Releasing. TAC of all six arrays is conditioned on 0 (the hand opens until no array reports
pressure; the target sits a little below 0, since a reading cannot go negative and a target of
exactly 0 would only be approached asymptotically while the pads still touch), then COL over
the fingers and the released object is conditioned on 0 with the 3 cm margin (the hand opens
further until the fingers clear the object by the margin).

Both loops run against the robot interface (tactile readings, joint readings) at 100 Hz with
hand velocity commands at 10 Hz, on the measured state (``state="measured"`` of the runner),
with the internal model (the kinematic model and the belief) for the collision pairs and the
kinematics.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from pbi.belief.belief import Belief
from pbi.belief.configuration import Configuration
from pbi.belief.distances import CollisionPairs
from pbi.belief.kinematic_model import KinematicModel
from pbi.control.eq8 import ControlParameters
from pbi.control.runner import Controller, RunLog, run_controller
from pbi.control.tasks import (
    ARM_JOINT_INDICES,
    COLLISION_MARGIN_M,
    HAND_JOINT_INDICES,
    CollisionCost,
    DistalPitch,
    JointLimitCost,
    JointVector,
    Tactile,
    TaskVariable,
)
from pbi.robot.description import ARM_DOF, DOF, FINGERTIPS, JOINTS, SEGMENTS
from pbi.robot.interface import CONTROL_PERIOD_S, Robot

log = logging.getLogger(__name__)

KNUCKLE = (JOINTS.index("knuckle"),)
FINGER_JOINTS = tuple(range(ARM_DOF + 1, DOF))


@dataclass(frozen=True)
class TactileParameters:
    """Targets, precisions and timeouts of closing and opening (defaults: pbi's tuning)."""

    tip_target: tuple[float, float, float] = (0.2, 0.2, 0.2)  # y units, fingertips f1, f2, f3
    reached_fraction: float = 0.6  # a tip has reached its target at this fraction of it
    close_speed_rad_s: float = 0.4  # finger joints close no faster (a gentle first contact)
    settle_s: float = 0.3  # all tips must stay reached this long
    close_timeout_s: float = 6.0
    contact_threshold: float = 0.02  # a tip reading above this is in contact
    rho_tac: float = 1e4
    rho_arm: float = 1e7
    rho_knuckle: float = 1e6
    rho_distal_pitch: float = 1e3  # distal pads turn vertical while closing
    distal_pitch_rad: float = 0.3
    nu_vel: float = 60
    rho_col: float = 1e8
    close_margin_m: float = 0.015  # while closing, COL keeps the fingers this far from the rest
    rho_lim: float = 1e6
    release_rho_tac: float = 1e4
    release_tac_target: float = -0.05  # just below 0: y cannot go negative, so the pads leave
    release_rho_col: float = 1e7
    release_margin_m: float = COLLISION_MARGIN_M
    #: the release's first phase (TAC -> 0) lasts at most this long, its second (COL) this:
    #: a pad that still touches after the first pushes the object along as it leaves it (with
    #: 1.5 s, f1 slid a big cylinder 3.5 cm across a small one, off its rim)
    release_pressure_s: float = 0.5
    release_clear_s: float = 1.5
    params: ControlParameters = field(default_factory=ControlParameters)


@dataclass(frozen=True)
class TactileTrace:
    """Tactile scalars over a loop: ``time_s`` (N,), ``scalars`` (N, 6), and the run log."""

    time_s: np.ndarray
    scalars: np.ndarray
    log: RunLog

    @property
    def fingertips(self) -> np.ndarray:
        """(N, 3) the three fingertip signals (the paper's Fig. 5)."""
        return self.scalars[:, list(FINGERTIPS)]


@dataclass(frozen=True)
class CloseResult:
    reached: bool  # every fingertip at its target
    contact: int  # number of fingertips in contact at the end
    trace: TactileTrace
    reason: str  # "reached", "no_contact", "timeout"


@dataclass(frozen=True)
class OpenResult:
    released: bool  # no pressure on any array
    clear: bool  # the fingers clear the object by the margin
    clearance_m: float
    trace: TactileTrace


def _hold_tasks(model: KinematicModel, q: np.ndarray,
                p: TactileParameters) -> list[TaskVariable]:
    """The arm and the knuckle held at q (14,), VEL damping, LIM on the fingers."""
    return [
        JointVector(ARM_JOINT_INDICES, p.rho_arm, q[list(ARM_JOINT_INDICES)], name="arm"),
        JointVector(KNUCKLE, p.rho_knuckle, q[list(KNUCKLE)], name="knuckle"),
        JointVector(nu=p.nu_vel),
        JointLimitCost(model.limits, rho=p.rho_lim, indices=FINGER_JOINTS),
    ]


class _SpeedLimited:
    """The robot, with hand velocity commands clipped to ``vmax`` (rad/s): the fingers meet the
    object gently, however large the tactile error is before contact."""
    def __init__(self, robot: Robot, vmax: float) -> None:
        self._robot = robot
        self._vmax = float(vmax)

    def send_hand_velocities(self, qdot_ref: ArrayLike) -> None:
        self._robot.send_hand_velocities(np.clip(np.asarray(qdot_ref, float), -self._vmax,
                                                 self._vmax))

    def __getattr__(self, name: str) -> Any:
        return getattr(self._robot, name)


class _Recorder:
    """Reads the tactile scalars after every period (for the trace and the stop test)."""

    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.t: list[float] = []
        self.y: list[np.ndarray] = []

    def __call__(self) -> np.ndarray:
        r = self.robot.read_tactile()
        self.t.append(r.time_s)
        self.y.append(r.scalars)
        return r.scalars

    def trace(self, log: RunLog) -> TactileTrace:
        return TactileTrace(np.array(self.t), np.array(self.y).reshape(-1, 6), log)


def close_hand(robot: Robot, model: KinematicModel, belief: Belief, object_id: str | None = None,
               params: TactileParameters | None = None) -> CloseResult:
    """Close the hand on ``object_id`` (excluded from COL) until the fingertips reach y*."""
    p = params or TactileParameters()
    q = robot.read_joints().q
    tac = Tactile(FINGERTIPS, p.rho_tac, np.asarray(p.tip_target, float))
    exclude = (object_id,) if object_id else ()
    col = CollisionCost(model.collision_pairs(belief.held_object, exclude), p.close_margin_m,
                        rho=p.rho_col)
    pitch = DistalPitch(rho=p.rho_distal_pitch, target=np.full(3, p.distal_pitch_rad))
    ctl = Controller(model, belief, [tac, col, pitch, *_hold_tasks(model, q, p)], p.params)
    rec = _Recorder(robot)
    target = np.asarray(p.tip_target, float)
    need = int(round(p.settle_s / CONTROL_PERIOD_S))
    streak = [0]

    def done(c: Controller, k: int) -> bool:
        tips = rec()[list(FINGERTIPS)]
        streak[0] = streak[0] + 1 if np.all(tips >= p.reached_fraction * target) else 0
        return streak[0] >= need

    log = run_controller(_SpeedLimited(robot, p.close_speed_rad_s), ctl,
                         int(round(p.close_timeout_s / CONTROL_PERIOD_S)), until=done,
                         state="measured")
    trace = rec.trace(log)
    tips = trace.fingertips[-1]
    contact = int(np.sum(tips > p.contact_threshold))
    if log.stop != "max_steps":
        return CloseResult(True, contact, trace, "reached")
    return CloseResult(False, contact, trace, "no_contact" if contact == 0 else "timeout")


def open_hand(robot: Robot, model: KinematicModel, belief: Belief, object_id: str | None = None,
              params: TactileParameters | None = None) -> OpenResult:
    """Release: TAC -> 0 until no pressure, then COL -> 0 until the fingers clear the object."""
    p = params or TactileParameters()
    q = robot.read_joints().q
    tac = Tactile(None, p.release_rho_tac, np.full(len(SEGMENTS), p.release_tac_target))
    ctl = Controller(model, belief, [tac, *_hold_tasks(model, q, p)], p.params)
    rec = _Recorder(robot)
    quiet = [0]

    def no_pressure(c: Controller, k: int) -> bool:
        quiet[0] = quiet[0] + 1 if np.all(rec() <= 1e-6) else 0
        return quiet[0] >= 5

    log1 = run_controller(robot, ctl, int(round(p.release_pressure_s / CONTROL_PERIOD_S)),
                          until=no_pressure, state="measured")
    log.debug("release: pressure %s after %d periods",
              "gone" if log1.stop != "max_steps" else "remains", len(log1.time_s))
    # then open further: COL over the hand and the object, with the margin
    measured = Configuration(model, belief, robot.read_joints().q)
    pairs = _finger_object_pairs(model, object_id)
    clearance = measured.min_distance(pairs) if pairs is not None else np.inf
    clear = clearance >= p.release_margin_m
    logs = [log1]
    if pairs is not None and not clear:
        col = CollisionCost(pairs, p.release_margin_m + 0.003, rho=p.release_rho_col)
        ctl2 = Controller(model, belief, [col, *_hold_tasks(model, measured.q, p)], p.params)

        def cleared(c: Controller, k: int) -> bool:
            rec()
            return c.configuration.min_distance(pairs) >= p.release_margin_m

        logs.append(run_controller(robot, ctl2, int(round(p.release_clear_s / CONTROL_PERIOD_S)),
                                   until=cleared, state="measured"))
        measured.update(robot.read_joints().q)
        clearance = measured.min_distance(pairs)
        clear = clearance >= p.release_margin_m
    trace = rec.trace(_concat(logs))
    released = bool(np.all(robot.read_tactile().scalars <= 1e-6))
    return OpenResult(released, bool(clear), float(clearance), trace)


def open_fingers(robot: Robot, model: KinematicModel, belief: Belief, posture: np.ndarray,
                 params: TactileParameters | None = None, timeout_s: float = 1.5) -> bool:
    """Drive the hand's joints to ``posture`` (7,) in joint space, the arm held: used after a
    release or a failed grasp, when nothing is in the hand (opening moves the fingers outward,
    away from the object and from each other). True when every joint is within 0.05 rad."""
    p = params or TactileParameters()
    q = robot.read_joints().q
    tasks: list[TaskVariable] = [
        JointVector(ARM_JOINT_INDICES, p.rho_arm, q[list(ARM_JOINT_INDICES)], name="arm"),
        JointVector(HAND_JOINT_INDICES, 1e5, np.asarray(posture, float), name="hand"),
        JointVector(nu=p.nu_vel),
    ]
    target = np.asarray(posture, float)

    def there(c: Controller, k: int) -> bool:
        return bool(np.all(np.abs(robot.read_joints().q[ARM_DOF:] - target) < 0.05))

    log = run_controller(robot, Controller(model, belief, tasks, p.params),
                         int(round(timeout_s / CONTROL_PERIOD_S)), until=there, state="measured")
    return log.stop != "max_steps"


def _finger_object_pairs(model: KinematicModel, object_id: str | None) -> CollisionPairs | None:
    """The pairs of the finger segments and the palm with the object (None without one)."""
    if not object_id:
        return None
    g = model.object_geom(object_id)
    hand = [model.geom_id(f"{seg}_geom") for seg in SEGMENTS] + [model.geom_id("palm_geom")]
    return model.pairs([(h, g) for h in hand])


def _concat(logs: list[RunLog]) -> RunLog:
    if len(logs) == 1:
        return logs[0]
    cat = lambda name: np.concatenate([getattr(g, name) for g in logs])  # noqa: E731
    return RunLog(cat("time_s"), cat("q_ref"), cat("q"), cat("step_ms"), cat("clearance_m"),
                  cat("missed"), logs[-1].stop)
