"""The paper's trajectory problems, built from task variables: reach/pre-grasp and place.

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
- LIM all along; the hand's joints kept at their posture at the start (the grasp);
- at the end: h's centre at p's top + h_h/2 + 5 mm above p's axis, h upright (its axis
  vertical: UP1 = UP2 = 0 on the object's frame), zero joint velocity;
- at 80 % of the horizon: h's centre 4 cm right above its final place, and from then on right
  above it (the descent: the object is lowered vertically onto p, never swept in sideways);
- h upright with a lower precision all along.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pbi.belief.internal_model import InternalModel
from pbi.control.eq8 import ControlParameters, PhaseSpace, eq8_step
from pbi.control.tasks import (
    COLLISION_MARGIN_M,
    HAND_JOINT_INDICES,
    AxisDistance,
    CollisionCost,
    EndEffectorPosition,
    FingerAlignment,
    HeldObjectAbove,
    HeldObjectPosition,
    JointLimitCost,
    JointVector,
    up1,
    up2,
)
from pbi.errors import InputError, SettingError
from pbi.motion.aico import Problem, final_only
from pbi.robot.description import (
    ARM_DOF,
    DOF,
    FINGERS,
    LIMITED_JOINTS,
    TABLE,
    RobotParameters,
)

HORIZON = 400
#: the table's constant in relational states and actions (puton(t))
PLACE_GAP_M = 0.005
#: a place lowers the object vertically by this much over the last part of its horizon,
#: from this fraction on (until then the object keeps the margin from its support)
PLACE_DESCENT_M = 0.04
PLACE_DESCENT_AT = 0.8
#: how far (horizontally) from right above its place the object may be during the descent
DESCENT_TOLERANCE_M = 0.02
#: a plan reaches its goal within this, and keeps the collision margin less this slack
GOAL_TOLERANCE_M = 0.01
MARGIN_SLACK_M = 0.005
#: the grip point (EFF's target and the fingertips' height) above the object's centre: the
#: fingertips end well above its bottom, so that a place keeps them clear of the support
GRIP_ABOVE_CENTRE_M = 0.03
#: the open hand of the approach (knuckle, then proximal/distal of each finger), rad
PRESHAPE = np.array([np.pi / 3, -1.2, 1.2, -1.0, 1.0, -1.2, 1.2])
#: the knuckle of the pre-grasp: the centric grip, the three fingers 120 degrees apart around
#: the cylinder (with the parallel grip, 0, two fingers press the cylinder off its axis and
#: wedge it against the knuckle's stop)
GRIP_KNUCKLE_RAD = np.pi / 3
#: precision of the pre-grasp's vertical hand axis (UP1 = UP2 = 0): a hand tilted by 0.1 rad
#: pushes the object over as the fingers close, and tilts it in the grasp
UPRIGHT_RHO = 3e5
#: the pre-grasp's fingertips stand this much beyond the margin from the object's surface
PREGRASP_SLACK_M = 0.003


def _check_object(model: InternalModel, object_id: str, what: str) -> None:
    if object_id not in {o.id for o in model.objects}:
        known = ", ".join(o.id for o in model.objects) or "none"
        raise SettingError(what, f"unknown object id {object_id!r} (known: {known})")


def reach_problem(model: InternalModel, q0: np.ndarray, object_id: str, T: int = HORIZON,
                  params: ControlParameters | None = None,
                  margin_m: float = COLLISION_MARGIN_M) -> Problem:
    """Reach and pre-grasp ``object_id`` from rest at q0 (14,)."""
    _check_object(model, object_id, "object_id")
    phase = PhaseSpace(params)
    x0 = np.r_[np.asarray(q0, float), np.zeros(DOF)]
    centre, _ = model.object_pose(object_id)
    prob = Problem(model, x0, T, [], phase, name=f"reach {object_id}",
                   info={"object": object_id, "target": centre.tolist()})
    pairs = model.collision_pairs()
    prob.schedule(CollisionCost(pairs, margin_m), rho=1e6, live=True)
    prob.schedule(JointLimitCost(model.limits, indices=LIMITED_JOINTS), rho=1e5, live=True)
    grip = centre + np.array([0.0, 0.0, GRIP_ABOVE_CENTRE_M])
    eff = prob.schedule(EndEffectorPosition(target=grip), rho=final_only(1e7, T)).task
    prob.info.update(goal_task=eff, approach_m=0.12, approach_at=0.6, preshape=PRESHAPE)
    prob.schedule(JointVector(), nu=final_only(1e5, T))
    prob.schedule(FingerAlignment(), rho=final_only(1e5, T))
    prob.schedule(up1(), rho=final_only(UPRIGHT_RHO, T))
    prob.schedule(up2(), rho=final_only(UPRIGHT_RHO, T))
    prob.schedule(JointVector([ARM_DOF], target=[GRIP_KNUCKLE_RAD], name="knuckle"),
                  rho=final_only(1e4, T))
    radius = next(o.radius_m for o in model.objects if o.id == object_id)
    half = RobotParameters().finger_half_thickness_m
    for f in FINGERS:
        prob.schedule(AxisDistance(f"{f}_tip", object_id,
                                   target=(radius + margin_m + half + PREGRASP_SLACK_M,
                                           GRIP_ABOVE_CENTRE_M)),
                      rho=final_only(1e5, T))
    return prob


def posture_problem(model: InternalModel, q0: np.ndarray, q_target: np.ndarray,
                    T: int = 200, params: ControlParameters | None = None,
                    margin_m: float = COLLISION_MARGIN_M) -> Problem:
    """Move the arm from rest at q0 (14,) to the arm posture ``q_target[:7]`` at rest, the hand
    held as it is: COL (all pairs, a held object included) and LIM all along, the arm's joints
    at the target at T (the agent's moves between the home and the view posture)."""
    phase = PhaseSpace(params)
    q0 = np.asarray(q0, float)
    x0 = np.r_[q0, np.zeros(DOF)]
    target = np.asarray(q_target, float)[:ARM_DOF]
    prob = Problem(model, x0, T, [], phase, name="posture", info={"target": target.tolist()})
    model.set_q(q0)
    prob.schedule(CollisionCost(model.collision_pairs(), margin_m), rho=1e6, live=True)
    prob.schedule(JointLimitCost(model.limits, indices=LIMITED_JOINTS), rho=1e5, live=True)
    arm = tuple(range(ARM_DOF))
    goal = prob.schedule(JointVector(arm, target=target, name="posture"),
                         rho=final_only(1e5, T)).task
    prob.schedule(JointVector(HAND_JOINT_INDICES, target=q0[list(HAND_JOINT_INDICES)],
                              name="hand"), rho=1e4)
    prob.schedule(JointVector(), nu=final_only(1e5, T))
    prob.info["goal_task"] = goal
    return prob

def _support_below(model: InternalModel, held_id: str) -> str:
    """What the held object stands on at the start: the object right below it, or the table."""
    shapes = {o.id: o for o in model.objects}
    p, _ = model.object_pose(held_id)
    bottom = p[2] - shapes[held_id].height_m / 2
    for o in model.objects:
        if o.id == held_id:
            continue
        q, _ = model.object_pose(o.id)
        if (np.hypot(*(p[:2] - q[:2])) < 0.9 * (o.radius_m + shapes[held_id].radius_m)
                and abs(q[2] + o.height_m / 2 - bottom) < 0.01):
            return o.id
    return "table"


def support_geom(model: InternalModel, support: str) -> int:
    """The geom of a support: ``"table"`` (or the table constant ``"t"``) or an object id."""
    return model.geom_id("table") if support in ("table", TABLE) else model.object_geom(support)


def place_problem(model: InternalModel, q0: np.ndarray, held_id: str, onto_id: str,
                  T: int = HORIZON, params: ControlParameters | None = None,
                  margin_m: float = COLLISION_MARGIN_M, table_xy=None) -> Problem:
    """Place the held object ``held_id`` (the model must hold it) onto ``onto_id``: an object,
    or ``"t"``, the table, at ``table_xy`` (x, y)."""
    _check_object(model, held_id, "held object")
    if onto_id == TABLE:
        if table_xy is None:
            raise SettingError("table_xy", "a place on the table needs its x, y")
    else:
        _check_object(model, onto_id, "onto_id")
    if model.held_object != held_id:
        raise InputError("held object", f"the internal model does not hold {held_id!r}")
    if onto_id == held_id:
        raise SettingError("onto_id", "cannot place an object onto itself")
    phase = PhaseSpace(params)
    q0 = np.asarray(q0, float)
    x0 = np.r_[q0, np.zeros(DOF)]
    model.set_q(q0)
    shapes = {o.id: o for o in model.objects}
    if onto_id == TABLE:
        pile_pos, top = np.array([table_xy[0], table_xy[1], 0.0]), 0.0
    else:
        pile_pos, _ = model.object_pose(onto_id)
        top = pile_pos[2] + shapes[onto_id].height_m / 2
    target = np.array([pile_pos[0], pile_pos[1],
                       top + shapes[held_id].height_m / 2 + PLACE_GAP_M])
    prob = Problem(model, x0, T, [], phase, name=f"place {held_id} on {onto_id}",
                   info={"object": held_id, "onto": onto_id, "target": target.tolist()})
    gh, gp = model.object_geom(held_id), support_geom(model, onto_id)
    pairs = model.collision_pairs()
    # one collision task whose pairs switch: h against p only during the first 70 %; the pairs
    # inside the margin at the start (the grasp's fingers near the support) only once the
    # object has been lifted, after a quarter of the motion
    start = {frozenset(model.geom_id(n) for n in p.names)
             for p in model.proximities(pairs, margin_m, with_jacobians=False)}
    masks = np.ones((T + 1, len(pairs)), bool)
    for j, pair in enumerate(pairs):
        if set(pair) == {gh, gp}:
            masks[int(PLACE_DESCENT_AT * T):, j] = False
        elif frozenset(pair) in start:
            masks[: int(0.25 * T), j] = False
    col = prob.schedule(CollisionCost(pairs, margin_m), rho=1e7, live=True)
    col.pair_masks = masks
    prob.schedule(JointLimitCost(model.limits, indices=LIMITED_JOINTS), rho=1e5, live=True)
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
                     lift_at=0.25,
                     warm_start_ik="gauss-newton",
                     support="table" if onto_id == TABLE else onto_id,
                     start_support=_support_below(model, held_id))
    upright = np.full(T + 1, 1e5)
    upright[-1] = 1e6
    prob.schedule(up1(f"object:{held_id}"), rho=upright)
    prob.schedule(up2(f"object:{held_id}"), rho=upright)
    prob.schedule(JointVector(), nu=final_only(1e5, T))
    return prob


#: the warm start's inverse kinematics weighs LIM this much more than the plan does: a waypoint
#: pressed against a joint limit (the place's wrist, carrying the object) costs the first sweeps
#: most of their work to repair (paper-scene place: 18 sweeps with the plan's LIM, 5 with 100x)
WARM_START_LIMIT_GAIN = 100.0
#: the inverse kinematics' pull toward the posture it starts from (per rad^2): it picks the
#: nearest solution in the null space and keeps a step within its linearisation
IK_REGULARISER = 1e3
#: the largest change of a joint angle in one inverse-kinematics step, rad
IK_MAX_STEP_RAD = 0.3


def _ik_gauss_newton(problem: Problem, x: np.ndarray, tasks, steps: int, t: int) -> np.ndarray:
    """Damped Gauss-Newton inverse kinematics from x = (q, qdot) on ``tasks``
    [(task, rho, scheduled)]; returns (q, 0).

    Minimises sum_i rho_i |y*_i - phi_i(q)|^2 + mu |q - q_start|^2 (mu =
    :data:`IK_REGULARISER`): each step solves the linearisation at the current q,
    (sum_i rho_i J_i^T J_i + mu I) dq = sum_i rho_i J_i^T e_i - mu (q - q_start), scaled down
    to at most :data:`IK_MAX_STEP_RAD` per joint; it stops after ``steps`` or when no joint
    moves by more than 1e-5 rad. ``scheduled``: the task's :class:`ScheduledTask` (or None),
    which sets the task's state of slice ``t`` (a collision task's pair mask).
    """
    n = DOF
    model = problem.model
    q_start = np.array(x[:n], float)
    q = q_start.copy()
    mu = IK_REGULARISER
    for _ in range(steps):
        model.set_q(q)
        H = mu * np.eye(n)
        g = -mu * (q - q_start)
        for task, rho, scheduled in tasks:
            if scheduled is not None:
                scheduled.prepare(t)
            phi, J = task.evaluate(model)
            JtW = rho * J.T
            H += JtW @ J
            g += JtW @ (task.target - phi)
        dq = np.linalg.solve(H, g)
        largest = float(np.abs(dq).max())
        if largest > IK_MAX_STEP_RAD:
            dq *= IK_MAX_STEP_RAD / largest
        q += dq
        if largest < 1e-5:
            break
    return np.r_[q, np.zeros(n)]


def _ik_eq8(problem: Problem, x: np.ndarray, tasks, steps: int, t: int) -> np.ndarray:
    """Inverse kinematics as Eq. 8 iterated ``steps`` times from x = (q, qdot) on ``tasks``
    [(task, rho, scheduled)], with all joint velocities damped (nu = 1e2): the controller's
    motion toward the tasks, which ends where it comes to rest."""
    active = []
    for task, rho, scheduled in tasks:
        if scheduled is not None:
            scheduled.prepare(t)
        task.rho, task.nu = rho, 0.0
        active.append(task)
    active.append(JointVector(nu=1e2))
    for _ in range(steps):
        x = eq8_step(problem.phase, active, problem.model, x, linearise_at="prediction")
    return x


#: the warm start's inverse kinematics by name (``problem.info["warm_start_ik"]``) with its
#: default numbers of steps for the interior and the final waypoints
WARM_START_IK = {"eq8": (_ik_eq8, 120, 200), "gauss-newton": (_ik_gauss_newton, 20, 40)}


def _final_tasks(problem: Problem) -> list:
    """The tasks conditioned at T with their precisions there [(task, rho, scheduled task)],
    LIM weighted :data:`WARM_START_LIMIT_GAIN` times more."""
    T = problem.T
    final = []
    for st in problem.tasks:
        if st.rho[T] > 0.0:
            gain = WARM_START_LIMIT_GAIN if isinstance(st.task, JointLimitCost) else 1.0
            final.append((st.task, gain * st.rho[T], st))
    return final


def initial_trajectory(problem: Problem, steps: int | None = None,
                       final_steps: int | None = None) -> np.ndarray:
    """A warm start (T+1, 2n) through inverse-kinematics waypoints on the tasks conditioned at
    the final slice, COL and LIM included, LIM weighted :data:`WARM_START_LIMIT_GAIN` times
    more.

    If the problem names an approach height (``info["approach_m"]``), the path first goes to
    the posture with the end-effector target raised by that height (fraction
    ``info["approach_at"]`` of the horizon), with the hand opened to ``info["preshape"]`` if
    given, then descends: a reach comes from above with an open hand. If it also names a lift
    (``info["lift_at"]``, a place), the path first lifts the goal point straight up from where
    it starts to the approach's height (the higher of start and target plus the approach
    height) at that fraction of the horizon, then carries it to above the target: a place
    lifts the object off its support before moving it. The waypoints are joined
    by a C1 cubic path that passes the interior ones without stopping (:func:`_through`).
    Each waypoint's inverse kinematics starts where the previous one ended and runs ``steps``
    steps, the final one ``final_steps`` (defaults: :data:`WARM_START_IK`): Eq. 8 iterated
    (:func:`_ik_eq8`, the default) or, if ``info["warm_start_ik"]`` says "gauss-newton",
    :func:`_ik_gauss_newton` (the place: far cheaper, for the same number of sweeps; the
    reach keeps Eq. 8, whose waypoints lead the short (T = 150) reach to a cheaper plan than
    Gauss-Newton's).
    """
    T = problem.T
    model = problem.model
    final = _final_tasks(problem)
    ik, default_steps, default_final = WARM_START_IK[problem.info.get("warm_start_ik", "eq8")]
    steps = default_steps if steps is None else steps
    final_steps = default_final if final_steps is None else final_steps
    x = problem.x0.copy()
    waypoints = [(0, x[:DOF].copy())]
    rise = problem.info.get("approach_m", 0.0)
    goal_task = problem.info.get("goal_task")

    if rise > 0 and goal_task is not None:
        target = goal_task.target.copy()
        lift_at = problem.info.get("lift_at")
        if lift_at is not None:
            model.set_q(x[:DOF])
            start = goal_task.evaluate(model)[0].copy()
            top = max(start[2], target[2]) + rise
            goal_task.target = np.array([start[0], start[1], top])
            x = ik(problem, x, final, steps, T)
            goal_task.target = target
            waypoints.append((int(lift_at * T), x[:DOF].copy()))
        goal_task.target = target + np.array([0.0, 0.0, rise])
        stage = list(final)
        preshape = problem.info.get("preshape")
        if preshape is not None:  # open the hand on the way, so that it descends open
            opened = JointVector(HAND_JOINT_INDICES, target=preshape, name="preshape")
            stage.append((opened, 1e4, None))
        x = ik(problem, x, stage, steps, T)
        goal_task.target = target
        waypoints.append((int(problem.info.get("approach_at", 0.6) * T), x[:DOF].copy()))
    x = ik(problem, x, final, final_steps, T)
    waypoints.append((T, x[:DOF].copy()))
    return _through(waypoints, T, problem.phase.params.tau_s)


def _through(waypoints, T: int, tau: float) -> np.ndarray:
    """(T+1, 2n): a C1 joint path through ``waypoints`` [(slice, q)], at rest at both ends.

    Cubic Hermite segments; an interior waypoint's velocity is the slope between its two
    neighbours, so the path does not stop there (a stop is a kink AICO is slow to smooth). The
    path arrives at the last waypoint at T - 1 and stays there. The velocities are the joint
    angles' backward differences, qdot_t = (q_t - q_{t-1}) / tau, as in the model's dynamics
    (x_t = A x_{t-1} + B u gives q_t = q_{t-1} + tau qdot_t): the path's own derivative differs
    from them by O(tau^2 qddot) in q_t - A x_{t-1}, which W^-1 (position variance ~1e-7)
    prices at thousands (the paper-scene reach's warm start: control cost 362 against 14).
    """
    ts = [t for t, _ in waypoints]
    ts[-1] = T - 1
    qs = [np.asarray(q, float) for _, q in waypoints]
    vs = [np.zeros(DOF)]
    for i in range(1, len(qs) - 1):
        vs.append((qs[i + 1] - qs[i - 1]) / ((ts[i + 1] - ts[i - 1]) * tau))
    vs.append(np.zeros(DOF))
    out = np.zeros((T + 1, 2 * DOF))
    for i in range(len(qs) - 1):
        t0, t1 = ts[i], ts[i + 1]
        dt = (t1 - t0) * tau
        s = np.linspace(0.0, 1.0, t1 - t0 + 1)[:, None]
        h00, h10 = 2 * s**3 - 3 * s**2 + 1, s**3 - 2 * s**2 + s
        h01, h11 = -2 * s**3 + 3 * s**2, s**3 - s**2
        out[t0:t1 + 1, :DOF] = h00 * qs[i] + h10 * dt * vs[i] + h01 * qs[i + 1] \
            + h11 * dt * vs[i + 1]
    out[T, :DOF] = qs[-1]
    out[1:, DOF:] = (out[1:, :DOF] - out[:-1, :DOF]) / tau
    return out


@dataclass(frozen=True)
class PlanReport:
    """How good a solved plan is, measured on the internal model along the beliefs.

    ``final_error_m``: the goal task's position error at T (EFF for a reach, the held object's
    centre for a place); ``min_clearance_m``: the smallest distance over all collision pairs
    along the trajectory, excluding the reach's target object, for a place the held object's
    pairs with its support at the start (while lifting off) and at the end (where it is set
    down), and during the first quarter the pairs already inside the margin at the start;
    ``max_tilt_rad``: the held object's largest tilt (place only, else 0);
    ``descent_offset_m``: a place's largest horizontal offset of the object from right above its
    place during the descent (else 0);
    ``converged`` and ``reason``: AICO's convergence and the checks of :func:`assess`.
    """
    converged: bool
    reason: str
    final_error_m: float
    min_clearance_m: float
    max_tilt_rad: float
    descent_offset_m: float = 0.0

    @property
    def usable(self) -> bool:
        """Whether the plan can be executed: converged, or it reaches its goal within 1 cm,
        keeps the margin (less 5 mm of slack) and (a place) lowers the object vertically even
        though AICO used all its sweeps before its change fell below tolerance."""
        return self.converged or (self.final_error_m <= GOAL_TOLERANCE_M
                                  and self.min_clearance_m >= COLLISION_MARGIN_M - MARGIN_SLACK_M
                                  and self.descent_offset_m <= DESCENT_TOLERANCE_M)


def assess(problem: Problem, result, tolerance_m: float = GOAL_TOLERANCE_M,
           margin_slack_m: float = MARGIN_SLACK_M) -> PlanReport:
    """Check a solved plan: converged, goal reached within ``tolerance_m``, no pair closer
    than the margin minus ``margin_slack_m``, and for a place, the object within
    :data:`DESCENT_TOLERANCE_M` of right above its place all through the descent; otherwise
    ``converged`` is false with a reason."""
    model = problem.model
    T = problem.T
    b = result.b
    goal = problem.info["goal_task"]
    model.set_q(b[T, :DOF])
    err = float(np.linalg.norm(goal.target - goal.evaluate(model)[0]))
    held = model.held_object
    pairs = model.collision_pairs()
    if "support" in problem.info:
        gh = model.object_geom(held)
        start = problem.info["start_support"]
        gs = model.geom_id("table") if start == "table" else model.object_geom(start)
        ge = support_geom(model, problem.info["support"])
        lift, land = int(0.25 * T), int(PLACE_DESCENT_AT * T)
        steady = [p for p in pairs if set(p) != {gh, gs} and set(p) != {gh, ge}]
        def pairs_at(t: int) -> list:
            if gs == ge:  # lifted off and set down on the same support (the table)
                return steady + ([(gh, gs)] if lift < t < land else [])
            return steady + ([(gh, gs)] if t > lift else []) + ([(gh, ge)] if t < land else [])
    else:  # a reach excludes its target object; a posture move counts every pair
        g = model.object_geom(problem.info["object"]) if "object" in problem.info else None
        steady = [p for p in pairs if g not in p]
        pairs_at = lambda t: steady  # noqa: E731
    margin = min(st.task.margin_m for st in problem.tasks if isinstance(st.task, CollisionCost))
    # pairs already inside the margin at the start (a grasp's fingers near the table) are the
    # start's, not the plan's: they count once the first quarter of the motion is over
    model.set_q(b[0, :DOF])
    start_contacts = {frozenset(model.geom_id(n) for n in p.names)
                      for p in model.proximities(pairs, margin, with_jacobians=False)}
    lift = int(0.25 * T)
    clearance = np.inf
    tilt = 0.0
    sideways = 0.0  # a place's largest horizontal offset from its place during the descent
    descent = int(PLACE_DESCENT_AT * T) if "support" in problem.info else T + 1
    for t in range(T + 1):
        model.set_q(b[t, :DOF])
        if t >= descent:
            sideways = max(sideways, float(np.hypot(*(goal.evaluate(model)[0] - goal.target)[:2])))
        now = pairs_at(t)
        if t <= lift and start_contacts:
            now = [p for p in now if frozenset(p) not in start_contacts]
        clearance = min(clearance, model.min_distance(now, 0.2))
        if held is not None:
            _, R = model.object_pose(held)
            tilt = max(tilt, float(np.arccos(np.clip(R[2, 2], -1.0, 1.0))))
    reasons = []
    if not result.converged:
        reasons.append(f"AICO stopped: {result.stop_reason}")
    if err > tolerance_m:
        reasons.append(f"target not reached: final error {err:.3f} m")
    if clearance < margin - margin_slack_m:
        reasons.append(f"margin violated: clearance {clearance:.3f} m < {margin:.3f} m")
    if sideways > DESCENT_TOLERANCE_M:
        reasons.append(f"not lowered vertically: {sideways:.3f} m sideways during the descent")
    ok = not reasons
    return PlanReport(ok, "converged" if ok else "; ".join(reasons), err, float(clearance), tilt,
                      sideways)
