"""Anytime plans (pbi/motion/anytime.py): the first window, the switch, the stitched plan."""

from __future__ import annotations

import copy

import numpy as np
import pytest

from pbi.belief import Configuration, KinematicModel
from pbi.control.runner import Controller
from pbi.control.tasks import COLLISION_MARGIN_M, CollisionCost
from pbi.errors import SettingError
from pbi.motion.anytime import (
    AnytimeSettings,
    plan_anytime,
    stitch,
    sub_problem,
    window_clearance,
)
from pbi.motion.assessment import MARGIN_SLACK_M
from pbi.motion.planner import PLAN_PARAMETERS, grasp_posture
from pbi.motion.problems import place_problem, reach_problem
from pbi.motion.trajectory_problem import Problem
from pbi.robot.description import DOF, HOME_Q
from pbi.sim.scene_belief import belief_from_scene
from pbi.world.scene import PAPER_SCENE, load_scene

PAPER = PAPER_SCENE


@pytest.fixture(scope="module")
def plans():
    """The anytime reach of r2 from home and the place of r2 onto r1 from its end."""
    belief = belief_from_scene(load_scene(PAPER))
    model = KinematicModel(belief.objects)
    reach = plan_anytime(reach_problem(model, belief, HOME_Q, "r2"), PLAN_PARAMETERS)
    q = grasp_posture(reach.result.b[-1, :DOF])
    belief.hold(Configuration(model, belief, q).grasp("r2"))
    place = plan_anytime(place_problem(model, belief, q, "r2", "r1"), PLAN_PARAMETERS)
    return {"reach": reach, "place": place}


@pytest.mark.parametrize("which", ["reach", "place"])
def test_the_first_window_converged_and_keeps_the_margin(plans, which):
    plan = plans[which]
    assert plan.fallback is None
    w = plan.window
    assert w.converged and w.stop_reason == "converged"
    accepted = [s for s in w.sweeps if s.accepted]
    # the window's costs settled: the last accepted sweep changed the joints by less than the
    # tolerance and the (task and control) cost by less than the relative tolerance
    assert accepted[-1].change < PLAN_PARAMETERS.tolerance
    previous = accepted[-2].cost if len(accepted) > 1 else w.start_cost
    assert previous - accepted[-1].cost <= PLAN_PARAMETERS.cost_tolerance * abs(previous)
    assert plan.window_clearance_m >= COLLISION_MARGIN_M - MARGIN_SLACK_M


def _command(plan, state: np.ndarray, t: int, message) -> np.ndarray:
    """The command (q_t) Eq. 8 gives at step t from ``state`` with the live tasks as slice t
    has them and the backward message ``message`` (as pbi.motion.execution does)."""
    tasks = []
    for st in plan.problem.tasks:
        if st.live:
            task = copy.copy(st.task_at(t))
            task.rho, task.nu = st.rho[t], st.nu[t]
            tasks.append(task)
    c = Controller(plan.problem.model, plan.problem.belief, tasks, plan.problem.phase.params)
    c.x = state.copy()
    return c.step(message)[:DOF]


@pytest.mark.parametrize("which", ["reach", "place"])
def test_the_switch_to_the_refined_plan_does_not_jump(plans, which):
    plan = plans[which]
    ts = plan.switch
    # the refinement starts from the window's predicted state at the switch, exactly
    assert np.array_equal(plan.refined.b[0], plan.window.b[ts])
    assert np.array_equal(plan.result.b[: ts + 1], plan.window.b[: ts + 1])
    assert np.array_equal(plan.result.b[ts + 1:], plan.refined.b[1:])
    # at the switch the command from the same state under the window's message of slice
    # ts+1 and under the refinement's of its slice 1 differ by far less than one step moves
    state = plan.window.b[ts]
    old = _command(plan, state, ts + 1, plan.window.feedback(ts + 1))
    new = _command(plan, state, ts + 1, plan.result.feedback(ts + 1))
    np.testing.assert_array_equal(plan.result.feedback(ts + 1).V_inv,
                                  plan.refined.feedback(1).V_inv)
    step = np.abs(new - state[:DOF]).max()
    jump = np.abs(new - old).max()
    assert jump < 1e-4, jump  # rad: a tenth of a milliradian
    assert jump < 2e-2 * step, (jump, step)


@pytest.mark.parametrize("which", ["reach", "place"])
def test_the_anytime_plan_keeps_the_margin_and_reaches_its_goal(plans, which):
    plan = plans[which]
    assert plan.report.converged, plan.report.reason
    assert plan.report.min_clearance_m >= COLLISION_MARGIN_M
    assert plan.report.final_error_m < 0.005
    assert plan.result.b.shape == (plan.problem.T + 1, 2 * DOF)
    tm = plan.timing
    assert tm.routine_s == pytest.approx(tm.first_motion_s + tm.execution_s + tm.wait_s)
    assert tm.execution_s == pytest.approx(plan.problem.T * plan.problem.phase.params.tau_s)


def test_the_window_clearance_is_the_collision_tasks_clearance_slice_by_slice(plans):
    """Screened over all slices at once, it equals each slice's collision task (with that
    slice's pair mask) queried alone; a 10 cm margin puts pairs inside it."""
    plan = plans["place"]  # its collision task switches pairs off at the start and the end
    prob, b = plan.problem, plan.result.b
    probe = Problem(prob.model, prob.belief, prob.x0, prob.T, [], prob.phase)
    for st in prob.tasks:
        if isinstance(st.task, CollisionCost):
            wide = copy.copy(st.task)
            wide.margin_m = 0.1
            probe.schedule(wide, st.rho, st.nu, st.live, st.pair_masks)
    c = Configuration(prob.model, prob.belief)
    naive = np.inf
    for t in range(prob.T + 1):
        c.update(b[t, :DOF])
        naive = min(naive, *(st.task_at(t).clearance(c) for st in probe.tasks))
    assert naive < 0.05
    assert window_clearance(probe, b, prob.T) == pytest.approx(naive, abs=1e-12)


def test_anytime_plans_are_deterministic(plans):
    belief = belief_from_scene(load_scene(PAPER))
    model = KinematicModel(belief.objects)
    again = plan_anytime(reach_problem(model, belief, HOME_Q, "r2"), PLAN_PARAMETERS)
    np.testing.assert_array_equal(again.result.b, plans["reach"].result.b)
    np.testing.assert_array_equal(again.result.V_inv_v, plans["reach"].result.V_inv_v)


def test_a_sub_problem_has_the_slices_precisions_and_masks(plans):
    prob = plans["place"].problem
    part = sub_problem(prob, 50, prob.T, plans["place"].window.b[50])
    assert part.T == prob.T - 50
    for st, sub in zip(prob.tasks, part.tasks, strict=True):
        assert sub.task is st.task and sub.live == st.live
        np.testing.assert_array_equal(sub.rho, st.rho[50:])
        np.testing.assert_array_equal(sub.nu, st.nu[50:])
        if st.pair_masks is not None:
            np.testing.assert_array_equal(sub.pair_masks, st.pair_masks[50:])
    with pytest.raises(ValueError, match="first < last"):
        sub_problem(prob, 10, 10, prob.x0)


def test_stitching_needs_the_tail_to_start_at_the_switch(plans):
    plan = plans["reach"]
    with pytest.raises(ValueError, match="start from the head's state"):
        stitch(plan.window, plan.refined, plan.switch + 1)


def test_a_window_that_has_not_converged_falls_back_to_the_one_shot_plan(plans):
    prob = plans["place"].problem  # its window needs two sweeps
    plan = plan_anytime(prob, PLAN_PARAMETERS, AnytimeSettings(window_sweeps=1))
    assert plan.fallback == "window not converged (max_sweeps)"
    assert plan.refined is None and plan.timing.wait_s == 0.0
    assert plan.result.b.shape == (prob.T + 1, 2 * DOF) and plan.report.converged


def test_bad_anytime_settings_are_setting_errors():
    with pytest.raises(SettingError, match="switch"):
        AnytimeSettings(window=50, switch=50)
    with pytest.raises(SettingError, match="window_sweeps"):
        AnytimeSettings(window_sweeps=0)
    with pytest.raises(SettingError, match="warm_start_ik"):
        AnytimeSettings(warm_start_ik="newton")
