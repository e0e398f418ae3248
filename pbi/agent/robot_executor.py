"""The robot executor: abstract actions carried out by a robot, states from what it perceives.

:class:`RobotExecutor` drives any :class:`~pbi.robot.interface.Robot` (the simulated one, or a
real driver). ``observe()`` perceives the table; ``act(grab(x) | puton(y))`` moves the arm to
the home posture, runs the motor routine (:func:`pbi.grasp.routines.grab` /
:func:`~pbi.grasp.routines.puton`) with the robot's internal model as belief, returns to the
view posture and observes again.

Observing: ``frames`` stereo frames at the camera's rate are perceived and fused
(:func:`pbi.perception.fusion.fuse`), kept in a :class:`~pbi.perception.fusion.PerceptionMemory`
(objects hidden now keep their last estimate; the object in hand is forgotten, so that after a
slip it is not remembered on its old pile), written into the internal model (objects not in
hand), and abstracted to a relational state with the tactile scalars and the fingertip
positions of the internal model at the measured joints
(:func:`pbi.symbols.abstraction.relational_state`). Only the robot interface
is used — joints, tactile, stereo images. Where the objects come from is an
:class:`ObjectSource`: :class:`StereoObjects` by default; the simulation harness can put the
simulator's truth there, for debugging only (:mod:`pbi.sim.executor`).

An action the hand cannot begin — grab while the internal model holds an object, puton with
an empty hand — is not attempted: the robot stays still, the report says ``not_attempted`` and
the state is observed again (experience collection takes such actions on purpose).

Moves between postures (home before a routine, the view posture after it) are planned with
AICO on the internal model (:func:`pbi.motion.planner.plan_posture`: COL and LIM all along, a
held object included, the arm's joints at the posture at the end) and followed with feedback;
a blind joint-space move swung the arm through neighbouring piles. Only when no plan keeps the
margin does the arm fall back to a joint-space min-jerk interpolation at 100 Hz,
q(s) = q_0 + (q_1 − q_0)(10 s³ − 15 s⁴ + 6 s⁵), s = t / T, with the hand held still.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from typing import Protocol

import mujoco
import numpy as np

from pbi.belief.belief import Belief, ObjectShape
from pbi.belief.configuration import Configuration
from pbi.belief.kinematic_model import KinematicModel
from pbi.grasp.routines import MotorResult, grab, puton
from pbi.motion.execution import execute
from pbi.motion.planner import plan_posture
from pbi.perception.fusion import PerceptionMemory, fuse
from pbi.perception.perceiver import StereoPerception
from pbi.robot.description import HOME_Q, VIEW_POSTURE_Q
from pbi.robot.interface import CONTROL_PERIOD_S, CommandError, Robot
from pbi.robot.objects import ObjectSpec
from pbi.symbols.abstraction import (
    ObjectBelief,
    beliefs,
    fingertip_positions,
    relational_state,
)
from pbi.symbols.literal import Atom
from pbi.symbols.state import State

log = logging.getLogger(__name__)


def _quat_z_to(axis: np.ndarray) -> tuple[float, float, float, float]:
    """A unit quaternion (w, x, y, z) turning the z axis onto ``axis`` (a cylinder's axis has
    no sign: the upward one is taken)."""
    a = np.asarray(axis, float)
    q = np.empty(4)
    mujoco.mju_quatZ2Vec(q, -a if a[2] < 0 else a)
    return tuple(float(v) for v in q)


def _jsonable(obj):
    """``obj`` with NumPy scalars and arrays turned into JSON types."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


class ObjectSource(Protocol):
    """Where an executor's object beliefs come from."""

    def observe(self, robot: Robot, measured: Configuration, held: str | None
                ) -> tuple[list[ObjectBelief], set[str]]:
        """(the objects believed now, the ids seen now); ``measured`` the internal model at
        the joints read before observing, ``held`` the object in hand."""
        ...


class StereoObjects:
    """Objects from stereo perception: ``frames`` frames fused, remembered while hidden."""

    def __init__(self, specs: Sequence[ObjectSpec], perception: StereoPerception,
                 frames: int = 2):
        self.specs = tuple(specs)
        self.perception = perception
        self.frames = frames
        self.memory = PerceptionMemory()

    def observe(self, robot: Robot, measured: Configuration, held: str | None
                ) -> tuple[list[ObjectBelief], set[str]]:
        percepts = []
        period_steps = int(round(robot.camera_period_s / CONTROL_PERIOD_S)) + 1
        for k in range(self.frames):
            if k:
                for _ in range(period_steps):
                    robot.step()
            percepts.append(self.perception.perceive(robot.capture_stereo()))
        if held is not None:  # its remembered pose is where it stood before the grasp
            self.memory.forget(held)
        estimates = self.memory.update(fuse(percepts), robot.time_s())
        estimates = [e for e in estimates if e.id != held]
        return beliefs(self.specs, estimates, measured), {e.id for e in estimates}


class RobotExecutor:
    """grab/puton on a robot, states from an object source (see the module docstring)."""

    def __init__(self, robot: Robot, specs: Sequence[ObjectSpec], source: ObjectSource,
                 move_s: float = 2.0, name: str = "robot"):
        self.robot = robot
        self.specs = tuple(specs)
        self.source = source
        self.move_s = move_s
        self.name = name
        self.view_q = np.array(VIEW_POSTURE_Q, float)
        shapes = [ObjectShape(o.id, o.radius_m, o.height_m) for o in self.specs]
        self.model = KinematicModel(shapes)
        self.belief = Belief(shapes)
        #: the joints read at the last observation (the home posture before any)
        self.measured_q = np.array(HOME_Q, float)
        self.lost: set[str] = set()  # dropped by a slip and not seen since
        self.report: dict = {}
        #: the motor routine's result of the last action (None when none ran), for recording
        self.last_result: MotorResult | None = None

    def observe(self) -> State:
        """Perceive the table (the arm where it is) and return the relational state."""
        t0 = time.perf_counter()
        state = self._observe()
        self.report = {"executor": self.name, "perceive_s": time.perf_counter() - t0}
        return state

    def act(self, action: Atom) -> State:
        """Carry out grab(x) or puton(y) and return the state observed afterwards."""
        if action.name not in ("grab", "puton") or len(action.args) != 1:
            raise ValueError(f"the robot knows grab(x) and puton(y), not {action}")
        t_sim0 = self.robot.time_s()
        self.last_result = None
        held = self.belief.held_object
        if (action.name == "grab") == (held is not None):
            # grab while holding, or puton with an empty hand: the robot does not move
            why = f"the hand holds {held}" if held else "the hand holds nothing"
            t0 = time.perf_counter()
            state = self._observe()
            self.report = {"executor": self.name, "action": str(action), "success": False,
                           "reason": None, "not_attempted": why, "compute_s": 0.0,
                           "execution_s": 0.0, "perceive_s": time.perf_counter() - t0,
                           "sim_s": self.robot.time_s() - t_sim0}
            return state
        self._move_to(np.array(HOME_Q, float))
        routine = grab if action.name == "grab" else puton
        try:
            result = routine(self.robot, self.model, self.belief, action.args[0])
            self.last_result = result
            motor = {"action": result.action, "success": result.success,
                     "reason": result.reason, "compute_s": result.compute_s,
                     "execution_s": result.execution_s,
                     "details": _jsonable(getattr(result, "details", {}))}
        except CommandError as exc:
            log.warning("%s: the robot refused a command: %s", action, exc)
            motor = {"action": str(action), "success": False, "reason": "collision",
                     "compute_s": 0.0, "execution_s": 0.0, "error": str(exc)}
        if not motor["success"] and motor["reason"] == "slip":
            # the object left the hand somewhere unknown: no belief of its pose survives
            self.lost.add(held if held is not None else action.args[0])
        self._move_to(self.view_q)
        t0 = time.perf_counter()
        state = self._observe()
        self.report = {"executor": self.name, **motor, "perceive_s":
                       time.perf_counter() - t0, "sim_s": self.robot.time_s() - t_sim0}
        return state

    def measured(self) -> Configuration:
        """The internal model at the joints of the last observation, with the belief as it is
        now (the held object where the hand holds it)."""
        return Configuration(self.model, self.belief, self.measured_q)

    # ------------------------------------------------------------------ helpers
    def _move_to(self, q_target: np.ndarray) -> None:
        """Move the arm to ``q_target[:7]``, the hand held still: an AICO plan on the internal
        model (COL and LIM, a held object included) followed with feedback; when no plan keeps
        the margin (the arm starts inside it), a min-jerk joint-space move."""
        robot = self.robot
        q = robot.read_joints().q
        q1 = np.asarray(q_target, float)[:7]
        if np.max(np.abs(q1 - q[:7])) < 1e-3:
            return
        plan = plan_posture(self.model, self.belief, q, q1,
                            max(int(round(self.move_s / 0.01)), 1))
        if plan.report.usable:
            execute(robot, plan.problem, plan.result, settle_steps=30)
            return
        log.warning("no collision-free plan to the posture (%s): moving in joint space",
                    plan.report.reason)
        self._move_joint_space(q1)

    def _move_joint_space(self, q1: np.ndarray) -> None:
        robot = self.robot
        q0 = robot.read_joints().q[:7].copy()
        steps = max(int(round(self.move_s / 0.01)), 1)
        robot.send_hand_velocities(np.zeros(7))
        for k in range(1, steps + 1):
            s = k / steps
            robot.send_arm_positions(q0 + (q1 - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5))
            robot.step()
        for _ in range(30):  # let the servos settle
            robot.step()

    def _observe(self) -> State:
        robot = self.robot
        joints = robot.read_joints()
        self.measured_q = np.array(joints.q, float)
        measured = Configuration(self.model, self.belief, joints.q)
        held = self.belief.held_object
        objs, seen = self.source.observe(robot, measured, held)
        self.lost -= seen  # seen again
        objs = [o for o in objs if o.id not in self.lost]
        for o in objs:
            if o.id != held:
                self.belief.set_object_pose(o.id, np.asarray(o.position, float),
                                            _quat_z_to(o.axis))
        tactile = robot.read_tactile()
        obj = relational_state(objs, tactile.scalars, fingertip_positions(measured))
        return State.from_json(with_lost_objects(obj, self.specs, self.lost),
                               "perceived state")


def with_lost_objects(state: dict, specs: Sequence[ObjectSpec], lost: set[str]) -> dict:
    """The relational state (formats.md JSON) with each lost object that perception did not
    report added as ``out(x)``: off the table as far as the robot knows, on nothing."""
    out = {"objects": list(state["objects"]), "facts": list(state["facts"]),
           "values": dict(state["values"])}
    for o in specs:
        if o.id in lost and o.id not in out["objects"]:
            out["objects"].append(o.id)
            out["facts"] += [f"block({o.id})", f"out({o.id})"]
            out["values"].update({f"size({o.id})": o.size_id, f"colour({o.id})": o.colour_id})
    out["facts"] = sorted(out["facts"])
    return out
