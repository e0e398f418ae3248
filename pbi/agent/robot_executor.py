"""The robot executor: abstract actions carried out by a robot, states from what it perceives.

:class:`RobotExecutor` drives any :class:`~pbi.robot.interface.Robot` (the simulated one, or a
real driver). ``observe()`` perceives the table; ``act(grab(x) | puton(y))`` moves the arm to
the home posture, runs the motor routine (:func:`pbi.grasp.routines.grab` /
:func:`~pbi.grasp.routines.puton`) with the robot's internal model as belief, returns to the
view posture — with an object in the hand to the home posture, which keeps it over the table —
and observes again.

Observing: the stereo rig's pan-tilt unit turns to a view (:data:`pbi.robot.workcell.VIEWS`)
and waits for a frame taken after it stopped; ``frames`` stereo frames at the camera's rate are
perceived and fused (:func:`pbi.perception.fusion.fuse`) and taken into the object memory
(:class:`~pbi.perception.memory.ObjectMemory`: Kalman updates, misses in view, growing
uncertainty of unseen objects, the held object following the hand, objects set down where the
hand put them, objects lost by a slip searched for). The tracks are written into the internal
model and turned into a relational belief with the tactile scalars
(:func:`pbi.symbols.belief_state.belief_state`): marginals of on/upright/inhand and
hypothesised hidden support, formats.md's ``beliefs``/``presence``. The state an observation
returns is that belief's most probable state (:func:`~pbi.symbols.belief_state.map_state`);
the whole belief is ``relational`` and is in the report (``belief``). ``look(view)`` observes
from another view without moving the arm (the arm stays in the view posture, out of every
view, or, holding an object, at the home posture, where the memory counts the arm's parts as
occluders: a track they hide is not missed); after an action the state is observed from
the view that shows the action's place best. A lost object that no view has shown since it
was lost is ``out`` (off the table as far as the robot knows). Only the robot interface is
used — joints, tactile, pan-tilt readings, stereo images. Where the object estimates come
from is an :class:`ObjectSource`: :class:`StereoObjects` by default; the simulation harness
can put the simulator's truth there, for debugging only (:mod:`pbi.sim.executor`).

An action the hand cannot begin — grab while the internal model holds an object, puton with
an empty hand — is not attempted: the robot stays still, the report says ``not_attempted`` and
the state is observed again (experience collection takes such actions on purpose).

**A look before a place** (``look_before_place``, on by default): before puton(y) onto an
object the rig turns to the view that shows y's place best and observes, so that the place is
planned onto where y stands now, not where it stood at the last observation (a pile pushed or
toppled since: the object came down on the old place's edge and fell). If y is no longer
located, or something now stands on it, the puton is not attempted. The report's ``check``
gives the view, how far y's believed position moved and the look's times.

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
from typing import Any, Protocol

import mujoco
import numpy as np

from pbi.belief.belief import Belief, ObjectShape
from pbi.belief.configuration import Configuration
from pbi.belief.kinematic_model import KinematicModel
from pbi.control.reach import min_jerk
from pbi.control.runner import trajectory_clearance
from pbi.grasp.routines import (
    MotorParameters,
    MotorResult,
    carrying_squeeze,
    grab,
    let_go_if_lost,
    puton,
)
from pbi.motion.assessment import PlanReport
from pbi.motion.execution import execute
from pbi.motion.planner import plan_posture
from pbi.perception.fusion import FusedEstimate, fuse
from pbi.perception.memory import ObjectMemory, Occluder
from pbi.perception.perceiver import StereoPerception
from pbi.perception.visibility import views_showing
from pbi.robot.description import HOME_Q, TABLE, VIEW_POSTURE_Q
from pbi.robot.interface import CONTROL_PERIOD_S, CommandError, Robot, StereoCalibration
from pbi.robot.objects import ObjectSpec
from pbi.robot.workcell import VIEWS, PanTiltUnit, StereoRig
from pbi.symbols.belief_state import RelationalBelief, belief_state, map_state
from pbi.symbols.literal import Atom
from pbi.symbols.state import State

log = logging.getLogger(__name__)

#: the least clearance (on the internal model, every collision pair) of a posture plan that is
#: followed although it misses the margin; below it the arm moves in joint space
POSTURE_CLEARANCE_FLOOR_M = 0.01
#: the arm is at a posture when every joint is within this of it, rad: a move to it is not
#: made (the routines plan from the joints read). The feedback ends a move to the home posture
#: a few milliradians off, and a 2 s move back to it held a grabbed object still above the
#: table's near edge before its place
POSTURE_TOLERANCE_RAD = 0.02


def _quat_z_to(axis: np.ndarray) -> tuple[float, ...]:
    """A unit quaternion (w, x, y, z) turning the z axis onto ``axis`` (a cylinder's axis has
    no sign: the upward one is taken)."""
    a = np.asarray(axis, float)
    q = np.empty(4)
    mujoco.mju_quatZ2Vec(q, -a if a[2] < 0 else a)
    return tuple(float(v) for v in q)


def _jsonable(obj: Any) -> Any:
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


def posture_plan_followable(report: PlanReport) -> bool:
    """Whether a plan to a posture is followed: usable, or it keeps
    :data:`POSTURE_CLEARANCE_FLOOR_M` on every collision pair, wherever it ends. A plan that
    keeps clear by less than the margin (the hand starts near the object it has just set
    down), or one that ends short of the posture (AICO used all its sweeps), still beats the
    joint-space move, which looks at nothing: the postures only take the arm out of the
    cameras' way and to a common start."""
    return report.usable or report.min_clearance_m >= POSTURE_CLEARANCE_FLOOR_M


def min_jerk_path(q0: np.ndarray, q1: np.ndarray, steps: int) -> np.ndarray:
    """(steps, len(q0)): the joint-space minimum-jerk path from q0 to q1, its slices 1..steps."""
    s = np.array([min_jerk(k / steps) for k in range(1, steps + 1)])[:, None]
    return q0 + (q1 - q0) * s


def joint_path_clear(model: KinematicModel, belief: Belief, q_rows: np.ndarray) -> bool:
    """Whether the joint configurations ``q_rows`` (N, 14) of a move come no nearer anything
    (every collision pair, a held object's included, on the internal model) than
    :data:`POSTURE_CLEARANCE_FLOOR_M`, or than 2 mm less than the first row's clearance where
    that is smaller (a move may start near what the hand has just let go)."""
    pairs = model.collision_pairs(belief.held_object)
    start = trajectory_clearance(model, belief, q_rows[:1], pairs)
    floor = min(POSTURE_CLEARANCE_FLOOR_M, start - 0.002)
    return trajectory_clearance(model, belief, q_rows[1:], pairs) >= floor


class ObjectSource(Protocol):
    """Where an executor's object estimates come from."""

    def observe(self, robot: Robot) -> tuple[tuple[FusedEstimate, ...], StereoCalibration]:
        """The estimates of the objects shown now, and the view's calibration."""
        ...


class StereoObjects:
    """Objects from stereo perception: ``frames`` frames fused."""

    def __init__(self, specs: Sequence[ObjectSpec], perception: StereoPerception,
                 frames: int = 2) -> None:
        self.specs = tuple(specs)
        self.perception = perception
        self.frames = frames

    def observe(self, robot: Robot) -> tuple[tuple[FusedEstimate, ...], StereoCalibration]:
        percepts = []
        period_steps = int(round(robot.camera_period_s / CONTROL_PERIOD_S)) + 1
        frame = None
        for k in range(self.frames):
            if k:
                for _ in range(period_steps):
                    robot.step()
            frame = robot.capture_stereo()
            percepts.append(self.perception.perceive(frame))
        assert frame is not None
        return fuse(percepts), frame.calibration


class RobotExecutor:
    """grab/puton on a robot, states from an object source (see the module docstring)."""

    def __init__(self, robot: Robot, specs: Sequence[ObjectSpec], source: ObjectSource,
                 move_s: float = 2.0, name: str = "robot",
                 views: dict[str, tuple[float, float]] | None = None,
                 rig: StereoRig | None = None, ptu: PanTiltUnit | None = None,
                 look_before_place: bool = True) -> None:
        self.robot = robot
        self.look_before_place = look_before_place
        self.specs = tuple(specs)
        self.source = source
        self.move_s = move_s
        self.name = name
        self.view_q = np.array(VIEW_POSTURE_Q, float)
        shapes = [ObjectShape(o.id, o.radius_m, o.height_m) for o in self.specs]
        self.model = KinematicModel(shapes)
        m = self.model.mj_model
        #: the geoms that move with the robot's joints (not the believed objects)
        self._arm_geoms = [g for g in range(m.ngeom) if int(m.body_weldid[m.geom_bodyid[g]]) != 0
                           and int(m.body_mocapid[m.geom_bodyid[g]]) < 0]
        self.belief = Belief(shapes)
        #: the joints read at the last observation (the home posture before any)
        self.measured_q = np.array(HOME_Q, float)
        self.memory = ObjectMemory(self.specs)
        self.rig = rig or StereoRig()
        self.ptu = ptu or PanTiltUnit()
        #: the pan-tilt unit's views (name -> (pan, tilt)) and their calibrations
        self.views = dict(views or VIEWS)
        self.view_calibrations = {k: self.ptu.calibration(self.rig, v)
                                  for k, v in self.views.items()}
        self.view = next(iter(self.views))
        #: views observed from since the last action
        self.looked: set[str] = set()
        #: objects dropped by a slip -> the views observed from since; gone: lost everywhere
        self.searching: dict[str, set[str]] = {}
        self.gone: set[str] = set()
        self.relational: RelationalBelief | None = None
        self.report: dict = {}
        #: the motor routine's result of the last action (None when none ran), for recording
        self.last_result: MotorResult | None = None

    @property
    def lost(self) -> set[str]:
        """Objects dropped by a slip and not seen since."""
        return set(self.searching) | self.gone

    def observe(self) -> State:
        """Perceive the table from the current view (the arm where it is); the state."""
        t0, sim0 = time.perf_counter(), self.robot.time_s()
        state = self._observe()
        self.report = {"executor": self.name, "view": self.view,
                       "perceive_s": time.perf_counter() - t0,
                       "sim_s": self.robot.time_s() - sim0, **self._belief_report()}
        return state

    def look(self, view: str) -> State:
        """Turn the stereo rig to ``view`` and observe from there (the arm stays)."""
        if view not in self.views:
            raise ValueError(f"unknown view {view!r}; views: {', '.join(self.views)}")
        t0, sim0 = time.perf_counter(), self.robot.time_s()
        self._turn_to(view)
        t1 = time.perf_counter()
        state = self._observe()
        self.report = {"executor": self.name, "look": view, "view": view,
                       "perceive_s": time.perf_counter() - t1,
                       "look_s": time.perf_counter() - t0,
                       "sim_s": self.robot.time_s() - sim0, **self._belief_report()}
        return state

    def act(self, action: Atom) -> State:
        """Carry out grab(x) or puton(y) and return the state observed afterwards."""
        if action.name not in ("grab", "puton") or len(action.args) != 1:
            raise ValueError(f"the robot knows grab(x) and puton(y), not {action}")
        t_sim0 = self.robot.time_s()
        self.last_result = None
        held = self.belief.held_object
        place = self._place_of(action.args[0])  # where it stands before the action
        target = action.args[0]
        why = None
        if (action.name == "grab") == (held is not None):
            # grab while holding, or puton with an empty hand: the robot does not move
            why = f"the hand holds {held}" if held else "the hand holds nothing"
        elif target not in self.memory.specs and not (action.name == "puton" and target == TABLE):
            # a hypothesised object (a support the camera did not see): nothing to move to
            why = f"{target} is not an object the robot knows"
        check: dict | None = None
        checked: State | None = None  # the state the check observed
        if why is None and action.name == "puton" and target != TABLE and self.look_before_place:
            check, why, checked = self._check_target(target)
            place = self._place_of(target)
        if why is not None:
            t0 = time.perf_counter()
            state = self._observe() if checked is None else checked
            self.report = {"executor": self.name, "action": str(action), "success": False,
                           "reason": None, "not_attempted": why, "compute_s": 0.0,
                           "execution_s": 0.0,
                           "perceive_s": time.perf_counter() - t0 if check is None else check["s"],
                           "sim_s": self.robot.time_s() - t_sim0, "view": self.view,
                           **({"check": check} if check else {}), **self._belief_report()}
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
        obstacle = self._obstacle(motor, {action.args[0], held})
        if obstacle is not None:
            motor["obstacle"] = obstacle
        now = self.robot.time_s()
        moved = held if held is not None else action.args[0]
        if action.name == "grab" and motor.get("reason") == "no_contact":
            self.memory.felt_nothing(action.args[0], now)  # not where it was believed
        if not motor["success"] and motor["reason"] == "slip":
            # the object left the hand somewhere unknown: no belief of its pose survives
            self.memory.lose(moved, now)
            self.searching[moved] = set()
            self.gone.discard(moved)
        elif action.name == "puton" and self.belief.held_object is None and held is not None:
            pos, mat = self.measured().object_pose(held)  # where the hand let it go
            self.memory.placed(held, pos, mat[:, 2], now)
            place = pos
        self.looked = set()
        # an object in the hand waits over the table, at the home posture: behind the base, at
        # the view posture, the arm would carry it over the floor twice (a slip on the way
        # back to the place dropped it off the table or by the table's near edge)
        self._move_to(self.view_q if self.belief.held_object is None else np.array(HOME_Q))
        lost = let_go_if_lost(self.robot, self.model, self.belief)
        if lost is not None:
            # it left the hand after the routine: searched for, as after a slip
            log.warning("%s: %s left the hand on the way to the posture", action, lost)
            motor["lost_after"] = lost
            self.memory.lose(lost, self.robot.time_s())
            self.searching[lost] = set()
            self.gone.discard(lost)
        t_look0 = time.perf_counter()
        self._turn_to(self._best_view(place))
        t0 = time.perf_counter()
        state = self._observe()
        if check is not None:
            motor["check"] = check
        self.report = {"executor": self.name, **motor, "view": self.view,
                       "turn_s": t0 - t_look0, "perceive_s": time.perf_counter() - t0,
                       "sim_s": self.robot.time_s() - t_sim0, **self._belief_report()}
        return state

    def _obstacle(self, motor: dict, involved: set[str | None]) -> str | None:
        """The object a routine's plan, rejected for coming within the collision margin, came
        closest to (the pair at its smallest clearance, named in its report), other than the
        ones ``involved`` (the target, the held object), else None."""
        plan = motor.get("details", {}).get("plan", {})
        if motor.get("reason") != "unreachable" or plan.get("keeps_margin", True):
            return None
        names = [self.model.object_of_geom(n) for n in plan.get("closest", ())]
        return next((o for o in names if o is not None and o not in involved), None)

    def measured(self) -> Configuration:
        """The internal model at the joints of the last observation, with the belief as it is
        now (the held object where the hand holds it)."""
        return Configuration(self.model, self.belief, self.measured_q)

    # ------------------------------------------------------------------ helpers
    def _check_target(self, target: str) -> tuple[dict, str | None, State]:
        """Observe ``target``'s place before a puton onto it (module docstring): the check's
        report, why the puton is not attempted (None: it is) and the state observed."""
        t0, sim0 = time.perf_counter(), self.robot.time_s()
        before = self._place_of(target)
        self._turn_to(self._best_view(before))
        state = self._observe()
        after = self._place_of(target)
        check = {"view": self.view, "s": round(time.perf_counter() - t0, 4),
                 "sim_s": round(self.robot.time_s() - sim0, 4)}
        if before is not None and after is not None:
            check["moved_m"] = round(float(np.linalg.norm(after - before)), 4)
        held = self.belief.held_object
        on_it = sorted(str(a.args[0]) for a in state.facts
                       if a.name == "on" and a.args[1] == target and a.args[0] != held)
        if after is None:
            return check, f"{target} is not where it was seen, and not seen elsewhere", state
        if on_it:
            return check, f"{', '.join(on_it)} now stands on {target}", state
        return check, None, state

    def _place_of(self, object_id: str) -> np.ndarray | None:
        """Where an action happens: the believed position of its object (None: unknown)."""
        if object_id not in self.memory.specs:
            return None
        t = self.memory.track(object_id)
        return None if t.position is None else np.asarray(t.position, float)

    def _best_view(self, place: np.ndarray | None) -> str:
        """The view that shows ``place`` (a pile's position) best, from its foot to the
        highest pile; the current view when none does or the place is unknown."""
        if place is None:
            return self.view
        top = 0.3
        pos = (float(place[0]), float(place[1]), top / 2)
        shown = views_showing(self.view_calibrations, 0.04, top, pos, min_fraction=0.9)
        return shown[0] if shown else self.view

    def _turn_to(self, view: str, timeout_s: float = 5.0) -> None:
        """Turn the pan-tilt unit to ``view``, wait until its reading has stopped there, and
        for a camera frame begun after that."""
        robot = self.robot
        target = np.asarray(self.views[view], float)
        self.view = view
        r = robot.read_ptu()
        if not r.moving and np.allclose(r.angles, target, atol=1e-3):
            return
        robot.send_ptu_positions(target)
        t_end = robot.time_s() + timeout_s
        while robot.time_s() < t_end:
            robot.step()
            r = robot.read_ptu()
            if not r.moving and np.allclose(r.angles, target, atol=1e-3):
                break
        else:
            log.warning("the pan-tilt unit did not reach view %s within %.1f s", view, timeout_s)
        for _ in range(int(round(robot.camera_period_s / CONTROL_PERIOD_S)) + 1):
            robot.step()  # the next frame is taken after the unit stopped

    def _belief_report(self) -> dict:
        rel = self.relational
        if rel is None:
            return {}
        return {"belief": rel.json, "unsupported": list(rel.unsupported),
                "tracks": dict(self.memory.summary())}

    def _move_to(self, q_target: np.ndarray) -> None:
        """Move the arm to ``q_target[:7]``, the hand held still: an AICO plan on the internal
        model (COL and LIM, a held object included) followed with feedback; when no plan keeps
        the margin (the arm starts inside it) or reaches the posture it is still followed while
        it keeps :data:`POSTURE_CLEARANCE_FLOOR_M`; only below that, a min-jerk joint-space
        move, and only if that keeps clear (:func:`joint_path_clear`): otherwise the arm stays
        where it is."""
        robot = self.robot
        q = robot.read_joints().q
        q1 = np.asarray(q_target, float)[:7]
        if np.max(np.abs(q1 - q[:7])) < POSTURE_TOLERANCE_RAD:
            return
        plan = plan_posture(self.model, self.belief, q, q1,
                            max(int(round(self.move_s / 0.01)), 1))
        report = plan.report
        if posture_plan_followable(report):
            if not report.usable:
                log.info("posture plan kept %.3f m of clearance, below the margin: followed",
                         report.min_clearance_m)
            # an object in the hand is carried in the squeezing grip, as grab and puton carry it
            squeeze = (carrying_squeeze(MotorParameters())
                       if self.belief.held_object is not None else None)
            execute(robot, plan.problem, plan.result, settle_steps=30, hand_offset=squeeze)
            return
        steps = max(int(round(self.move_s / 0.01)), 1)
        path = min_jerk_path(q[:7], q1, steps)
        if not joint_path_clear(self.model, self.belief,
                                np.vstack([q, np.c_[path, np.tile(q[7:], (steps, 1))]])):
            # a straight move in joint space would sweep the arm (or what it holds) through
            # an object: better not to move than to knock a pile over
            log.warning("no collision-free plan to the posture (%s), and the joint-space move "
                        "would collide: the arm stays", report.reason)
            return
        log.warning("no collision-free plan to the posture (%s): moving in joint space",
                    report.reason)
        robot.send_hand_velocities(np.zeros(7))
        for row in path:
            robot.send_arm_positions(row)
            robot.step()
        for _ in range(30):  # let the servos settle
            robot.step()

    def _observe(self) -> State:
        robot = self.robot
        joints = robot.read_joints()
        self.measured_q = np.array(joints.q, float)
        held = self.belief.held_object
        fused, cal = self.source.observe(robot)
        now = robot.time_s()
        measured = self.measured()
        if held is not None:  # it follows the hand (and hides what is behind it)
            pos, mat = measured.object_pose(held)
            self.memory.held(held, pos, mat[:, 2], now)
        self.memory.update(fused, cal, now, exclude=() if held is None else (held,),
                           occluders=self._robot_occluders(measured))
        self.looked.add(self.view)
        for oid in list(self.searching):
            if self.memory.track(oid).located:
                del self.searching[oid]
            else:
                self.searching[oid].add(self.view)
                if self.searching[oid] >= set(self.views):
                    del self.searching[oid]
                    self.gone.add(oid)
        self.gone = {o for o in self.gone if not self.memory.track(o).located}
        tracks = {t.id: t for t in self.memory.tracks}
        tactile = robot.read_tactile()
        rel = belief_state(self.specs, tracks, held, tactile.scalars, self.gone)
        self.relational = rel
        self._sync_internal_model(rel, held)
        return State.from_json(map_state(rel.json), "perceived state")

    def _robot_occluders(self, c: Configuration) -> list[tuple[Occluder, np.ndarray]]:
        """The robot's moving parts at configuration ``c``, each as the upright cylinder
        around its bounding sphere: what of the arm may hide an object from the camera."""
        m = self.model.mj_model
        return [(Occluder(float(m.geom_rbound[g]), 2.0 * float(m.geom_rbound[g])),
                 c.data.geom_xpos[g].copy()) for g in self._arm_geoms]

    def _sync_internal_model(self, rel: RelationalBelief, held: str | None) -> None:
        """The internal model takes every located track (not the held object, which follows
        the hand) and the hidden known supports of probability at least 1/2; objects without
        a pose leave it (no phantom obstacles)."""
        placed: dict[str, np.ndarray] = {}
        for h in rel.hypotheses:
            if h.known and h.probability >= 0.5:
                for oid, pos in zip(h.objects, h.positions, strict=True):
                    placed[oid] = pos
        for t in self.memory.tracks:
            if t.id == held:
                continue
            if t.located:
                position, _, axis = t.pose
                self.belief.set_object_pose(t.id, np.asarray(position, float), _quat_z_to(axis))
            elif t.id in placed:
                self.belief.set_object_pose(t.id, placed[t.id])
            else:
                self.belief.set_object_pose(t.id, (0.0, 0.0, -5.0))


