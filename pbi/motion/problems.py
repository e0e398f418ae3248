"""The problems pbi plans, built from task variables: reach/pre-grasp, place, posture moves.

Both use T = 400 slices of tau = 0.01 s (4 s) and the phase-space model of Eq. 8.

Reach and pre-grasp of object o (radius r, centre c):
- COL (norm form) over all collision pairs *including* o, margin 0.03 m, all along: the
  fingers end up wrapped around o at about the margin, the pre-grasp;
- LIM all along (all joints but the knuckle, whose lower limit is the parallel grip);
- at the end (the last slice): EFF at c + 2 cm (:data:`GRIP_ABOVE_CENTRE_M`); zero joint
  velocity; the three fingertip pads aligned around the object (their normals sum to zero);
  the hand axis vertical (UP1 = UP2 = 0, a top grasp); the knuckle at 60 degrees (the centric
  grip); each fingertip at the object's radius + margin +
  the finger's half thickness + 3 mm from its axis, at the grip height (the fingers
  wrap it at about 3 cm).

Place of the held object h onto pile top object p (heights h_h, h_p):
- COL over all pairs with h's pairs against the world (table, other objects), all along, but
  h against p only during the first 80 % (at the end h stands on p), and the pairs inside the
  margin at the start (h on its support, the fingers near it) only after the first 25 %;
- LIM all along on the arm's joints; the hand's joints kept at their posture at the start (the
  grasp);
- at the end: h's centre at p's top + h_h/2 + 5 mm above p's axis, h upright (its axis
  vertical: UP1 = UP2 = 0 on the object's frame), zero joint velocity;
- at 80 % of the horizon: h's centre 4 cm right above its final place, and from then on right
  above it (the descent: the object is lowered vertically onto p, never swept in sideways);
- h upright with a lower precision all along.

A cylinder lying on its side (its axis more than :data:`LYING_TILT_RAD` from the vertical) is
reached across (:func:`lying_reach_problem`): the hand vertical above a grip point on its axis a
fraction :data:`LYING_GRIP_ALONG` of its length from the centre toward one end, the thumb
beyond that end, the two fingers at 120 degrees from it on either side of the axis, all
fingertips at the axis's height plus :data:`LYING_GRIP_DZ_M`. Closing, the fingers squeeze the
cylinder across and the thumb holds its end face. Its place then stands it up: the held
object's uprightness only counts once the lift is over (ramped in over
:data:`LYING_UPRIGHT_RAMP` of the horizon), and the end the hand holds is turned up (an
alignment of that end with the world's z axis), so that the hand ends horizontal above the
support rather than beside it.

Each builder takes the internal model (the kinematic model and the belief) and the start
posture q0; the warm start is :mod:`pbi.motion.warm_start`, the plan's checks
:mod:`pbi.motion.assessment`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pbi.belief.belief import Belief
from pbi.belief.configuration import Configuration
from pbi.belief.kinematic_model import KinematicModel
from pbi.control.eq8 import ControlParameters, PhaseSpace
from pbi.control.tasks import (
    COLLISION_MARGIN_M,
    HAND_JOINT_INDICES,
    AxisAlignment,
    AxisDistance,
    CollisionCost,
    EndEffectorPosition,
    FingerAlignment,
    FingertipPosition,
    HeldObjectAbove,
    HeldObjectPosition,
    JointLimitCost,
    JointVector,
    up1,
    up2,
)
from pbi.errors import InputError, SettingError
from pbi.motion.trajectory_problem import Problem, final_only
from pbi.robot.description import (
    ARM_DOF,
    DOF,
    FINGERS,
    LIMITED_JOINTS,
    TABLE,
    RobotParameters,
)
from pbi.robot.objects import axis_tilt

HORIZON = 400
#: how far above its support a place sets the object down (the last part is lowered by Eq. 8)
PLACE_GAP_M = 0.005
#: the same for a place that stands up an object held across: the hand lies on its side
#: there, and at PLACE_GAP_M its lower rim (the thumb's proximal segment) ends 1.6 cm from the
#: table, inside COL's margin, where no plan is usable; the set-down's straight move, with
#: the holding margin, lowers the rest
STAND_UP_GAP_M = 0.025
#: a place lowers the object vertically by this much over the last part of its horizon,
#: from this fraction on (until then the object keeps the margin from its support)
PLACE_DESCENT_M = 0.04
PLACE_DESCENT_AT = 0.8
#: a place lifts its object off its support during this fraction of its horizon: the pairs
#: inside the margin at the start (the fingers near the support) count only after it
PLACE_LIFT_AT = 0.25
#: the grip point (EFF's target and the fingertips' height) above the object's centre: the
#: fingertips end well above its bottom, so that a place keeps them clear of the support
GRIP_ABOVE_CENTRE_M = 0.03
#: the open hand of the approach (knuckle, then proximal/distal of each finger), rad. The three
#: fingers open alike: in the centric grip their pads then stand at one gap from the object and
#: touch it together. (With the thumb 0.2 rad less open, it stood 4 mm nearer, touched 0.17 s
#: before the others and pushed the object 5-7 mm across the grip, dragging the pile below.)
PRESHAPE = np.array([np.pi / 3, -1.2, 1.2, -1.2, 1.2, -1.2, 1.2])
#: the knuckle of the pre-grasp: the centric grip, the three fingers 120 degrees apart around
#: the cylinder (with the parallel grip, 0, two fingers press the cylinder off its axis and
#: wedge it against the knuckle's stop)
GRIP_KNUCKLE_RAD = np.pi / 3
#: precision of the pre-grasp's vertical hand axis (UP1 = UP2 = 0): a hand tilted by 0.1 rad
#: pushes the object over as the fingers close, and tilts it in the grasp
UPRIGHT_RHO = 3e5
#: the vertical hand's precision of a tilted top grasp, which a grab tries when the vertical
#: one cannot reach its target: near the robot's base (a cylinder at x = 0.25 m, 0.33 m) the
#: vertical hand ends 1-2.4 cm short; with this it reaches, tilted by about 25 degrees, and
#: the grasp and the place that follows work (tests/test_agent_sim.py; at x = 0.2 m with the
#: fingers' allowance against the table, FIXED_GEOMETRY_ALLOWANCE_M)
TILTED_UPRIGHT_RHO = 1e4
#: the pre-grasp's fingertips stand this much beyond the margin from the object's surface
PREGRASP_SLACK_M = 0.003
#: an object whose axis is farther than this from the vertical lies on its side, rad
LYING_TILT_RAD = 1.0
#: the across grasp's grip point on the axis, from the centre toward the held end, as a
#: fraction of the length: far enough toward that end that, stood up, the hand is above the
#: support (at a quarter of the length the fingers came within 2.0-2.4 cm of the table)
LYING_GRIP_ALONG = 0.35
#: the across grasp's fingertips above the lying axis's height, m
LYING_GRIP_DZ_M = 0.005
#: the open hand's fingertips from the hand centre, horizontally, m (the approach posture)
LYING_TIP_RADIUS_M = 0.105
#: the hand centre above its fingertips in the pre-grasp, m
LYING_TIP_DROP_M = 0.0245
#: a place of an object held across: its uprightness ramps in from the lift's end over this
#: fraction of the horizon
LYING_UPRIGHT_RAMP = 0.35
#: and the end the hand holds turns up with this precision (ramped in alike): as strong as the
#: uprightness, it decides which way the object turns (with 1e4 the warm start turned the held
#: end down in two of four test poses, and the hand ended at the table)
LYING_END_UP_RHO = 1e5

#: the joints LIM keeps from their limits where the hand is held at its start posture (the
#: place, the posture moves): the arm's only. A grasp can close the fingers within LIM's margin
#: (a small cylinder: the distal joints 0.07 rad from their limits, the margin 0.1 rad); with
#: LIM on them too, it and the hand's task pulled those joints apart all along, the cost
#: stayed near 10^4 and AICO did not converge (the demo's places on piles)
HELD_HAND_LIMITED = tuple(k for k in LIMITED_JOINTS if k < ARM_DOF)


def _check_object(belief: Belief, object_id: str, what: str) -> None:
    if object_id not in {o.id for o in belief.objects}:
        known = ", ".join(o.id for o in belief.objects) or "none"
        raise SettingError(what, f"unknown object id {object_id!r} (known: {known})")


def tilt_of(configuration: Configuration, object_id: str) -> float:
    """The angle of an object's axis from the vertical at a configuration, rad (0..pi/2)."""
    return axis_tilt(configuration.object_pose(object_id)[1][:, 2])


def lies_on_its_side(configuration: Configuration, object_id: str) -> bool:
    """Whether the object's axis is more than :data:`LYING_TILT_RAD` from the vertical at a
    configuration: reached across, and, held so, stood up by its place."""
    return tilt_of(configuration, object_id) > LYING_TILT_RAD


def place_gap_m(configuration: Configuration, held_id: str) -> float:
    """How far above its support a place of ``held_id`` from ``configuration`` ends:
    :data:`STAND_UP_GAP_M` when it stands the object up, else :data:`PLACE_GAP_M`."""
    return STAND_UP_GAP_M if lies_on_its_side(configuration, held_id) else PLACE_GAP_M


def reach_problem(model: KinematicModel, belief: Belief, q0: np.ndarray, object_id: str,
                  T: int = HORIZON, params: ControlParameters | None = None,
                  margin_m: float = COLLISION_MARGIN_M, end: int = 0,
                  upright_rho: float = UPRIGHT_RHO) -> Problem:
    """Reach and pre-grasp ``object_id`` from rest at q0 (14,): a top grasp, or, if it lies on
    its side, the across grasp of :func:`lying_reach_problem` at ``end`` (0: the end nearer
    the robot's base axis). ``upright_rho``: the precision of the vertical hand (lower: a
    tilted top grasp, :data:`TILTED_UPRIGHT_RHO`)."""
    _check_object(belief, object_id, "object_id")
    if lies_on_its_side(Configuration(model, belief, q0), object_id):
        return lying_reach_problem(model, belief, q0, object_id, T, params, margin_m, end,
                                   upright_rho)
    phase = PhaseSpace(params)
    x0 = np.r_[np.asarray(q0, float), np.zeros(DOF)]
    centre, _ = Configuration(model, belief, q0).object_pose(object_id)
    prob = Problem(model, belief, x0, T, [], phase, name=f"reach {object_id}",
                   info={"object": object_id, "target": centre.tolist()})
    pairs = model.collision_pairs(belief.held_object)
    prob.schedule(CollisionCost(pairs, margin_m), rho=1e6, live=True)
    prob.schedule(JointLimitCost(model.limits, indices=LIMITED_JOINTS), rho=1e5, live=True)
    grip = centre + np.array([0.0, 0.0, GRIP_ABOVE_CENTRE_M])
    eff = prob.schedule(EndEffectorPosition(target=grip), rho=final_only(1e7, T)).task
    # the cheap warm start first, Eq. 8's where AICO does not converge from it
    # (pbi.motion.planner.FIRST_START_SWEEPS)
    prob.info.update(goal_task=eff, approach_m=0.12, approach_at=0.6, preshape=PRESHAPE,
                     warm_start_ik="levenberg-marquardt", second_warm_start_ik="eq8")
    prob.schedule(JointVector(), nu=final_only(1e5, T))
    prob.schedule(FingerAlignment(), rho=final_only(1e5, T))
    _vertical_hand_centric_grip(prob, upright_rho)
    radius = belief.shape(object_id).radius_m
    half = RobotParameters().finger_half_thickness_m
    for f in FINGERS:
        prob.schedule(AxisDistance(f"{f}_tip", object_id,
                                   target=(radius + margin_m + half + PREGRASP_SLACK_M,
                                           GRIP_ABOVE_CENTRE_M)),
                      rho=final_only(1e5, T))
    return prob


def _vertical_hand_centric_grip(prob: Problem, upright_rho: float) -> None:
    """A reach's last slice: the hand axis vertical (UP1 = UP2 = 0 at ``upright_rho``) and the
    knuckle at the centric grip."""
    T = prob.T
    prob.schedule(up1(), rho=final_only(upright_rho, T))
    prob.schedule(up2(), rho=final_only(upright_rho, T))
    prob.schedule(JointVector([ARM_DOF], target=[GRIP_KNUCKLE_RAD], name="knuckle"),
                  rho=final_only(1e4, T))


def lying_reach_problem(model: KinematicModel, belief: Belief, q0: np.ndarray, object_id: str,
                        T: int = HORIZON, params: ControlParameters | None = None,
                        margin_m: float = COLLISION_MARGIN_M, end: int = 0,
                        upright_rho: float = UPRIGHT_RHO) -> Problem:
    """Reach and pre-grasp a cylinder lying on its side, across (module docstring): ``end``
    +1 or -1 picks the end the hand holds along the object's axis a (0: the end nearer the
    robot's base axis). COL, LIM, zero final velocity, the vertical hand (``upright_rho``) and
    the knuckle as in the top grasp; EFF at the grip point raised by :data:`LYING_TIP_DROP_M` plus
    :data:`LYING_GRIP_DZ_M`; each fingertip at its place around the grip point (the thumb along
    the held end's direction, the fingers at 120 degrees from it), :data:`LYING_TIP_RADIUS_M`
    out."""
    phase = PhaseSpace(params)
    q0 = np.asarray(q0, float)
    x0 = np.r_[q0, np.zeros(DOF)]
    centre, rot = Configuration(model, belief, q0).object_pose(object_id)
    a = rot[:, 2].copy()
    a[2] = 0.0
    a /= np.linalg.norm(a)
    if end == 0:  # the end nearer the base: a points away from it when a . c > 0
        end = -1 if float(a[:2] @ centre[:2]) > 0 else 1
    if end not in (-1, 1):
        raise SettingError("end", f"expected -1, 0 or 1, got {end!r}")
    a *= end
    side = np.cross([0.0, 0.0, 1.0], a)
    grip = centre + LYING_GRIP_ALONG * belief.shape(object_id).height_m * a
    prob = Problem(model, belief, x0, T, [], phase, name=f"reach {object_id} across",
                   info={"object": object_id, "target": centre.tolist(), "lying": True,
                         "end": end})
    prob.schedule(CollisionCost(model.collision_pairs(belief.held_object), margin_m), rho=1e6,
                  live=True)
    prob.schedule(JointLimitCost(model.limits, indices=LIMITED_JOINTS), rho=1e5, live=True)
    lift = np.array([0.0, 0.0, LYING_GRIP_DZ_M])
    eff = prob.schedule(EndEffectorPosition(target=grip + lift + [0.0, 0.0, LYING_TIP_DROP_M]),
                        rho=final_only(1e7, T)).task
    prob.info.update(goal_task=eff, approach_m=0.12, approach_at=0.6, preshape=PRESHAPE)
    prob.schedule(JointVector(), nu=final_only(1e5, T))
    _vertical_hand_centric_grip(prob, upright_rho)
    r = LYING_TIP_RADIUS_M
    s3 = np.sqrt(3.0) / 2
    tips = {"f2": a, "f1": -0.5 * a + s3 * side, "f3": -0.5 * a - s3 * side}
    for finger, direction in tips.items():  # f2 is the thumb
        prob.schedule(FingertipPosition(finger, target=grip + lift + r * direction),
                      rho=final_only(1e5, T))
    return prob


def posture_problem(model: KinematicModel, belief: Belief, q0: np.ndarray,
                    q_target: np.ndarray, T: int = 200, params: ControlParameters | None = None,
                    margin_m: float = COLLISION_MARGIN_M) -> Problem:
    """Move the arm from rest at q0 (14,) to the arm posture ``q_target[:7]`` at rest, the hand
    held as it is: COL (all pairs, a held object included) and LIM (the arm's joints) all along,
    the arm's joints at the target at T (the agent's moves between the home and the view
    posture)."""
    phase = PhaseSpace(params)
    q0 = np.asarray(q0, float)
    x0 = np.r_[q0, np.zeros(DOF)]
    target = np.asarray(q_target, float)[:ARM_DOF]
    prob = Problem(model, belief, x0, T, [], phase, name="posture",
                   info={"target": target.tolist()})
    prob.schedule(CollisionCost(model.collision_pairs(belief.held_object), margin_m), rho=1e6,
                  live=True)
    prob.schedule(JointLimitCost(model.limits, indices=HELD_HAND_LIMITED), rho=1e5, live=True)
    arm = tuple(range(ARM_DOF))
    goal = prob.schedule(JointVector(arm, target=target, name="posture"),
                         rho=final_only(1e5, T)).task
    prob.schedule(JointVector(HAND_JOINT_INDICES, target=q0[list(HAND_JOINT_INDICES)],
                              name="hand"), rho=1e4)
    prob.schedule(JointVector(), nu=final_only(1e5, T))
    prob.info["goal_task"] = goal
    return prob


def support_below(configuration: Configuration, object_id: str) -> str:
    """What the object stands on at the configuration: the object right below it, or the
    table."""
    belief = configuration.belief
    shape = belief.shape(object_id)
    p, _ = configuration.object_pose(object_id)
    bottom = p[2] - shape.height_m / 2
    for o in belief.objects:
        if o.id == object_id:
            continue
        q, _ = configuration.object_pose(o.id)
        if (np.hypot(*(p[:2] - q[:2])) < 0.9 * (o.radius_m + shape.radius_m)
                and abs(q[2] + o.height_m / 2 - bottom) < 0.01):
            return o.id
    return "table"


def support_geom(model: KinematicModel, support: str) -> int:
    """The geom of a support: ``"table"`` (or the table constant ``"t"``) or an object id."""
    return model.table_geom if support in ("table", TABLE) else model.object_geom(support)


def place_problem(model: KinematicModel, belief: Belief, q0: np.ndarray, held_id: str,
                  onto_id: str, T: int = HORIZON, params: ControlParameters | None = None,
                  margin_m: float = COLLISION_MARGIN_M,
                  table_xy: Sequence[float] | None = None, lay_down: bool = False) -> Problem:
    """Place the held object ``held_id`` (the belief must hold it) onto ``onto_id``: an object,
    or ``"t"``, the table, at ``table_xy`` (x, y). ``lay_down``: an object held across is put
    down on its side, as it is held (its axis horizontal all along, its centre one radius above
    the table at the end), instead of being stood up."""
    _check_object(belief, held_id, "held object")
    if onto_id == TABLE:
        if table_xy is None:
            raise SettingError("table_xy", "a place on the table needs its x, y")
    else:
        _check_object(belief, onto_id, "onto_id")
    if belief.held_object != held_id:
        raise InputError("held object", f"the internal model does not hold {held_id!r}")
    if onto_id == held_id:
        raise SettingError("onto_id", "cannot place an object onto itself")
    if lay_down and onto_id != TABLE:
        raise SettingError("lay_down", "an object is laid down on the table only")
    phase = PhaseSpace(params)
    q0 = np.asarray(q0, float)
    x0 = np.r_[q0, np.zeros(DOF)]
    start = Configuration(model, belief, q0)
    if onto_id == TABLE:
        assert table_xy is not None  # checked above
        pile_pos, top = np.array([table_xy[0], table_xy[1], 0.0]), 0.0
    else:
        pile_pos, _ = start.object_pose(onto_id)
        top = pile_pos[2] + belief.shape(onto_id).height_m / 2
    if lay_down and not lies_on_its_side(start, held_id):
        raise SettingError("lay_down", f"{held_id} is not held across (it does not lie on its "
                           "side in the hand)")
    half = belief.shape(held_id).radius_m if lay_down else belief.shape(held_id).height_m / 2
    target = np.array([pile_pos[0], pile_pos[1], top + half + place_gap_m(start, held_id)])
    prob = Problem(model, belief, x0, T, [], phase, name=f"place {held_id} on {onto_id}",
                   info={"object": held_id, "onto": onto_id, "target": target.tolist()})
    gh, gp = model.object_geom(held_id), support_geom(model, onto_id)
    pairs = model.collision_pairs(held_id)
    # one collision task whose pairs switch: h against p only until the descent ends; the
    # pairs inside the margin at the start (the grasp's fingers near the support) only once
    # the object has been lifted
    touching = {frozenset(p.geoms) for p in start.proximities(pairs, margin_m,
                                                              with_jacobians=False)}
    masks = np.ones((T + 1, len(pairs)), bool)
    for j, pair in enumerate(pairs):
        if set(pair) == {gh, gp}:
            masks[int(PLACE_DESCENT_AT * T):, j] = False
        elif frozenset(pair) in touching:
            masks[: int(PLACE_LIFT_AT * T), j] = False
    prob.schedule(CollisionCost(pairs, margin_m), rho=1e7, live=True, pair_masks=masks)
    prob.schedule(JointLimitCost(model.limits, indices=HELD_HAND_LIMITED), rho=1e5, live=True)
    prob.schedule(JointVector(HAND_JOINT_INDICES, target=q0[list(HAND_JOINT_INDICES)],
                              name="hand"), rho=1e4)
    goal = prob.schedule(HeldObjectPosition(held_id, target=target), rho=final_only(1e8, T)).task
    # the descent: at PLACE_DESCENT_AT of the horizon the object hangs right above its place,
    # so the last part of the motion lowers it vertically instead of sweeping it in sideways
    above = np.zeros(T + 1)
    above[int(PLACE_DESCENT_AT * T)] = 1e8
    descent = HeldObjectPosition(held_id, target=target + [0.0, 0.0, PLACE_DESCENT_M])
    descent.name = f"descent({held_id})"
    prob.schedule(descent, rho=above)
    vertical = np.zeros(T + 1)
    vertical[int(PLACE_DESCENT_AT * T) + 1:T] = 1e7
    prob.schedule(HeldObjectAbove(held_id, target=target[:2]), rho=vertical)
    prob.info.update(goal_task=goal, approach_m=PLACE_DESCENT_M, approach_at=PLACE_DESCENT_AT,
                     lift_at=PLACE_LIFT_AT,
                     warm_start_ik="gauss-newton",
                     support="table" if onto_id == TABLE else onto_id,
                     start_support=support_below(start, held_id))
    upright = np.full(T + 1, 1e5)
    upright[-1] = 1e6
    if lay_down:  # its axis kept horizontal: phi = e_z . a = 0
        prob.schedule(AxisAlignment(f"object:{held_id}", "z", (0.0, 0.0, 1.0), 0.0, [0.0],
                                    name="on its side"), rho=upright)
        prob.info["lay_down"] = True
    else:
        if lies_on_its_side(start, held_id):  # held across: stood up once it is lifted
            ramp = np.clip((np.arange(T + 1) / T - PLACE_LIFT_AT) / LYING_UPRIGHT_RAMP, 0.0,
                           1.0)
            upright *= ramp
            centre, rot = start.object_pose(held_id)
            up = float((start.site_position("hand_centre") - centre) @ rot[:, 2]) >= 0
            prob.schedule(AxisAlignment(f"object:{held_id}", "z", (0.0, 0.0, 1.0), 0.0,
                                        [1.0 if up else -1.0], name="held end up"),
                          rho=LYING_END_UP_RHO * ramp)
            prob.info["stand_up"] = True
        prob.schedule(up1(f"object:{held_id}"), rho=upright)
        prob.schedule(up2(f"object:{held_id}"), rho=upright)
    prob.schedule(JointVector(), nu=final_only(1e5, T))
    return prob
