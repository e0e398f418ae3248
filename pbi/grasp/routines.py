"""The two motor routines the planner chooses from: grab(x) and puton(y).

``grab(x)``: AICO reach and pre-grasp of x on the internal model (by default an anytime plan,
:mod:`pbi.motion.anytime`: the arm starts on a short first window while the rest is refined;
``MotorParameters(anytime=False)`` plans in one shot) → feedback execution (Eq. 8
with the backward messages, COL and LIM active) → tactile grasp (TAC of the fingertips to y*)
→ lift (Eq. 8: the hand centre raised, the hand's grasp posture held with a slight squeeze,
the hand axis vertical, COL and LIM on).

``puton(y)``: AICO place of the held object above y (an object, or ``"t"``: a free place on the
table) → feedback execution → release (TAC → 0, then COL → 0) → retract (the hand raised).

Each returns a :class:`MotorResult`. Success is judged from the robot's own sensors: after a
grab at least two fingertips still feel the object once it is lifted; after a puton no array
feels pressure and the fingers clear the object by the margin. A failure names one reason of a
fixed set: ``unreachable`` (AICO did not converge, or the plan breaks the margin, or the arm
ended a place more than the plans' goal tolerance from its goal), ``no_contact``
(the fingers closed on nothing), ``slip`` (pressure lost while lifting or carrying: fewer than
two fingertips feel the object before the place, none at its end, where the support may already
carry an object that slid down in the grasp),
``collision`` (an array felt contact before the hand closed, or while moving without an object),
``timeout`` (the fingers touched but did not reach their target pressure in time). After any
failure the hand is opened and the arm raised: a safe posture (a puton whose place cannot be
planned, or whose motion ends away from its goal, keeps holding its object rather than drop
it).

The belief follows: grab holds x where the fingers found it (its pose in the palm), puton
releases it where the palm put it (the agent perceives again afterwards). The routines compute
kinematics on configurations of the measured joints; controllers and plans have their own.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from pbi.belief.belief import Belief
from pbi.belief.configuration import Configuration
from pbi.belief.kinematic_model import KinematicModel
from pbi.control.reach import min_jerk
from pbi.control.runner import Controller, run_controller
from pbi.control.tasks import (
    COLLISION_MARGIN_M,
    HAND_JOINT_INDICES,
    LIMIT_MARGIN_RAD,
    CollisionCost,
    EndEffectorPosition,
    JointLimitCost,
    JointVector,
    TaskVariable,
    up1,
    up2,
)
from pbi.errors import InputError
from pbi.grasp.tactile import (
    TactileParameters,
    TactileTrace,
    close_hand,
    open_fingers,
    open_hand,
)
from pbi.motion.anytime import AnytimePlan, AnytimeSettings
from pbi.motion.assessment import GOAL_TOLERANCE_M
from pbi.motion.execution import ExecutionResult, execute
from pbi.motion.plan_data import plan_figure_data
from pbi.motion.planner import Plan, plan_place, plan_reach
from pbi.motion.problems import (
    TILTED_UPRIGHT_RHO,
    lies_on_its_side,
    place_gap_m,
    support_below,
)
from pbi.robot.description import (
    FINGERTIPS,
    LIMITED_JOINTS,
    OPEN_HAND,
    SEGMENTS,
    TABLE,
    pad_site,
)
from pbi.robot.interface import CONTROL_PERIOD_S, Robot
from pbi.robot.workcell import MIN_PILE_GAP_M, PILE_REGION, in_pile_region

log = logging.getLogger(__name__)

FAILURE_REASONS = ("unreachable", "no_contact", "slip", "collision", "timeout")
#: a straight move's LIM margin stands this much inside the nearest limit distance it starts at
MOVE_LIMIT_SLACK_RAD = 0.01


@dataclass(frozen=True)
class MotorParameters:
    lift_m: float = 0.12  # how far grab raises the hand
    retract_m: float = 0.10  # how far puton raises the hand after releasing
    move_speed_m_s: float = 0.2
    set_down_extra_m: float = 0.002  # lower this much past the support's believed top
    squeeze_rad: float = 0.04  # hold posture: each finger joint this much beyond the grasp
    min_contacts: int = 2  # fingertips that must feel the object after the lift
    #: fingertips that must still feel it at the end of the place motion, where the support
    #: may already carry it (an object that slid down in the grasp on the way stands on it)
    min_contacts_placed: int = 1
    contact_threshold: float = 0.02  # tactile scalar above which a tip is in contact
    collision_threshold: float = 0.05  # a reading above this before closing is a collision
    horizon: int = 400
    #: reach and place as anytime plans (:mod:`pbi.motion.anytime`: the first window executed
    #: at once, the rest refined while the arm moves); False: the one-shot plan
    anytime: bool = True
    anytime_settings: AnytimeSettings = field(default_factory=AnytimeSettings)
    rho_upright: float = 1e6  # the hand axis kept as it starts while lifting, lowering, retracting
    #: COL's margin in the short straight moves with an object in the grasp (the lift and the
    #: set-down). Holding a small object, the distal segments stand 29 mm apart and, set down
    #: on a pile, 30 mm from the support's rim: inside the 3 cm margin, where COL (at 1e8)
    #: would work against the grip and the hand centre's 3e5.
    holding_margin_m: float = 0.01
    tactile: TactileParameters = field(default_factory=TactileParameters)


@dataclass(frozen=True)
class MotorResult:
    """What a motor routine did. ``tactile``: the tactile trace of closing (grab) or releasing
    (puton)."""

    action: str
    success: bool
    reason: str | None
    compute_s: float
    execution_s: float
    tactile: TactileTrace | None
    details: dict = field(default_factory=dict)


class _Clock:
    def __init__(self, robot: Robot) -> None:
        self.robot = robot
        self.sim0 = robot.time_s()
        self.compute = 0.0

    @property
    def executed(self) -> float:
        return self.robot.time_s() - self.sim0


def _move_hand_centre(robot: Robot, model: KinematicModel, belief: Belief, delta: ArrayLike,
                      p: MotorParameters, hold_hand: np.ndarray | None,
                      support: str | None = None, speed_m_s: float | None = None,
                      exclude: tuple[str, ...] = (),
                      margin_m: float = COLLISION_MARGIN_M) -> float:
    """Move the hand centre by ``delta`` (3,) with Eq. 8 (straight line, minimum jerk), the
    hand axis held as it starts, COL (with ``margin_m``) and LIM on; the hand's joints held at
    ``hold_hand`` if given. Returns the smallest clearance seen."""
    measured = Configuration(model, belief, robot.read_joints().q)
    start = measured.site_position("hand_centre")
    goal = start + np.asarray(delta, float)
    duration = max(0.5, float(np.linalg.norm(goal - start)) / (speed_m_s or p.move_speed_m_s))
    hand_target = measured.q[list(HAND_JOINT_INDICES)] if hold_hand is None else hold_hand
    eff = EndEffectorPosition(3e5, start)
    pairs = model.collision_pairs(belief.held_object, exclude, held_support=support)
    # LIM keeps the joints from coming nearer their limits than they start: a plan may end
    # inside LIM's margin (AICO's LIM is a soft cost; a place on a 3-high pile at x = 0.6 m
    # ends with joint 6 at 0.066 rad from its limit), and pushing a joint out of the margin at
    # 1e6 against EFF's 3e5 would move the hand at the start of a short move
    limits = JointLimitCost(model.limits, rho=1e6, indices=LIMITED_JOINTS)
    start_gap = float(limits.distances(measured.q)[list(LIMITED_JOINTS)].min())
    limits.margin_rad = float(np.clip(start_gap - MOVE_LIMIT_SLACK_RAD, 0.0, LIMIT_MARGIN_RAD))
    tasks = [
        eff,
        JointVector(nu=100.0),
        JointVector(HAND_JOINT_INDICES, 1e5, hand_target, name="hand"),
        CollisionCost(pairs, margin_m, rho=1e8),
        limits,
        *_hand_axis_held(measured, p.rho_upright),
    ]

    def move(c: Controller, k: int) -> None:
        eff.set_target(start + min_jerk((k + 1) * CONTROL_PERIOD_S / duration) * (goal - start))

    run = run_controller(robot, Controller(model, belief, tasks),
                         int(duration / CONTROL_PERIOD_S) + 30, before_step=move)
    return float(run.clearance_m.min()) if len(run.clearance_m) else np.inf


def _hand_axis_held(measured: Configuration, rho: float) -> list[TaskVariable]:
    """UP1 and UP2 with the values they have at ``measured`` as targets: a straight move keeps
    the hand axis as it starts. A place plan ends with the hand tilted by a few degrees when
    the object it holds upright is tilted in the grasp; turning the hand vertical at 1e6 in the
    set-down swung the object 3-4 cm sideways off its support before it was let go."""
    tasks: list[TaskVariable] = []
    for task in (up1(rho=rho), up2(rho=rho)):
        task.target = np.atleast_1d(task.compute(measured)[0]).astype(float)
        tasks.append(task)
    return tasks


def _release(robot: Robot, model: KinematicModel, belief: Belief) -> None:
    """The belief lets the held object go where the hand holds it at the measured joints."""
    belief.release(*Configuration(model, belief, robot.read_joints().q)
                   .held_object_placement())


def _safe_posture(robot: Robot, model: KinematicModel, belief: Belief, object_id: str | None,
                  p: MotorParameters) -> None:
    """Open the hand (release whatever it touches) and raise the arm."""
    _let_go(robot, model, belief, object_id, p)
    # the routine's object is not where it was believed (or has just been let go): the arm
    # rises without regard to that belief
    _move_hand_centre(robot, model, belief, (0.0, 0.0, p.retract_m), p, OPEN_HAND,
                      exclude=(object_id,) if object_id else ())


def let_go_if_lost(robot: Robot, model: KinematicModel, belief: Belief,
                   params: MotorParameters | None = None) -> str | None:
    """If the belief holds an object that fewer than ``min_contacts`` fingertips feel, it has
    left the hand (it slipped after the routine ended, on the way to another posture): the
    belief lets it go where the hand is and the hand opens, the arm staying where it is. Returns
    the object's id, or None when the hand still holds what the belief says (or nothing)."""
    p = params or MotorParameters()
    held = belief.held_object
    if held is None or _fingertips_in_contact(robot, p) >= p.min_contacts:
        return None
    _let_go(robot, model, belief, held, p)
    return held


def _let_go(robot: Robot, model: KinematicModel, belief: Belief, object_id: str | None,
            p: MotorParameters) -> None:
    """The belief lets go of what it holds, and the hand opens (releasing whatever it
    touches)."""
    if belief.held_object is not None:
        _release(robot, model, belief)
    open_hand(robot, model, belief, object_id, p.tactile)
    open_fingers(robot, model, belief, OPEN_HAND, p.tactile)


def _plan_and_execute(robot: Robot, clock: _Clock, details: dict,
                      planner: Callable[..., Plan | AnytimePlan], *args: Any,
                      p: MotorParameters, hand_offset: np.ndarray | None = None,
                      **kwargs: Any) -> ExecutionResult | None:
    """Plan with AICO (``planner(*args, anytime=...)``, timed as compute) and follow the plan
    with feedback; ``None`` when the plan is not usable. The plan's figures go into
    ``details``. An anytime plan's refinement runs while the arm moves: only the time before
    the first command and any wait at the switch count as compute (the refinement is computed
    first in simulation, see :mod:`pbi.motion.anytime`)."""
    t0 = time.perf_counter()
    plan = planner(*args, anytime=p.anytime_settings if p.anytime else None, **kwargs)
    elapsed = time.perf_counter() - t0
    details["plan"] = {"converged": plan.report.converged, "reason": plan.report.reason,
                       "sweeps": len(plan.result.sweeps), "time_s": round(plan.time_s, 3),
                       "min_clearance_m": round(plan.report.min_clearance_m, 4),
                       "keeps_margin": plan.report.keeps_margin,
                       "closest": list(plan.report.closest),
                       **plan_figure_data(plan)}  # the run report's Fig. 3 and 4
    if "end" in plan.problem.info:  # the end of an object lying on its side held across
        details["plan"]["end"] = plan.problem.info["end"]
    if isinstance(plan, AnytimePlan):
        tm = plan.timing
        hidden = max(0.0, tm.refine_s - tm.wait_s)  # computed while the arm moves
        clock.compute += elapsed - hidden
        details["plan"]["anytime"] = {
            "first_motion_s": round(tm.first_motion_s, 4), "refine_s": round(tm.refine_s, 4),
            "wait_s": round(tm.wait_s, 4), "switch": plan.switch, "fallback": plan.fallback}
    else:
        clock.compute += elapsed
    if not plan.report.usable:
        return None
    ex = execute(robot, plan.problem, plan.result, hand_offset=hand_offset)
    details["tracking_max_rad"] = round(ex.tracking_max_rad, 4)
    return ex


def _reach(robot: Robot, clock: _Clock, details: dict, model: KinematicModel, belief: Belief,
           q0: np.ndarray, object_id: str, lying: bool, p: MotorParameters
           ) -> ExecutionResult | None:
    """grab's reach and pre-grasp, planned and followed (None: no usable plan). An upright
    cylinder from above with the hand vertical, else, where that cannot reach its target
    (near the base), tilted; a lying one across, at the end nearer the base, else at the
    other, else tilted at the first."""

    def attempt(**how: Any) -> ExecutionResult | None:
        return _plan_and_execute(robot, clock, details, plan_reach, model, belief, q0,
                                 object_id, p.horizon, None, p=p, **how)

    def missed() -> bool:
        return "target not reached" in details["plan"]["reason"]

    if not lying:
        ex = attempt()
        if ex is None and missed():
            details["tilted"] = True
            ex = attempt(upright_rho=TILTED_UPRIGHT_RHO)
        return ex
    ex = attempt(end=0)
    if ex is not None:
        return ex
    first = details["plan"].get("end", 1)
    ex = attempt(end=-first)
    if ex is None and missed():
        details["tilted"] = True
        ex = attempt(end=first, upright_rho=TILTED_UPRIGHT_RHO)
    return ex


def carrying_squeeze(p: MotorParameters) -> np.ndarray:
    """(7,) what the hand's reference adds while it carries an object: ``squeeze_rad`` on each
    finger joint (the knuckle unchanged), so that the fingers keep pressing on it."""
    return p.squeeze_rad * np.r_[0.0, np.ones(len(HAND_JOINT_INDICES) - 1)]


def _hold_posture(hand_q: np.ndarray, p: MotorParameters) -> np.ndarray:
    """The hand's reference while it carries an object: ``hand_q`` squeezed
    (:func:`carrying_squeeze`)."""
    return hand_q + carrying_squeeze(p)


def _fingertips_in_contact(robot: Robot, p: MotorParameters) -> int:
    tips = robot.read_tactile().scalars[list(FINGERTIPS)]
    return int(np.sum(tips > p.contact_threshold))


#: where on the table a puton(t) looks for a free place first (the first), and where else it
#: tries when it stands an object up
STAND_UP_PLACES = ((0.55, 0.0), (0.45, -0.2), (0.45, 0.2), (0.62, -0.2), (0.62, 0.2))


def _table_spots(belief: Belief, held: str, standing: bool
                 ) -> list[tuple[float, float] | None]:
    """The free table places a puton(t) tries, in order: one, or, when it stands up an object
    held across (``standing``), one near each of :data:`STAND_UP_PLACES` (the horizontal hand
    and the arm need room, and where they find it depends on the place)."""
    spots: list[tuple[float, float] | None] = []
    for prefer in (STAND_UP_PLACES if standing else STAND_UP_PLACES[:1]):
        spot = free_table_spot(belief, held, prefer)
        if spot is not None and spot not in spots:
            spots.append(spot)
    return spots


#: where a puton(t) that cannot stand an object up looks for places to lay it down on its
#: side: out on the table, away from the base, where an across grasp and a stand-up work
LAY_DOWN_PLACES = ((0.5, 0.0), (0.45, -0.2), (0.45, 0.2))


def _lay_down_spots(belief: Belief, held: str) -> list[tuple[float, float]]:
    """The free table places near :data:`LAY_DOWN_PLACES` for ``held`` on its side (half its
    length from its centre in every direction)."""
    shape = belief.shape(held)
    spots: list[tuple[float, float]] = []
    for prefer in LAY_DOWN_PLACES:
        spot = free_table_spot(belief, held, prefer,
                               footprint_m=max(shape.radius_m, shape.height_m / 2))
        if spot is not None and spot not in spots:
            spots.append(spot)
    return spots


def free_table_spot(belief: Belief, held_id: str,
                    prefer: tuple[float, float] = (0.55, 0.0),
                    footprint_m: float | None = None) -> tuple[float, float] | None:
    """A free place on the table for ``held_id``: in the scene region where piles may stand,
    with the same gap to every other object as a scene file requires, nearest to ``prefer``;
    ``footprint_m``: the object's reach from its centre on the table (its radius by
    default)."""
    r = belief.shape(held_id).radius_m if footprint_m is None else footprint_m
    others = [(belief.object_pose(o.id)[0][:2], o.radius_m) for o in belief.objects
              if o.id != held_id]
    (x0, x1), (y0, y1) = PILE_REGION
    best, best_d = None, np.inf
    for x in np.arange(x0, x1 + 1e-9, 0.02):
        for y in np.arange(y0, y1 + 1e-9, 0.02):
            if in_pile_region((x, y)) and all(
                    np.hypot(x - c[0], y - c[1]) >= r + ro + MIN_PILE_GAP_M for c, ro in others):
                d = np.hypot(x - prefer[0], y - prefer[1])
                if d < best_d - 1e-12:
                    best, best_d = (float(x), float(y)), d
    return best


def _localise_in_hand(robot: Robot, measured: Configuration, object_id: str,
                      p: MotorParameters) -> float:
    """Re-estimate the grasped object's axis from the fingers that touch it, at the
    configuration of the measured joints.

    Each fingertip pad in contact touches the cylinder's side, so the axis lies one radius
    beyond the pad along its normal; the mean over the touching pads (at least two) replaces
    the believed x, y (closing may have pushed the object). Returns the shift (m).
    """
    tips = robot.read_tactile().scalars
    radius = measured.belief.shape(object_id).radius_m
    guesses = []
    for k in FINGERTIPS:
        if tips[k] > p.contact_threshold:
            site = pad_site(SEGMENTS[k])
            n = measured.site_rotation(site)[:, 0]
            guesses.append(measured.site_position(site) + n * radius)
    if len(guesses) < 2:
        return 0.0
    pos, mat = measured.object_pose(object_id)
    new = pos.copy()
    new[:2] = np.mean(guesses, axis=0)[:2]
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, mat.ravel())
    measured.belief.set_object_pose(object_id, new, quat)
    return float(np.linalg.norm(new - pos))


def grab(robot: Robot, model: KinematicModel, belief: Belief, object_id: str,
         params: MotorParameters | None = None) -> MotorResult:
    """Reach, pre-grasp, close on and lift ``object_id``."""
    p = params or MotorParameters()
    action = f"grab({object_id})"
    if object_id not in {o.id for o in belief.objects}:
        raise InputError("grab", f"unknown object id {object_id!r}")
    if belief.held_object is not None:
        raise InputError("grab", f"the hand already holds {belief.held_object!r}")
    clock = _Clock(robot)
    details: dict = {}

    def fail(reason: str, trace: TactileTrace | None = None) -> MotorResult:
        log.info("%s failed: %s", action, reason)
        _safe_posture(robot, model, belief, object_id, p)
        return MotorResult(action, False, reason, clock.compute, clock.executed, trace, details)

    q0 = robot.read_joints().q
    lying = lies_on_its_side(Configuration(model, belief, q0), object_id)
    details["lying"] = lying
    ex = _reach(robot, clock, details, model, belief, q0, object_id, lying, p)
    if ex is None:
        return fail("unreachable")
    if robot.read_tactile().scalars.max() > p.collision_threshold:
        return fail("collision")
    closed = close_hand(robot, model, belief, object_id, p.tactile)
    details["close"] = closed.reason
    if closed.reason == "no_contact":
        return fail("no_contact", closed.trace)
    if not closed.reached:
        return fail("timeout", closed.trace)
    measured = Configuration(model, belief, robot.read_joints().q)
    support = support_below(measured, object_id)
    if not lying:  # the pads locate an upright axis (a lying one is held where it was seen)
        details["in_hand_shift_m"] = round(_localise_in_hand(robot, measured, object_id, p), 4)
    # the grasp holds the object where the fingers found it
    belief.hold(Configuration(model, belief, measured.q).grasp(object_id))
    hold = _hold_posture(measured.q[list(HAND_JOINT_INDICES)], p)
    _move_hand_centre(robot, model, belief, (0.0, 0.0, p.lift_m), p, hold, support=support,
                      margin_m=p.holding_margin_m)
    contacts = _fingertips_in_contact(robot, p)
    details["contacts_after_lift"] = contacts
    if contacts < p.min_contacts:
        return fail("slip", closed.trace)
    return MotorResult(action, True, None, clock.compute, clock.executed, closed.trace, details)


def puton(robot: Robot, model: KinematicModel, belief: Belief, target_id: str,
          params: MotorParameters | None = None) -> MotorResult:
    """Place the held object on ``target_id`` (an object, or "t" for the table), release it and
    retract the hand."""
    p = params or MotorParameters()
    action = f"puton({target_id})"
    held = belief.held_object
    if held is None:
        raise InputError("puton", "the hand holds nothing (grab an object first)")
    clock = _Clock(robot)
    details: dict = {"held": held}

    def fail(reason: str, trace: TactileTrace | None = None) -> MotorResult:
        log.info("%s failed: %s", action, reason)
        if reason == "unreachable":  # still holding it: keep it and stay clear
            hold = robot.read_joints().q[list(HAND_JOINT_INDICES)]
            _move_hand_centre(robot, model, belief, (0.0, 0.0, 0.02), p, hold)
        else:
            _safe_posture(robot, model, belief, held, p)
        return MotorResult(action, False, reason, clock.compute, clock.executed, trace, details)

    if _fingertips_in_contact(robot, p) < p.min_contacts:
        return fail("slip")
    q0 = robot.read_joints().q
    start = Configuration(model, belief, q0)
    standing = lies_on_its_side(start, held)
    spots = _table_spots(belief, held, standing) if target_id == TABLE else [None]
    attempts = [(spot, False) for spot in spots]
    if target_id == TABLE and standing:
        # no stand-up place found: put it down on its side, farther out, where the next
        # across grasp and stand-up find room
        attempts += [(spot, True) for spot in _lay_down_spots(belief, held)]
    if not attempts:
        return fail("unreachable")
    ex = None
    for spot, lay_down in attempts:
        if spot is not None:
            details["table_xy"] = [round(v, 3) for v in spot]
        # planned at the measured grip; executed with the carrying squeeze on the hand's
        # reference
        ex = _plan_and_execute(robot, clock, details, plan_place, model, belief, q0, held,
                               target_id, p.horizon, None, spot, p=p,
                               hand_offset=carrying_squeeze(p), lay_down=lay_down)
        if ex is not None:
            details["laid_down"] = lay_down
            break
    if ex is None:
        return fail("unreachable")
    details["place_error_m"] = round(ex.final_error_m, 4)
    details["contacts_placed"] = _fingertips_in_contact(robot, p)
    if ex.final_error_m > GOAL_TOLERANCE_M:
        # the arm did not follow the plan to its end (in the agent's campaigns, every such
        # place, 3-8 cm off, let the object fall beside its support): keep it, if the hand
        # still holds it
        return fail("unreachable" if details["contacts_placed"] >= p.min_contacts else "slip")
    if details["contacts_placed"] < p.min_contacts_placed:
        return fail("slip")
    # set it down: the plan ends the place's gap above the support; lower the rest of the way
    hold = _hold_posture(robot.read_joints().q[list(HAND_JOINT_INDICES)], p)
    gap = place_gap_m(start, held)
    _move_hand_centre(robot, model, belief, (0.0, 0.0, -(gap + p.set_down_extra_m)), p,
                      hold, support=target_id if target_id != TABLE else "table",
                      speed_m_s=0.03, margin_m=p.holding_margin_m)
    _release(robot, model, belief)
    opened = open_hand(robot, model, belief, held, p.tactile)
    details["released"], details["clear"] = opened.released, opened.clear
    _move_hand_centre(robot, model, belief, (0.0, 0.0, p.retract_m), p, None)
    if robot.read_tactile().scalars.max() > p.collision_threshold:
        return MotorResult(action, False, "collision", clock.compute, clock.executed,
                           opened.trace, details)
    if not opened.released:
        return MotorResult(action, False, "timeout", clock.compute, clock.executed,
                           opened.trace, details)
    return MotorResult(action, True, None, clock.compute, clock.executed, opened.trace, details)
