"""End to end in simulation: a short collection and one agent step with the real motor stack.

Slow by nature (AICO, physics, perception): kept to the fewest transitions that show the
pieces fit together. Success is judged against the simulator's ground truth here, and only here.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from pbi.agent.loop import AgentSettings, InProcessPlanner, run_agent
from pbi.reasoning.goals import goal_from_json
from pbi.reasoning.planner import PlannerSettings
from pbi.sim.collect import (
    CollectConfig,
    CollectionPolicy,
    ExecutorSpec,
    collect,
)
from pbi.sim.executor import SimExecutor
from pbi.symbols.experience import read_experiences
from pbi.symbols.literal import parse_atom
from pbi.symbols.rules import load_rules
from pbi.world.scene import PAPER_SCENE, load_scene

FORMATS = Path(__file__).resolve().parent / "data" / "formats"  # example files of docs/formats.md


@pytest.mark.physics
def test_collection_in_simulation_two_transitions(tmp_path):
    cfg = CollectConfig(seed=2, episode_length=2, objects_min=2, objects_max=2,
                        policy=CollectionPolicy(p_off_policy=0.0),
                        executor=ExecutorSpec("sim-ground-truth"))
    out = tmp_path / "exp.jsonl"
    assert collect(2, out, cfg) == 2
    exps = list(read_experiences(out))
    assert exps[0].action.name == "grab"  # the hand is empty at the start
    assert exps[0].next == exps[1].state
    held = [a for a in exps[0].next.facts if a.name == "inhand"]
    # on-policy: puton once the grasp worked, grab again when it did not
    assert exps[1].action.name == ("puton" if held else "grab")
    if held:  # the object is in hand and then no longer
        assert not [a for a in exps[1].next.facts if a.name == "inhand"]


@pytest.mark.physics
@pytest.mark.render
def test_an_action_on_a_hypothesised_object_does_not_move_the_robot():
    """A state may hold hypothesised objects (a support the camera did not see, "h1"): a
    random policy or a planner can choose grab(h1) or puton(h1). The robot does not move and
    says why, as for a grab with a full hand."""
    executor = SimExecutor(seed=0)
    try:
        executor.reset(load_scene(PAPER_SCENE))
        q0 = executor.robot.read_joints().q.copy()
        for text in ("grab(h1)", "grab(t)"):
            executor.act(parse_atom(text))
            report = executor.report
            assert report["success"] is False and report["execution_s"] == 0.0
            assert text[5:-1] in report["not_attempted"], report
        assert abs(executor.robot.read_joints().q - q0).max() < 1e-3
    finally:
        executor.close()


@pytest.mark.physics
@pytest.mark.render
def test_one_agent_step_in_simulation_with_perception(tmp_path, request):
    scene = load_scene(PAPER_SCENE)
    rules = load_rules(FORMATS / "rules_blocks.json")
    goal = goal_from_json({"builtin": "clearance"})
    settings = AgentSettings(planning=PlannerSettings(samples=200))
    planner = InProcessPlanner(rules, goal, settings, seed=0)
    executor = SimExecutor(seed=0)
    try:
        start = scene.initial_poses()
        summary = run_agent(executor, scene, goal, planner.decide, tmp_path, max_steps=1)
        lines = [json.loads(x) for x in (tmp_path / "steps.jsonl").read_text().splitlines()]
        lines = [x for x in lines if x["step"] != "look"]  # views taken to check the belief
        assert len(lines) == 2 and summary.steps == 1
        step = lines[1]
        action = step["action"]
        assert action.startswith("grab(")  # nothing is in hand at the start
        res = step["result"]
        assert res["executor"] == "sim" and res["action"] == action
        assert isinstance(res["success"], bool) and res["compute_s"] > 0
        oid = action[5:-1]
        z_now = executor.robot.debug_ground_truth_poses()[oid][0][2]
        if res["success"]:
            assert z_now > start[oid].pos[2] + 0.02  # really lifted
            assert f"inhand({oid})" in step["next"]["facts"]
        else:
            assert res["reason"] in ("unreachable", "no_contact", "slip", "collision", "timeout")
    finally:
        executor.close()



def _clear_on_truth(scene_file: str, tmp_path: Path, max_steps: int):
    """Run the agent (clearance, the packaged rules, seed 0) in simulation on a scene of
    ``tests/data/agent``: the summary, the lines of steps.jsonl and the simulator's true state
    at the end."""
    from pbi.data import find_file
    from pbi.sim.judge import truth_state

    scene = load_scene(Path(__file__).resolve().parent / "data" / "agent" / scene_file)
    rules = load_rules(find_file("rules", "blocksworld", "rules"))
    goal = goal_from_json({"builtin": "clearance"})
    settings = AgentSettings(max_steps=max_steps, planning=PlannerSettings(samples=200))
    planner = InProcessPlanner(rules, goal, settings, seed=0)
    executor = SimExecutor(seed=0)
    try:
        summary = run_agent(executor, scene, goal, planner.decide, tmp_path, max_steps)
        lines = [json.loads(x) for x in (tmp_path / "steps.jsonl").read_text().splitlines()]
        return summary, lines, truth_state(executor.robot), goal
    finally:
        executor.close()


@pytest.mark.physics
@pytest.mark.render
def test_a_pile_cut_off_by_the_first_view_is_cleared_judged_on_the_truth(tmp_path):
    """The neutral view shows g1 over nothing (its support r1 lies below the image): the agent
    looks from the view that shows the place, finds r1, moves g1 onto g2 and declares the
    goal only after checking from the other views; the simulator's truth agrees."""
    summary, lines, truth, goal = _clear_on_truth("cut_off_pile.yaml", tmp_path, 6)
    assert "r1" in lines[0]["result"]["unsupported"]  # not seen from the first view
    first_look = next(x for x in lines if x["step"] == "look")
    assert first_look["view"] == "near" and "support of g1" in first_look["why"]
    assert summary.goal_reached and summary.outcome == "goal_reached"
    assert lines[-1]["step"] == "look"  # the goal was checked from another view
    assert goal.satisfied(truth)
    assert {"on(g1,g2)", "on(r1,t)"} <= {str(a) for a in truth.facts}


@pytest.mark.physics
@pytest.mark.render
def test_an_object_behind_a_tall_pile_is_found_by_setting_the_pile_aside(tmp_path):
    """r1 stands behind a pile of three from the camera's side, hidden in every view, and
    with the pile's top in the hand still hidden: the agent sets that top aside on the table
    before it plans (the planner would put it back), finds r1, and clears the table (judged
    on the simulator's truth)."""
    summary, lines, truth, goal = _clear_on_truth("behind_tall_pile.yaml", tmp_path, 10)
    acts = [x for x in lines if x.get("action")]
    assert "r1" in lines[0]["result"]["unsupported"]  # not seen from the first view
    assert [x["action"] for x in acts[:2]] == ["grab(g2)", "puton(t)"]
    assert all("reveal" in x["decision"] for x in acts[:2])
    assert "r1 is still not seen" in acts[1]["decision"]["reveal"]
    assert summary.goal_reached and summary.reveals == 1
    assert goal.satisfied(truth)


@pytest.mark.physics
@pytest.mark.render
def test_a_pile_pushed_after_the_last_look_is_placed_on_where_it_stands_now():
    """After grab(r2) the g1-r1 pile is pushed 4 cm (in the simulator, unseen): the look
    before the place finds r1 where it stands now, and r2 comes to stand on it (judged on the
    simulator's truth). Placed on the old place instead, r2 comes down on r1's rim and falls
    onto the table."""
    from pbi.sim.judge import truth_state

    executor, sim = _paper_scene_to_move_objects_in()
    try:
        executor.act(parse_atom("grab(r2)"))
        assert executor.report["success"], executor.report
        truth = sim.debug_ground_truth_poses()
        for o in ("g1", "r1"):
            sim.move_object(o, truth[o][0] + (0.04, 0.0, 0.001))
        for _ in range(30):
            sim.step()
        executor.act(parse_atom("puton(r1)"))
        report = executor.report
        assert report["check"]["moved_m"] == pytest.approx(0.04, abs=0.01), report["check"]
        assert report["success"], report
        facts = {str(a) for a in truth_state(sim).facts}
        assert {"on(r2,r1)", "upright(r2)", "on(r1,g1)", "upright(r1)"} <= facts, facts
    finally:
        executor.close()


@pytest.mark.physics
@pytest.mark.render
def test_a_cylinder_lying_on_the_table_is_seen_lying_grasped_across_and_stood_up():
    """r2 of the paper scene laid on its side: stereo perception sees it lying (its axis
    within 10 degrees of the true one), grab(r2) reaches it across and lifts it, and puton(t)
    stands it up on the table (judged on the simulator's truth)."""
    executor, sim = _paper_scene_with_r2_lying((0.5, 0.02), 2.0)
    try:
        executor.look("centre")
        track = executor.executor.memory.track("r2")
        true_axis = sim.debug_ground_truth_poses()["r2"][1][:, 2]
        assert abs(float(np.dot(track.axis, true_axis))) > np.cos(np.radians(10)), track.axis
        assert abs(track.axis[2]) < 0.2 and abs(track.position[2] - 0.034) < 0.01
        executor.act(parse_atom("grab(r2)"))
        report = executor.report
        assert report["success"] and report["details"]["lying"], report
        _put_on_the_table_upright(executor, "r2")
    finally:
        executor.close()


@pytest.mark.physics
@pytest.mark.render
@pytest.mark.parametrize("xy", [(0.25, 0.0), (0.2, 0.05)])
def test_a_cylinder_near_the_base_is_grasped_with_the_hand_tilted(xy):
    """r2 standing at x = 0.25 m, nearer the base than any pile may stand: the vertical top
    grasp ends 2 cm short of its target, the tilted one reaches it, and r2 is put on the table
    upright (judged on the simulator's truth). At x = 0.2 m, by the table's near edge, the
    tilted hand's lowest fingertip ends 2.3 cm from the table: usable with the fingers'
    allowance against the table (FIXED_GEOMETRY_ALLOWANCE_M), not without it."""
    executor, sim = _paper_scene_to_move_objects_in()
    try:
        sim.move_object("r2", (*xy, 0.0501), 0.0)
        for _ in range(50):
            sim.step()
        executor.look("near")
        executor.act(parse_atom("grab(r2)"))
        report = executor.report
        assert report["success"] and report["details"].get("tilted"), report
        _put_on_the_table_upright(executor, "r2")
    finally:
        executor.close()


def _paper_scene_with_r2_lying(xy, yaw):
    """The paper scene's robot with r2 laid on its side at ``xy``, its axis at ``yaw``, come
    to rest."""
    executor, sim = _paper_scene_to_move_objects_in()
    sim.lay_down("r2", xy, yaw)
    for _ in range(50):
        sim.step()
    return executor, sim


def _paper_scene_to_move_objects_in():
    """A simulated robot on the paper scene whose objects a test may move (a test's shortcut
    into the simulator, as the faults use)."""
    from pbi.sim.faults import FaultySimRobot

    executor = SimExecutor(seed=0, make_robot=FaultySimRobot)
    executor.reset(load_scene(PAPER_SCENE))
    sim = executor.robot
    assert isinstance(sim, FaultySimRobot)
    return executor, sim


@pytest.mark.physics
@pytest.mark.render
def test_an_object_that_cannot_be_stood_up_where_it_was_grasped_is_laid_down_farther_out():
    """r2 lying by the table's near edge, its axis toward the base: the across grasp lifts it,
    and no stand-up place has a usable plan from that grasp; puton(t) lays it down on its side
    out on the table instead (on the simulator's truth), where the next grasp and stand-up
    work."""
    from pbi.sim.judge import truth_state

    executor, sim = _paper_scene_with_r2_lying((0.23, 0.1), 0.0)
    try:
        executor.look("centre")
        executor.look("near")
        executor.act(parse_atom("grab(r2)"))
        assert executor.report["success"] and executor.report["details"]["lying"]
        executor.act(parse_atom("puton(t)"))
        report = executor.report
        assert report["success"] and report["details"]["laid_down"], report
        pos, rot = sim.debug_ground_truth_poses()["r2"]
        assert pos[0] > 0.4 and abs(rot[2, 2]) < 0.2  # out on the table, on its side
        assert "upright(r2)" not in {str(a) for a in truth_state(sim).facts}
        executor.act(parse_atom("grab(r2)"))
        assert executor.report["success"], executor.report
        _put_on_the_table_upright(executor, "r2")
    finally:
        executor.close()


@pytest.mark.physics
@pytest.mark.render
def test_an_object_in_the_hand_waits_over_the_table_and_a_slip_drops_it_there():
    """After grab(r1) the arm waits at the home posture, over the table, and the state seen
    from there is the simulator's true one (the arm's parts occlude, nothing is missed). A slip
    0.67 s into the puton (the fault's clock: the first arm command) drops r1 on the table;
    from the view posture behind the base, the arm swung it over the floor, where it fell."""
    from pbi.robot.description import HOME_Q
    from pbi.sim.faults import FaultPlan, FaultyExecutor
    from pbi.sim.judge import truth_state

    plan = FaultPlan("slip", 1, 3)  # the slip's delay from seed 3: 0.67 s
    assert np.random.default_rng(plan.seed).uniform(0.5, 2.5) == pytest.approx(0.67, abs=0.01)
    executor = FaultyExecutor(plan, seed=0)
    try:
        executor.reset(load_scene(PAPER_SCENE))
        state = executor.act(parse_atom("grab(r1)"))
        assert executor.report["success"], executor.report
        q = executor.robot.read_joints().q[:7]
        assert np.max(np.abs(q - HOME_Q[:7])) < 0.02
        relations = ("on(", "upright(", "inhand(")
        assert {str(a) for a in state.facts if str(a).startswith(relations)} == {
            str(a) for a in truth_state(executor.robot).facts if str(a).startswith(relations)}
        executor.act(parse_atom("puton(r2)"))
        assert executor.report["reason"] == "slip" and executor.applied
        facts = {str(a) for a in truth_state(executor.robot).facts}
        assert "on(r1,t)" in facts and "out(r1)" not in facts, facts
    finally:
        executor.close()


def _put_on_the_table_upright(executor, object_id):
    """puton(t) succeeds and the simulator's truth has the object upright on the table."""
    from pbi.sim.judge import truth_state

    executor.act(parse_atom("puton(t)"))
    assert executor.report["success"], executor.report
    facts = {str(a) for a in truth_state(executor.robot).facts}
    assert {f"on({object_id},t)", f"upright({object_id})"} <= facts, facts
