"""The simulation executor: abstract actions carried out by the simulated robot.

``reset(scene)`` builds a :class:`~pbi.world.sim_robot.SimRobot` for the scene (the arm starts
in perception's view posture), enrolls the scene's objects for stereo perception and observes.
``act(grab(x) | puton(y))`` moves the arm to the home posture, runs the motor routine
(:func:`pbi.grasp.routines.grab` / :func:`~pbi.grasp.routines.puton`) with the robot's internal
model as belief, returns to the view posture and observes again.

Observing: ``frames`` stereo frames at the camera's rate are perceived and fused
(:func:`pbi.perception.fusion.fuse`), kept in a :class:`~pbi.perception.fusion.PerceptionMemory`
(objects hidden now keep their last estimate; the object in hand is forgotten, so that after a
slip it is not remembered on its old pile), written into the internal model (objects not in
hand), and abstracted to a relational state with the tactile scalars and the internal model's
fingertip positions (:func:`pbi.symbols.abstraction.relational_state`). Only the robot interface
is used — joints, tactile, stereo images.

An action the hand cannot begin — grab while the internal model holds an object, puton with
an empty hand — is not attempted: the robot stays still, the report says ``not_attempted`` and
the state is observed again (experience collection takes such actions on purpose).

``ground_truth=True`` abstracts the simulator's true object poses instead of perception
(``debug_ground_truth_poses``): **for debugging only**; it says so in every report.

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

import mujoco
import numpy as np

from pbi.robot.interface import CommandError
from pbi.symbols.literal import Atom
from pbi.symbols.state import State
from pbi.world import robot_model as rm
from pbi.world.scene import Scene

log = logging.getLogger(__name__)


def _quat_z_to(axis: np.ndarray) -> tuple[float, float, float, float]:
    """A unit quaternion (w, x, y, z) turning the z axis onto ``axis`` (a cylinder's axis has
    no sign: the upward one is taken)."""
    a = np.asarray(axis, float)
    q = np.empty(4)
    mujoco.mju_quatZ2Vec(q, -a if a[2] < 0 else a)
    return tuple(float(v) for v in q)


def check_dependencies(ground_truth: bool = False) -> None:
    """Raise a :class:`~pbi.errors.PbiError` naming the layers the executor needs but lacks."""
    import importlib.util

    from pbi.errors import PbiError

    needed = ["pbi.symbols.abstraction", "pbi.grasp.routines"]
    if not ground_truth:
        needed += ["pbi.perception.perceiver", "pbi.perception.fusion"]
    missing = [m for m in needed if importlib.util.find_spec(m) is None]
    if missing:
        raise PbiError(f"the simulation executor needs {', '.join(missing)}, which this "
                       "installation lacks")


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


class SimExecutor:
    """grab/puton on the simulated robot, states from perception (see the module docstring)."""

    def __init__(self, seed: int = 0, ground_truth: bool = False, video: bool = False,
                 frames: int = 2, move_s: float = 2.0, config=None):
        check_dependencies(ground_truth)
        self.seed = seed
        self.ground_truth = ground_truth
        self.video = video
        self.frames = frames
        self.move_s = move_s
        self.config = config
        self.robot = None
        self.recorder = None
        self.report: dict = {}
        self._enroll_cache: dict = {}

    # ------------------------------------------------------------------ protocol
    def reset(self, scene: Scene) -> State:
        from pbi.belief.internal_model import InternalModel, ObjectShape
        from pbi.perception.fusion import VIEW_POSTURE_Q, PerceptionMemory
        from pbi.world.sim_robot import SimConfig, SimRobot
        from pbi.world.video import VideoRecorder

        self.close()
        self.scene = scene
        base = self.config or SimConfig()
        cfg = SimConfig(**{**base.__dict__, "initial_q": tuple(VIEW_POSTURE_Q)})
        self.robot = SimRobot(scene, cfg, seed=self.seed)
        self.view_q = np.array(VIEW_POSTURE_Q, float)
        self.belief = InternalModel([ObjectShape(o.id, o.radius_m, o.height_m)
                                     for o in scene.objects])
        self.memory = PerceptionMemory()
        self.lost: set[str] = set()  # dropped by a slip and not seen since
        self.perception = None
        if not self.ground_truth:
            from pbi.perception.enrollment import enroll
            from pbi.perception.perceiver import StereoPerception

            self.perception = StereoPerception(enroll(scene.objects, cache=self._enroll_cache))
        if self.video:
            self.recorder = VideoRecorder()
            self.robot.step_callbacks.append(self.recorder)
        t0 = time.perf_counter()
        state = self._observe()
        self.report = {"executor": self._name(), "perceive_s": time.perf_counter() - t0}
        return state

    def act(self, action: Atom) -> State:
        from pbi.grasp.routines import grab, puton

        if self.robot is None:
            raise RuntimeError("act() before reset()")
        if action.name not in ("grab", "puton") or len(action.args) != 1:
            raise ValueError(f"the robot knows grab(x) and puton(y), not {action}")
        t_sim0 = self.robot.time_s()
        held = self.belief.held_object
        if (action.name == "grab") == (held is not None):
            # grab while holding, or puton with an empty hand: the robot does not move
            why = f"the hand holds {held}" if held else "the hand holds nothing"
            t0 = time.perf_counter()
            state = self._observe()
            self.report = {"executor": self._name(), "action": str(action), "success": False,
                           "reason": None, "not_attempted": why, "compute_s": 0.0,
                           "execution_s": 0.0, "perceive_s": time.perf_counter() - t0,
                           "sim_s": self.robot.time_s() - t_sim0}
            return state
        self._move_to(np.array(rm.HOME_Q, float))
        routine = grab if action.name == "grab" else puton
        try:
            result = routine(self.robot, self.belief, action.args[0])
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
        self.report = {"executor": self._name(), **motor, "perceive_s":
                       time.perf_counter() - t0, "sim_s": self.robot.time_s() - t_sim0}
        return state

    def save_video(self, path):
        if self.recorder is None or not self.recorder.frames:
            return None
        return self.recorder.save(path)

    def close(self) -> None:
        if self.robot is not None:
            self.robot.close()
            self.robot = None

    # ------------------------------------------------------------------ helpers
    def _name(self) -> str:
        return "sim-ground-truth (debugging only)" if self.ground_truth else "sim"

    def _move_to(self, q_target: np.ndarray) -> None:
        """Move the arm to ``q_target[:7]``, the hand held still: an AICO plan on the internal
        model (COL and LIM, a held object included) followed with feedback; when no plan keeps
        the margin (the arm starts inside it), a min-jerk joint-space move."""
        from pbi.motion.execution import execute
        from pbi.motion.planner import plan_posture

        robot = self.robot
        q = robot.read_joints().q
        q1 = np.asarray(q_target, float)[:7]
        if np.max(np.abs(q1 - q[:7])) < 1e-3:
            return
        plan = plan_posture(self.belief, q, q1, max(int(round(self.move_s / 0.01)), 1))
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
        from pbi.symbols.abstraction import (
            ObjectBelief,
            beliefs,
            fingertip_positions,
            relational_state,
        )

        robot = self.robot
        joints = robot.read_joints()
        self.belief.set_q(joints.q)
        held = self.belief.held_object
        if self.ground_truth:
            truth = robot.debug_ground_truth_poses()
            objs = [ObjectBelief(o.id, truth[o.id][0], truth[o.id][1][:, 2], o.radius_m,
                                 o.height_m, o.size_id, o.colour_id) for o in self.scene.objects]
        else:
            from pbi.perception.fusion import fuse

            percepts = []
            period_steps = int(round(1.0 / robot.config.camera_rate_hz / 0.01)) + 1
            for k in range(self.frames):
                if k:
                    for _ in range(period_steps):
                        robot.step()
                percepts.append(self.perception.perceive(robot.capture_stereo()))
            if held is not None:  # its remembered pose is where it stood before the grasp
                self.memory.forget(held)
            estimates = self.memory.update(fuse(percepts), robot.time_s())
            estimates = [e for e in estimates if e.id != held]
            self.lost -= {e.id for e in estimates}  # seen again
            objs = [o for o in beliefs(self.scene.objects, estimates, self.belief)
                    if o.id not in self.lost]
        for o in objs:
            if o.id != held:
                self.belief.set_object_pose(o.id, np.asarray(o.position, float),
                                            _quat_z_to(o.axis))
        tactile = robot.read_tactile()
        obj = relational_state(objs, tactile.scalars, fingertip_positions(self.belief))
        return State.from_json(with_lost_objects(obj, self.scene.objects, self.lost),
                               "perceived state")


def with_lost_objects(state: dict, specs, lost: set[str]) -> dict:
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
