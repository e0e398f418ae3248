"""AICO against the direct whole-trajectory least-squares solution, damping, and the paper's
reach and place problems on the internal model (short horizons where the full one is not
needed)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pbi.belief import Belief, Configuration, KinematicModel
from pbi.control.eq8 import PhaseSpace
from pbi.control.tasks import CollisionCost
from pbi.control.tasks.base import TaskVariable
from pbi.control.tasks.limits import JointLimitCost
from pbi.errors import InputError, SettingError
from pbi.motion import warm_start
from pbi.motion.aico import START_PRECISION, AicoParameters, AicoSolver, solve
from pbi.motion.assessment import DESCENT_TOLERANCE_M
from pbi.motion.planner import (
    FIRST_START_SWEEPS,
    grasp_posture,
    plan_place,
    plan_posture,
    plan_reach,
)
from pbi.motion.problems import (
    PLACE_DESCENT_AT,
    PLACE_DESCENT_M,
    place_problem,
    reach_problem,
)
from pbi.motion.trajectory_problem import Problem, final_only
from pbi.motion.warm_start import initial_trajectory
from pbi.robot.description import ARM_DOF, DOF, HOME_Q
from pbi.sim.scene_belief import belief_from_scene
from pbi.world.scene import PAPER_SCENE, load_scene, random_scene

PAPER = PAPER_SCENE
n = DOF
#: the robot alone, for problems of linear task maps
ROBOT = KinematicModel([])


def robot_problem(x0: np.ndarray, T: int) -> Problem:
    return Problem(ROBOT, Belief([]), x0, T, [], PhaseSpace())


def scene_model(scene) -> tuple[KinematicModel, Belief]:
    belief = belief_from_scene(scene)
    return KinematicModel(belief.objects), belief


class LinearMap(TaskVariable):
    """phi = C q + d: a task variable with a linear map."""

    def __init__(self, C, d, **kw):
        self.dim = C.shape[0]
        self.C, self.d = C, d
        super().__init__(**kw)

    def compute(self, configuration):
        return self.C @ configuration.q + self.d, self.C


def direct_solution(prob: Problem) -> np.ndarray:
    """Minimise the whole-trajectory objective (start, transitions, tasks) by least squares."""
    T, ph = prob.T, prob.phase
    N = (T + 1) * 2 * n
    rows, rhs = [], []

    def block(t):
        return slice(t * 2 * n, (t + 1) * 2 * n)

    Z = np.zeros((2 * n, N))
    Z[:, block(0)] = np.sqrt(START_PRECISION) * np.eye(2 * n)
    rows.append(Z)
    rhs.append(np.sqrt(START_PRECISION) * prob.x0)
    Lw = np.linalg.cholesky(np.linalg.inv(ph.S)).T
    for t in range(1, T + 1):
        Z = np.zeros((2 * n, N))
        Z[:, block(t)] = Lw
        Z[:, block(t - 1)] = -Lw @ ph.A
        rows.append(Z)
        rhs.append(np.zeros(2 * n))
    for st in prob.tasks:
        C = st.task.C
        for t in range(T + 1):
            if st.rho[t] > 0:
                Z = np.zeros((C.shape[0], N))
                Z[:, t * 2 * n:t * 2 * n + n] = np.sqrt(st.rho[t]) * C
                rows.append(Z)
                rhs.append(np.sqrt(st.rho[t]) * (st.task.target - st.task.d))
            if st.nu[t] > 0:
                Z = np.zeros((C.shape[0], N))
                Z[:, t * 2 * n + n:(t + 1) * 2 * n] = np.sqrt(st.nu[t]) * C
                rows.append(Z)
                rhs.append(np.sqrt(st.nu[t]) * st.task.velocity_target)
    M, y = np.vstack(rows), np.concatenate(rhs)
    return np.linalg.solve(M.T @ M, M.T @ y).reshape(T + 1, 2 * n)


@pytest.mark.parametrize("schedule", ["sequential", "parallel"])
@pytest.mark.parametrize("seed", [0, 1])
def test_linear_task_maps_equal_the_direct_solution(seed, schedule):
    rng = np.random.default_rng(seed)
    T = 25
    x0 = np.r_[rng.normal(size=n) * 0.3, rng.normal(size=n) * 0.1]
    prob = robot_problem(x0, T)
    prob.schedule(LinearMap(rng.normal(size=(3, n)), rng.normal(size=3),
                            target=rng.normal(size=3)),
                  rho=final_only(1e5, T), nu=final_only(1e3, T))
    sparse = rng.uniform(0, 10, T + 1) * (rng.uniform(size=T + 1) > 0.5)
    prob.schedule(LinearMap(rng.normal(size=(5, n)), np.zeros(5),
                            target=rng.normal(size=5) * 0.1,
                            velocity_target=rng.normal(size=5) * 0.05), rho=sparse, nu=1.0)
    res = solve(prob, AicoParameters(schedule=schedule, tolerance=1e-9, max_sweeps=10,
                                     damping=0.0, min_damping=0.0))
    assert res.converged
    exact = direct_solution(prob)
    assert np.abs(res.b - exact).max() < 1e-6
    # the backward messages are those of the exact solution too: b_T's message is empty and
    # b_t = (S^-1 + V^-1 + R)^-1 (...) reproduces the direct solution at every slice
    assert not res.V_inv[T].any()


@pytest.fixture(scope="module")
def scene():
    return load_scene(PAPER)


@pytest.fixture(scope="module")
def reach_plan(scene):
    model, belief = scene_model(scene)
    return plan_reach(model, belief, HOME_Q, "r2", T=150), (model, belief)


def test_reach_converges_keeps_the_margin_and_wraps_the_fingers(reach_plan):
    plan, (model, belief) = reach_plan
    rep = plan.report
    assert plan.result.converged and rep.converged, rep.reason
    assert rep.final_error_m < 0.005
    assert rep.min_clearance_m >= 0.025  # every shape but the target object
    # the pre-grasp: each finger's distal segment a few centimetres from the object (the
    # proximal segments must clear the object's top rim by the margin, so the distal ones
    # end 4-7 cm away in this hand), the object's axis between the thumb and the two
    # opposing fingers, the tips below the object's top
    c = Configuration(model, belief, plan.result.b[-1, :n])
    g = model.object_geom("r2")
    for f in ("f1", "f2", "f3"):
        d = c.min_distance(model.pairs([(model.geom_id(f"{f}_dist_geom"), g)]))
        assert 0.025 < d < 0.07, (f, d)
    centre, _ = c.object_pose("r2")
    for f in ("f1", "f2", "f3"):
        assert c.site_position(f"{f}_tip")[2] < centre[2] + 0.05
    thumb = c.site_position("f2_tip")[:2] - centre[:2]
    others = (c.site_position("f1_tip")[:2] + c.site_position("f3_tip")[:2]) / 2 - centre[:2]
    assert thumb @ others < 0


@pytest.mark.parametrize("schedule", ["sequential", "parallel"])
@pytest.mark.parametrize("floor", [1e3, 0.0])
def test_damping_never_lets_the_accepted_cost_rise(scene, schedule, floor):
    """A cold start (no warm start, undamped at first) on a short reach: sweeps get rejected,
    each rejection raises the damping (from 0 to 1 without a floor), and the accepted cost
    never rises."""
    prob = reach_problem(*scene_model(scene), HOME_Q, "r2", T=60)
    res = solve(prob, AicoParameters(schedule=schedule, damping=0.0, min_damping=floor,
                                     max_sweeps=12))
    sweeps = res.sweeps
    accepted = [s.cost for s in sweeps if s.accepted]
    assert all(b <= a for a, b in zip(accepted, accepted[1:], strict=False))
    rejected = [s for s in sweeps if not s.accepted]
    assert rejected
    for s in rejected:
        if s.index + 1 < len(sweeps):
            assert sweeps[s.index + 1].damping == (max(10 * s.damping, floor) or 1.0)
    # what is returned is the last accepted sweep's beliefs
    assert res.cost == accepted[-1]


def test_place_keeps_the_held_object_upright(reach_plan):
    plan, _ = reach_plan
    model, belief = scene_model(load_scene(PAPER))
    q = grasp_posture(plan.result.b[-1, :n])
    place = plan_place(model, belief, q, "r2", "r1")
    assert place.report.converged, place.report.reason
    assert place.report.max_tilt_rad < 0.05
    assert place.report.final_error_m < 0.01
    assert place.report.min_clearance_m >= 0.02
    # the descent: from PLACE_DESCENT_AT on, the object is lowered from right above its place
    assert place.report.descent_offset_m <= DESCENT_TOLERANCE_M
    k = int(PLACE_DESCENT_AT * place.problem.T)
    above, _ = Configuration(model, belief, place.result.b[k, :n]).object_pose("r2")
    target = np.array(place.problem.info["target"])
    assert np.hypot(*(above - target)[:2]) < 0.01
    assert abs(above[2] - target[2] - PLACE_DESCENT_M) < 0.01


def test_a_place_with_the_fingers_closed_near_their_limits_converges_holding_them():
    """The demo's puton(r3): r1, a small cylinder, held with the distal finger joints 0.07 rad
    from their limits (inside LIM's 0.1 rad margin). The place holds the hand at its grasp
    posture all along and converges. With LIM on the held fingers too, the two tasks pulled
    them apart (they opened by about 0.03 rad), the cost stayed near 10^4 and AICO stopped at
    its sweep limit."""
    case = json.loads((Path(__file__).resolve().parent / "data" / "motion" /
                       "place_small_held.json").read_text())
    model, belief = scene_model(load_scene(PAPER))
    for obj, (pos, quat) in case["poses"].items():
        belief.set_object_pose(obj, np.array(pos), np.array(quat))
    q = np.array(case["q0"])
    assert (JointLimitCost(model.limits).distances(q)[[9, 11, 13]] < 0.08).all()
    place = plan_place(model, belief, q, case["held"], case["onto"])
    assert place.report.converged, place.report.reason
    assert place.report.keeps_margin
    hand = place.result.b[:, ARM_DOF:n]
    assert np.abs(hand - q[ARM_DOF:]).max() < 0.005  # the grasp is held


def test_unknown_object_is_an_input_error(scene):
    with pytest.raises(InputError, match="'zz'"):
        reach_problem(*scene_model(scene), HOME_Q, "zz")


def test_a_covered_object_ends_unconverged_with_a_reason(scene):
    """g1 lies under r1: the hand cannot reach its centre without entering the margin."""
    plan = plan_reach(*scene_model(scene), HOME_Q, "g1", T=60,
                      params=AicoParameters(max_sweeps=6))
    assert not plan.report.converged
    assert "margin violated" in plan.report.reason or "not reached" in plan.report.reason
    model = plan.problem.model
    assert len(plan.report.closest) == 2 and "obj_r1_col" in plan.report.closest
    assert model.object_of_geom("obj_r1_col") == "r1" and model.object_of_geom("palm") is None


def test_place_warm_start_lifts_the_object_before_carrying_it(reach_plan):
    """The place's warm start: at a quarter of the horizon the held object stands right above
    where it started, at the carry height (the higher of start and target plus the approach
    height); at the end it is at the target."""
    plan, _ = reach_plan
    model, belief = scene_model(load_scene(PAPER))
    q = grasp_posture(plan.result.b[-1, :n])
    c = Configuration(model, belief, q)
    belief.hold(c.grasp("r2"))
    start, _ = c.object_pose("r2")
    prob = place_problem(model, belief, q, "r2", "r1", T=100)
    target = np.array(prob.info["target"])
    init = initial_trajectory(prob)
    assert init.shape == (101, 2 * n)
    np.testing.assert_allclose(init[0], prob.x0)
    c.update(init[25, :n])
    lifted, _ = c.object_pose("r2")
    assert np.linalg.norm(lifted[:2] - start[:2]) < 0.01
    top = max(start[2], target[2]) + prob.info["approach_m"]
    assert abs(lifted[2] - top) < 0.01
    c.update(init[-1, :n])
    assert np.linalg.norm(c.object_pose("r2")[0] - target) < 0.01
    np.testing.assert_allclose(init[-1, n:], 0.0, atol=1e-12)


def test_posture_move_from_a_pre_grasp_keeps_the_margin(reach_plan, scene):
    """From the pre-grasp of r2 back to home: the arm's joints end at home at rest, and no
    pair but those inside the margin at the start (the fingers around r2) comes closer than
    the margin along the way."""
    reach, _ = reach_plan
    q0 = reach.result.b[-1, :n]
    plan = plan_posture(*scene_model(scene), q0, HOME_Q, T=150)
    assert plan.report.converged, plan.report.reason
    assert plan.report.min_clearance_m >= 0.025
    np.testing.assert_allclose(plan.result.b[-1, :ARM_DOF], HOME_Q[:ARM_DOF], atol=0.01)
    np.testing.assert_allclose(plan.result.b[-1, n:], 0.0, atol=0.02)


def _linear_problem(seed: int, T: int = 12) -> Problem:
    rng = np.random.default_rng(seed)
    x0 = np.r_[rng.normal(size=n) * 0.3, rng.normal(size=n) * 0.1]
    prob = robot_problem(x0, T)
    prob.schedule(LinearMap(rng.normal(size=(3, n)), rng.normal(size=3),
                            target=rng.normal(size=3), velocity_target=rng.normal(size=3)),
                  rho=rng.uniform(0, 10, T + 1), nu=final_only(1e3, T))
    prob.schedule(LinearMap(rng.normal(size=(2, n)), np.zeros(2), target=rng.normal(size=2)),
                  rho=final_only(1e4, T))
    return prob


def _exact_task_cost(prob: Problem, x: np.ndarray) -> float:
    total = 0.0
    for st in prob.tasks:
        C, d = st.task.C, st.task.d
        for t in range(1, prob.T + 1):
            e = st.task.target - (C @ x[t, :n] + d)
            ev = st.task.velocity_target - C @ x[t, n:]
            total += st.rho[t] * float(e @ e) + st.nu[t] * float(ev @ ev)
    return total


def test_the_stacked_trajectory_cost_is_the_sum_of_the_slices_costs():
    """costs(): the quadratic model of every slice's linearisation, evaluated stacked over the
    slices, equals the task cost summed slice by slice (exact for linear maps, also away from
    the linearisation point), and the control cost is sum_t (x_t - A x_{t-1})^T W^-1 (...)."""
    prob = _linear_problem(3)
    rng = np.random.default_rng(4)
    x = rng.normal(size=(prob.T + 1, 2 * n)) * 0.2
    x[0] = prob.x0
    # one linearisation per slice
    s = AicoSolver(prob, AicoParameters(relinearise_rad=10.0), init=x)
    task, control = s.costs(s.xhat)
    assert task == pytest.approx(_exact_task_cost(prob, x), rel=1e-10)
    # move the estimate (within relinearise_rad): the cached linearisations predict the cost
    s.xhat[1:] += rng.normal(size=(prob.T, 2 * n)) * 0.05
    task2, _ = s.costs(s.xhat)
    assert task2 == pytest.approx(_exact_task_cost(prob, s.xhat), rel=1e-10)
    lin = s.linearisation
    assert task2 == pytest.approx(sum(lin.linearise(s.xhat, t).cost(s.xhat[t])
                                      for t in range(1, prob.T + 1)), rel=1e-12)
    W_inv = np.linalg.inv(prob.phase.S)
    d = x[1:] - x[:-1] @ prob.phase.A.T
    assert control == pytest.approx(sum(float(v @ W_inv @ v) for v in d), rel=1e-8)


def test_the_message_updates_equal_their_moment_forms():
    """The forward and backward updates in information form ([P p] arrays) against the
    moment forms s_t = A Shat (S^-1 s + r), S_t = W + A Shat A^T, Shat = (S^-1 + R)^-1 and
    v_t = A^-1 Vhat (V^-1 v + r), V_t = A^-1 (W + Vhat) A^-T, Vhat = (V^-1 + R)^-1."""
    prob = _linear_problem(5)
    s = AicoSolver(prob, AicoParameters(damping=0.0, min_damping=0.0))
    ph = prob.phase
    rng = np.random.default_rng(6)

    def spd():
        G = rng.normal(size=(2 * n, 2 * n))
        return G @ G.T + np.eye(2 * n)

    t = 5
    for P_prev, R_prev in ((spd(), spd()), (spd(), np.zeros((2 * n, 2 * n)))):
        m, r = rng.normal(size=2 * n), rng.normal(size=2 * n)
        s.Sinv[t - 1], s.Sinv_s[t - 1] = P_prev, P_prev @ m
        s.R[t - 1], s.r[t - 1] = R_prev, r
        s._forward(t)
        S_hat = np.linalg.inv(P_prev + R_prev)
        S_t = ph.S + ph.A @ S_hat @ ph.A.T
        s_t = ph.A @ S_hat @ (P_prev @ m + r)
        np.testing.assert_allclose(np.linalg.inv(s.Sinv[t]), S_t, rtol=1e-8, atol=1e-12)
        np.testing.assert_allclose(np.linalg.solve(s.Sinv[t], s.Sinv_s[t]), s_t, rtol=1e-7,
                                   atol=1e-9)
        s.Vinv[t + 1], s.Vinv_v[t + 1] = P_prev, P_prev @ m
        s.R[t + 1], s.r[t + 1] = R_prev, r
        s._backward(t)
        V_hat = np.linalg.inv(P_prev + R_prev)
        V_t = ph.A_inv @ (ph.S + V_hat) @ ph.A_inv.T
        v_t = ph.A_inv @ V_hat @ (P_prev @ m + r)
        np.testing.assert_allclose(np.linalg.inv(s.Vinv[t]), V_t, rtol=1e-8, atol=1e-12)
        np.testing.assert_allclose(np.linalg.solve(s.Vinv[t], s.Vinv_v[t]), v_t, rtol=1e-7,
                                   atol=1e-9)


def test_gauss_newton_ik_solves_the_regularised_least_squares_problem():
    """On a linear map the damped Gauss-Newton inverse kinematics is the minimiser of
    rho |y* - C q - d|^2 + mu |q - q_start|^2 (one step; the next ones do not move)."""

    rng = np.random.default_rng(7)
    C, d, y = rng.normal(size=(3, n)) * 0.1, rng.normal(size=3) * 0.01, rng.normal(size=3) * 0.01
    task = LinearMap(C, d, target=y)
    c = Configuration(ROBOT, Belief([]))
    q_start = rng.normal(size=n) * 0.1
    rho, mu = 1e5, warm_start.IK_REGULARISER
    x = warm_start._ik_gauss_newton(c, PhaseSpace(), np.r_[q_start, np.ones(n)], [(task, rho)], 5)
    exact = np.linalg.solve(rho * C.T @ C + mu * np.eye(n), rho * C.T @ (y - d) + mu * q_start)
    np.testing.assert_allclose(x[:n], exact, atol=1e-10)
    np.testing.assert_array_equal(x[n:], 0.0)


def test_levenberg_marquardt_ik_ends_at_the_tasks_minimum_nearest_its_start():
    """On a linear map with fewer rows than joints, Levenberg-Marquardt's damped steps reach
    y* exactly (the anchored Gauss-Newton stops short of it) and move q only in the rows'
    span: the end is the solution nearest q_start, q_start + C^+ (y* - C q_start - d)."""

    rng = np.random.default_rng(8)
    C, d, y = rng.normal(size=(3, n)) * 0.1, rng.normal(size=3) * 0.01, rng.normal(size=3) * 0.01
    task = LinearMap(C, d, target=y)
    c = Configuration(ROBOT, Belief([]))
    q_start = rng.normal(size=n) * 0.1
    x = warm_start._ik_levenberg_marquardt(c, PhaseSpace(), np.r_[q_start, np.ones(n)],
                                           [(task, 1e5)], 200)
    nearest = q_start + np.linalg.pinv(C) @ (y - C @ q_start - d)
    # it stops once no joint moves 1e-5 rad in a step
    np.testing.assert_allclose(x[:n], nearest, atol=2e-5)
    np.testing.assert_array_equal(x[n:], 0.0)
    anchored = warm_start._ik_gauss_newton(c, PhaseSpace(), np.r_[q_start, np.zeros(n)],
                                           [(task, 1e5)], 200)
    assert np.linalg.norm(C @ anchored[:n] + d - y) > 1e-4


def test_the_warm_start_path_follows_the_model_dynamics():
    """_through: the velocities are the joint angles' backward differences, so that
    x_t - A x_{t-1} = B u for some u (its position part is tau times its velocity part); the
    path passes its waypoints, is at rest at both ends and holds the last waypoint."""
    rng = np.random.default_rng(8)
    T, tau = 60, 0.01
    wps = [(0, rng.normal(size=n)), (20, rng.normal(size=n)), (45, rng.normal(size=n)),
           (T, rng.normal(size=n))]
    x = warm_start._through(wps, T, tau)
    A = PhaseSpace().A
    res = x[1:] - x[:-1] @ A.T
    np.testing.assert_allclose(res[:, :n], tau * res[:, n:], atol=1e-12)
    for t, q in wps[:-1]:
        np.testing.assert_allclose(x[t, :n], q, atol=1e-12)
    np.testing.assert_allclose(x[T, :n], wps[-1][1], atol=1e-12)
    np.testing.assert_allclose(x[T - 1, :n], wps[-1][1], atol=1e-12)
    np.testing.assert_array_equal(x[T, n:], 0.0)
    np.testing.assert_array_equal(x[0, n:], 0.0)


def test_a_backward_message_that_is_not_positive_definite_is_an_error_naming_its_slice():
    """The compiled backward pass stops at the first slice whose W^-1 + V^-1 + R is not
    positive definite and says which; the messages above it are kept."""
    prob = _linear_problem(13, T=10)
    s = AicoSolver(prob)
    for t in range(1, prob.T + 1):
        s._set_message(t)
    s.R[6] -= 1e9 * np.eye(2 * n)  # an indefinite task message at slice 6
    with pytest.raises(np.linalg.LinAlgError, match="slice 6"):
        s._backward_pass()
    assert np.all(np.isfinite(s.Vinv[6:]))
    assert np.abs(s.Vinv[7]).max() > 0.0


def test_a_phase_space_other_than_the_double_integrator_is_an_error():
    prob = _linear_problem(14)
    prob.phase.A = prob.phase.A.copy()
    prob.phase.A[0, 1] = 0.5
    with pytest.raises(ValueError, match="A ="):
        solve(prob)


def test_the_result_carries_the_warm_starts_cost():
    """start_cost: the cost the first sweep must improve on (task + control of the warm
    start, as costs() gives it), known before the first sweep ends; None without a warm
    start."""
    prob = _linear_problem(15)
    rng = np.random.default_rng(16)
    x = rng.normal(size=(prob.T + 1, 2 * n)) * 0.1
    x[0] = prob.x0
    res = solve(prob, init=x)
    assert res.start_cost == pytest.approx(sum(AicoSolver(prob, init=x).costs(x)), rel=1e-12)
    assert 0.0 < res.start_wall_s <= res.sweeps[0].wall_s
    assert res.sweeps[0].cost < res.start_cost
    cold = solve(prob)
    assert cold.start_cost is None and cold.start_wall_s is None


def test_an_unknown_schedule_is_an_error():
    prob = _linear_problem(9)
    with pytest.raises(ValueError, match="schedule"):
        solve(prob, AicoParameters(schedule="random"))


def test_the_planned_task_message_leaves_the_live_tasks_out():
    """task_message(t, "plan"): the message of the non-live tasks only, for linear maps
    R = blockdiag(rho C^T C, nu C^T C), r = (rho C^T (y* - d), nu C^T ydot*)."""
    prob = _linear_problem(10)
    prob.tasks[1].live = True
    s = AicoSolver(prob)
    t = prob.T
    R, r, _ = s.linearisation.task_message(s.xhat, t, which="plan")
    st = prob.tasks[0]
    C, d, task = st.task.C, st.task.d, st.task
    R_exp = np.zeros((2 * n, 2 * n))
    R_exp[:n, :n] = st.rho[t] * C.T @ C
    R_exp[n:, n:] = st.nu[t] * C.T @ C
    r_exp = np.r_[st.rho[t] * C.T @ (task.target - d), st.nu[t] * C.T @ task.velocity_target]
    np.testing.assert_allclose(R, R_exp, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(r, r_exp, rtol=1e-10, atol=1e-10)
    R_all, _, _ = s.linearisation.task_message(s.xhat, t)
    assert not np.allclose(R_all, R_exp)
    # all slices at once (what the result carries for execution): the same messages
    R_plan, r_plan = s.linearisation.planned_messages(s.xhat)
    for t in range(prob.T + 1):
        R_t, r_t, _ = s.linearisation.task_message(s.xhat, t, which="plan")
        np.testing.assert_allclose(R_plan[t], R_t, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(r_plan[t], r_t, rtol=1e-12, atol=1e-12)


def test_the_unrolled_beliefs_equal_those_of_the_forward_and_backward_messages():
    """For fixed task messages, b_t = (W^-1 + V_t^-1 + R_t)^-1 (W^-1 A b_{t-1} + V_t^-1 v_t +
    r_t) from b_0 = x_0 (the parallel schedule) equals (S_t^-1 + V_t^-1 + R_t)^-1 (S_t^-1 s_t +
    V_t^-1 v_t + r_t) of the forward and backward messages, at every slice."""
    prob = _linear_problem(11, T=20)
    rng = np.random.default_rng(12)
    x = rng.normal(size=(prob.T + 1, 2 * n)) * 0.1
    x[0] = prob.x0
    s = AicoSolver(prob, AicoParameters(damping=1e2), init=x)
    T = prob.T
    for t in range(1, T + 1):
        s._set_message(t)
    for t in range(1, T + 1):
        s._forward(t)
    s._backward_pass()
    messages = np.array([s._belief(t) for t in range(1, T + 1)])
    s._unroll()
    # the forward messages start at N(x_0, 1e-12 I), which the chain moves by ~1e-7; the
    # unrolled beliefs start at x_0 exactly (as the direct solution's tolerance, 1e-6)
    np.testing.assert_allclose(s.b[1:], messages, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(s.b[0], prob.x0)


@pytest.mark.parametrize("which", ["reach", "place", "place held still"])
def test_linearising_many_slices_at_once_equals_one_by_one(scene, reach_plan, which):
    """linearise_many (each task evaluated for all slices in one go, the linearisations of
    slices with the same tasks stacked) gives every slice the linearisation that linearise
    gives it alone: the same task values, Jacobians, task message and quadratic model. Held
    still at the start of a place, the object stands on its support: once the first quarter
    is over, that pair is inside the margin and COL is evaluated exactly there."""
    model, belief = scene_model(scene)
    if which == "reach":
        prob = reach_problem(model, belief, HOME_Q, "r2", T=60)
    else:
        q = grasp_posture(reach_plan[0].result.b[-1, :n])
        belief.hold(Configuration(model, belief, q).grasp("r2"))
        prob = place_problem(model, belief, q, "r2", "r1", T=60)
    if which == "place held still":
        init = np.repeat(prob.x0[None, :], prob.T + 1, axis=0)
    else:
        init = initial_trajectory(prob)
    batched, single = AicoSolver(prob, init=init), AicoSolver(prob, init=init)
    ts = list(range(1, prob.T + 1))
    batched.linearisation.linearise_many(batched.xhat, ts)
    col = next(k for k, st in enumerate(prob.tasks) if isinstance(st.task, CollisionCost))
    touching = 0
    for t in ts:
        a, b = batched.linearisation.lin[t], single.linearisation.linearise(single.xhat, t)
        assert [k for k, _, _ in a.items] == [k for k, _, _ in b.items]
        for (k, phi_a, J_a), (_, phi_b, J_b) in zip(a.items, b.items, strict=True):
            np.testing.assert_allclose(phi_a, phi_b, rtol=1e-12, atol=1e-15)
            np.testing.assert_allclose(J_a, J_b, rtol=1e-12, atol=1e-15)
            touching += k == col and phi_a[0] > 0.0
        np.testing.assert_allclose(a.Ra, b.Ra, rtol=1e-10, atol=1e-8)
        np.testing.assert_allclose(a.gq, b.gq, rtol=1e-10, atol=1e-8)
        assert a.cq == pytest.approx(b.cq, rel=1e-10, abs=1e-12)
        assert a.cv == pytest.approx(b.cv, rel=1e-10, abs=1e-12)
    if which == "place held still":
        assert touching > 0


def test_a_lying_cylinder_is_reached_across_and_its_place_stands_it_up(scene):
    """r2 lying on the table, its axis at yaw 2.0: the reach is the across grasp (the thumb
    beyond the end nearer the base, the fingers 120 degrees from it on either side, all at the
    axis's height), and it plans within the margin with every fingertip at its place; held
    that way, the place's uprightness waits for the lift and the held end is turned up."""
    import math

    from pbi.motion.problems import (
        LYING_GRIP_ALONG,
        LYING_GRIP_DZ_M,
        LYING_TIP_RADIUS_M,
        PLACE_LIFT_AT,
        STAND_UP_GAP_M,
    )

    model, belief = scene_model(scene)
    yaw = 2.0
    axis = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    # z -> axis: a quarter turn about the horizontal direction across the axis
    across = np.cross([0.0, 0.0, 1.0], axis)
    quat = np.r_[math.cos(math.pi / 4), math.sin(math.pi / 4) * across]
    centre = np.array([0.5, 0.02, 0.034])
    belief.set_object_pose("r2", centre, quat)
    c = Configuration(model, belief, HOME_Q)
    assert np.allclose(c.object_pose("r2")[1][:, 2], axis, atol=1e-9)
    prob = reach_problem(model, belief, HOME_Q, "r2")
    assert prob.info["lying"]
    held = prob.info["end"] * axis
    assert held[:2] @ centre[:2] < 0  # the end nearer the base
    grip = centre + LYING_GRIP_ALONG * 0.10 * held + [0.0, 0.0, LYING_GRIP_DZ_M]
    tips = {st.task.name: st.task.target for st in prob.tasks if st.task.name.startswith("tip(")}
    assert np.allclose(tips["tip(f2)"], grip + LYING_TIP_RADIUS_M * held)
    for f in ("tip(f1)", "tip(f3)"):
        d = tips[f] - grip
        assert d[2] == pytest.approx(0.0, abs=1e-12)
        assert np.linalg.norm(d) == pytest.approx(LYING_TIP_RADIUS_M)
        assert d @ held == pytest.approx(-0.5 * LYING_TIP_RADIUS_M)
    assert (tips["tip(f1)"] - grip) @ across * ((tips["tip(f3)"] - grip) @ across) < 0
    plan = plan_reach(model, belief, HOME_Q, "r2")
    assert plan.report.usable, plan.report.reason
    end = Configuration(model, belief, plan.result.b[-1, :n])
    tip = {f: end.site_position(f"{f}_tip") - centre for f in ("f1", "f2", "f3")}
    assert tip["f2"] @ held > 0.05 + 0.01  # the thumb beyond the held end's face
    assert (tip["f1"] @ across) * (tip["f3"] @ across) < 0  # the fingers either side
    for f in ("f1", "f3"):
        assert abs(tip[f] @ across) > 0.034 + 0.009  # clear of the side
        assert abs(tip[f][2]) < 0.015  # about the axis's height
    # held across at the pre-grasp: the place stands it up, the held end up
    q = grasp_posture(plan.result.b[-1, :n])
    belief.hold(Configuration(model, belief, q).grasp("r2"))
    place = place_problem(model, belief, q, "r2", "t", table_xy=(0.55, 0.0))
    assert place.info["stand_up"]
    T = place.T
    by_name = {st.task.name: st for st in place.tasks}
    up = by_name["held end up"]
    assert up.task.target[0] == 1.0 or up.task.target[0] == -1.0
    lift = int(PLACE_LIFT_AT * T)
    for name in ("held end up", "UP1", "UP2"):
        assert np.all(by_name[name].rho[:lift + 1] == 0.0) and by_name[name].rho[-1] > 0
    # laid down instead: its axis horizontal all along, its centre ends one radius (and the
    # gap) above the table, and the plan keeps it so
    flat = plan_place(model, belief, q, "r2", "t", table_xy=(0.5, 0.0), lay_down=True)
    assert flat.problem.info["lay_down"] and "stand_up" not in flat.problem.info
    names = {st.task.name for st in flat.problem.tasks}
    assert "on its side" in names and not names & {"UP1", "UP2", "held end up"}
    assert flat.report.usable, flat.report.reason
    target = np.array(flat.problem.info["target"])
    assert target[2] == pytest.approx(0.034 + STAND_UP_GAP_M)
    for t in range(0, T + 1, 40):
        pose = Configuration(model, belief, flat.result.b[t, :n]).object_pose("r2")
        assert abs(pose[1][2, 2]) < 0.2, t  # the axis within 12 degrees of horizontal
    assert np.linalg.norm(pose[0] - target) < 0.01
    with pytest.raises(SettingError, match="lay_down"):
        place_problem(model, belief, q, "r2", "g1", lay_down=True)


def test_a_one_shot_reach_starts_over_from_eq8_where_its_first_warm_start_fails():
    """The reach's Levenberg-Marquardt warm start leads AICO nowhere for g3 in
    random_scene(6, 2) (50 sweeps end at 2.3 cm clearance); after FIRST_START_SWEEPS the plan
    starts over from Eq. 8's and converges. The paper scene's r2 needs no second start."""
    model, belief = scene_model(random_scene(6, 2))
    first = warm_start.initial_trajectory(reach_problem(model, belief, HOME_Q, "g3"))
    res = solve(reach_problem(model, belief, HOME_Q, "g3"),
                AicoParameters(schedule="parallel", damping=1e3, max_sweeps=FIRST_START_SWEEPS),
                init=first)
    assert not res.converged
    plan = plan_reach(model, belief, HOME_Q, "g3")
    assert plan.restarted and plan.report.converged and plan.report.min_clearance_m >= 0.025
    model, belief = scene_model(load_scene(PAPER))
    plan = plan_reach(model, belief, HOME_Q, "r2")
    assert not plan.restarted and plan.report.converged
