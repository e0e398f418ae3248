"""The agent loop with the symbolic executor: the paper's clearance, logs, outcomes, CLI."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import pytest

from pbi.agent.loop import AgentSettings, InProcessPlanner, _Reflexes, agent_seeds, run_agent
from pbi.cli.main import main
from pbi.reasoning.goals import Goal, goal_from_json
from pbi.reasoning.planner import PlannerSettings
from pbi.reasoning.registry import AGENT_PLANNER, SEARCH_TIME_LIMIT_S, SEARCHING
from pbi.sim.executor import SceneSymbolicExecutor, scene_state
from pbi.symbols.literal import parse_literal
from pbi.symbols.rules import load_rules
from pbi.symbols.state import State
from pbi.world.scene import PAPER_SCENE, load_scene

FORMATS = Path(__file__).resolve().parent / "data" / "formats"  # example files of docs/formats.md

SETTINGS = AgentSettings(max_steps=12, planning=PlannerSettings(samples=200))


@pytest.fixture()
def paper(request):
    ex = FORMATS
    scene = load_scene(PAPER_SCENE)
    return scene, load_rules(ex / "rules_blocks.json"), ex


def test_the_paper_scene_has_the_paper_state(paper):
    scene, _, ex = paper
    expected = State.from_json(json.loads((ex / "state_paper.json").read_text()))
    assert scene_state(scene) == expected


def _run(scene, rules, goal, tmp_path, seed, settings=SETTINGS):
    p_seed, e_seed = agent_seeds(seed)
    planner = InProcessPlanner(rules, goal, settings, p_seed)
    return run_agent(SceneSymbolicExecutor(rules, e_seed), scene, goal, planner.decide, tmp_path,
                     settings.max_steps)


def test_loop_reaches_clearance_on_the_paper_state(paper, tmp_path):
    scene, rules, _ = paper
    goal = goal_from_json({"builtin": "clearance"})
    summary = _run(scene, rules, goal, tmp_path / "a", seed=0)
    assert summary.outcome == "goal_reached" and summary.goal_reached
    assert goal.satisfied(summary.final_state)
    assert not goal.satisfied(scene_state(scene))
    assert 3 <= summary.steps <= SETTINGS.max_steps  # three actions at the very least
    lines = [json.loads(x) for x in (tmp_path / "a" / "steps.jsonl").read_text().splitlines()]
    assert lines[0]["step"] == "reset"
    assert [x["action"] for x in lines[1:]] == list(summary.actions)
    for before, after in zip(lines[1:], lines[2:], strict=False):
        assert before["next"] == after["state"]  # each step starts where the last one ended
    assert all({"plan_s", "act_s"} <= set(x["timings"]) for x in lines[1:])
    assert all(x["decision"]["action"] == x["action"] for x in lines[1:])


def test_loop_is_deterministic_per_seed(paper, tmp_path):
    scene, rules, _ = paper
    goal = goal_from_json({"builtin": "clearance"})
    a = _run(scene, rules, goal, tmp_path / "a", seed=5)
    b = _run(scene, rules, goal, tmp_path / "b", seed=5)
    assert a.actions == b.actions and a.final_state == b.final_state


def test_goal_holding_at_the_start_takes_no_action(paper, tmp_path):
    scene, rules, _ = paper
    goal = Goal(literals=(parse_literal("on(r1,g1)"),))
    summary = _run(scene, rules, goal, tmp_path, seed=0)
    assert summary.outcome == "goal_reached" and summary.steps == 0


def test_an_unreachable_goal_ends_with_no_plan_or_the_budget(paper, tmp_path):
    scene, rules, _ = paper
    goal = Goal(literals=(parse_literal("on(t,r1)"),))  # no rule ever puts the table on a block
    summary = _run(scene, rules, goal, tmp_path, seed=0, settings=AgentSettings(
        max_steps=3, planning=PlannerSettings(samples=50)))
    assert not summary.goal_reached
    assert summary.outcome in ("no_plan", "step_budget")
    if summary.outcome == "no_plan":
        assert summary.reason and summary.steps == 0


def test_cli_symbolic_run_writes_log_and_summary(paper, tmp_path, capsys, request):
    _, _, ex = paper
    out = tmp_path / "run"
    code = main(["agent", "--scenario",
                 str(PAPER_SCENE),
                 "--goal", str(ex / "goal_clearance.json"), "--rules",
                 str(ex / "rules_blocks.json"), "--out", str(out), "--executor", "symbolic",
                 "--samples", "200", "--max-steps", "12"])
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["outcome"] == "goal_reached" and summary["executor"] == "symbolic"
    assert summary["files"] == {"steps": "steps.jsonl"}
    n_lines = len((out / "steps.jsonl").read_text().splitlines())
    assert n_lines == summary["steps"] + 1
    assert "goal_reached" in capsys.readouterr().out


def test_cli_bad_arguments(paper, tmp_path, capsys, request):
    _, _, ex = paper
    base = ["agent", "--scenario",
            str(PAPER_SCENE),
            "--goal", str(ex / "goal_clearance.json"), "--rules", str(ex / "rules_blocks.json"),
            "--out", str(tmp_path / "run"), "--executor", "symbolic"]
    assert main([*base, "--max-steps", "0"]) == 2
    assert "--max-steps: expected an integer ≥ 1" in capsys.readouterr().err
    bad_goal = tmp_path / "goal.json"
    bad_goal.write_text('{"builtin": "tidy"}')
    assert main([*base[:4], str(bad_goal), *base[5:]]) == 2
    assert "unknown builtin goal 'tidy'" in capsys.readouterr().err


def test_planner_service_gives_the_same_run_as_in_process(paper, tmp_path, request):
    _, _, ex = paper
    runs = {}
    for name, extra in (("inproc", []), ("service", ["--planner-service"])):
        out = tmp_path / name
        code = main(["agent", "--scenario",
                     str(PAPER_SCENE),
                     "--goal", str(ex / "goal_clearance.json"), "--rules",
                     str(ex / "rules_blocks.json"), "--out", str(out), "--executor",
                     "symbolic", "--samples", "100", "--max-steps", "12", "--seed", "3",
                     # PRADA without a time limit decides the same on every run; a planner
                     # that searches until a time limit depends on the machine's speed
                     "--planner", "prada", *extra])
        assert code == 0
        runs[name] = json.loads((out / "summary.json").read_text())
    assert runs["service"]["actions"] == runs["inproc"]["actions"]
    assert runs["service"]["outcome"] == "goal_reached"


def test_an_object_lost_or_unseen_breaks_clearance():
    """A known object the robot cannot locate is in the state (its support unknown, or out
    when lost and not found in any view), so clearance cannot hold on the piles it sees."""
    import numpy as np

    from pbi.perception.memory import ObjectTrack
    from pbi.reasoning.goals import clearance_holds
    from pbi.symbols.belief_state import belief_state, map_state

    scene = load_scene(PAPER_SCENE)
    cov = np.eye(3) * 1e-6
    up = np.array([0.0, 0.0, 1.0])
    poses = {"r2": (0.5, 0.0, 0.05), "r1": (0.5, 0.0, 0.15), "g1": (0.6, 0.2, 0.05),
             "g2": (0.6, 0.2, 0.15)}
    tracks = {o: ObjectTrack(o, "seen", np.array(p), cov, up, 0.001, 1.0)
              for o, p in poses.items()}
    tracks["r3"] = ObjectTrack("r3", "lost")
    for gone in ((), ("r3",)):
        rel = belief_state(scene.objects, tracks, gone=gone)
        state = State.from_json(map_state(rel.json))
        assert "r3" in state.objects and not clearance_holds(state)
        assert any(str(a) == "out(r3)" for a in state.facts) == bool(gone)
        assert ("r3" in rel.unsupported) != bool(gone)
    tracks["r3"] = ObjectTrack("r3", "seen", np.array([0.5, 0.0, 0.2425]), cov, up, 0.001, 1.0)
    assert clearance_holds(State.from_json(map_state(belief_state(scene.objects, tracks).json)))


def test_the_agent_plans_with_the_default_planner_and_its_time_limit(paper):
    _, rules, _ = paper
    goal = Goal(builtin="clearance")
    assert AgentSettings().planner == AGENT_PLANNER
    default = InProcessPlanner(rules, goal, AgentSettings(), seed=0).planner
    limit = SEARCH_TIME_LIMIT_S if AGENT_PLANNER in SEARCHING else None
    assert default.settings.time_limit_s == limit
    prada = InProcessPlanner(rules, goal, AgentSettings(planner="prada"), seed=0).planner
    assert prada.name == "prada" and prada.settings.time_limit_s is None  # PRADA unchanged
    told = AgentSettings(planner="lrtdp", planning=PlannerSettings(time_limit_s=0.05))
    assert InProcessPlanner(rules, goal, told, seed=0).planner.settings.time_limit_s == 0.05


class _BeliefExecutor:
    """An executor that keeps a relational belief, as the robot's does: one uncertain support."""

    name = "belief-stub"

    def __init__(self):
        self.report: dict = {}
        belief = {"objects": ["t", "a", "b"],
                  "facts": ["table(t)", "block(a)", "block(b)", "on(b,t)", "upright(a)",
                            "upright(b)"],
                  "values": {}, "beliefs": {"on(a,b)": 0.7}}
        self.relational = type("Rel", (), {"json": belief, "unsupported": ()})()
        self.map = State.from_json({**{k: belief[k] for k in ("objects", "values")},
                                    "facts": belief["facts"] + ["on(a,b)"]})

    def reset(self, world):
        return self.map

    def act(self, action):
        raise AssertionError("no action expected")


@pytest.mark.parametrize("from_beliefs", [True, False])
def test_the_planner_gets_the_belief_with_its_marginals(tmp_path, from_beliefs):
    seen: list[State] = []

    def decide(state: State, exclude=()) -> dict:
        seen.append(state)
        return {"action": None, "plan": [], "value": 0.0, "time_s": 0.0, "reason": "stub"}

    goal = goal_from_json({"literals": ["on(b,a)"]}, "goal")
    summary = run_agent(_BeliefExecutor(), None, goal, decide, tmp_path, 3,
                        plan_from_beliefs=from_beliefs)
    assert summary.outcome == "no_plan" and len(seen) == 1
    if from_beliefs:
        assert seen[0].uncertain and seen[0].beliefs == {parse_literal("on(a,b)").atom: 0.7}
    else:
        assert not seen[0].uncertain and parse_literal("on(a,b)").atom in seen[0].facts


class _RefusingExecutor:
    """A robot that attempts nothing: every action is answered "not attempted" (as a puton
    with an empty hand is), the state unchanged."""

    name = "refusing-stub"

    def __init__(self):
        self.report: dict = {}
        self.acted = 0
        self.state = State.from_json({"objects": ["t", "a", "b"], "values": {},
                                      "facts": ["table(t)", "block(a)", "block(b)", "on(a,t)",
                                                "on(b,t)"]})

    def reset(self, world):
        return self.state

    def act(self, action):
        self.acted += 1
        self.report = {"action": str(action), "success": False, "reason": None,
                       "not_attempted": "the hand holds nothing"}
        return self.state


def test_an_action_that_was_not_attempted_is_not_chosen_again_in_the_same_state(tmp_path):
    """The planner answers puton(a) in a state where the hand is empty, every time: the robot
    does not attempt it once, and the second answer in the same state counts as no plan (the
    loop stops instead of spending its budget)."""
    def decide(state: State, exclude=()) -> dict:
        return {"action": "puton(a)", "plan": ["puton(a)"], "value": 0.0, "time_s": 0.0}

    ex = _RefusingExecutor()
    goal = goal_from_json({"literals": ["on(b,a)"]}, "goal")
    summary = run_agent(ex, None, goal, decide, tmp_path, 10)
    assert ex.acted == 1 and summary.steps == 1
    assert summary.outcome == "no_plan"
    assert "puton(a) was not attempted" in summary.reason


class _HoldingExecutor:
    """A robot holding b whose place on a finds no motion plan; puton(t) sets b down."""

    name = "holding-stub"

    def __init__(self):
        self.report: dict = {}
        self.actions: list[str] = []
        self.state = self._state(["inhand(b)"])

    @staticmethod
    def _state(facts):
        return State.from_json({"objects": ["t", "a", "b"], "values": {},
                                "facts": ["table(t)", "block(a)", "block(b)", "on(a,t)"]
                                + facts})

    def reset(self, world):
        return self.state

    def act(self, action):
        self.actions.append(str(action))
        if str(action) == "puton(t)":
            self.state = self._state(["on(b,t)"])
            self.report = {"action": str(action), "success": True, "reason": None}
        else:
            self.report = {"action": str(action), "success": False, "reason": "unreachable"}
        return self.state


def test_with_an_object_in_hand_and_no_plan_the_agent_sets_it_down(tmp_path):
    """puton(a) finds no motion plan while the hand holds b; chosen again in the same state it
    is no plan, and the agent puts b on the table instead of stopping with it in the hand; with
    the hand empty the planner (which has nothing more to offer) ends the run."""
    def decide(state: State, exclude=()) -> dict:
        if any(str(f) == "inhand(b)" for f in state.facts):
            return {"action": "puton(a)", "plan": ["puton(a)"], "value": 0.0, "time_s": 0.0}
        return {"action": None, "plan": [], "value": 0.0, "time_s": 0.0, "reason": "no plan"}

    ex = _HoldingExecutor()
    goal = goal_from_json({"literals": ["on(b,a)"]}, "goal")
    summary = run_agent(ex, None, goal, decide, tmp_path, 10)
    assert ex.actions == ["puton(a)", "puton(t)"]
    assert summary.outcome == "no_plan"
    steps = [json.loads(line) for line in (tmp_path / "steps.jsonl").open()]
    set_down = [s for s in steps if s.get("action") == "puton(t)"]
    assert "set down: the hand holds b" in set_down[0]["decision"]["set_down"]


class _CrampedExecutor:
    """A robot whose grab of a has no usable motion plan while b stands on c beside it (the
    plan comes closest to b); with b on the table, a can be grabbed. It can look (from no
    view), so the loop's reflexes run."""

    name = "cramped-stub"
    relational = None
    views: tuple[str, ...] = ()

    def __init__(self):
        self.report: dict = {}
        self.looked: set[str] = set()
        self.actions: list[str] = []
        self.facts = {"on(a,t)", "on(b,c)", "on(c,t)"}

    def state(self):
        return State.from_json({"objects": ["t", "a", "b", "c"], "values": {},
                                "facts": ["table(t)", "block(a)", "block(b)", "block(c)"]
                                + sorted(self.facts)})

    def reset(self, world):
        return self.state()

    def look(self, view):
        raise AssertionError("no view to look from")

    def act(self, action):
        a = str(action)
        self.actions.append(a)
        x = action.args[0]
        self.report = {"action": a, "success": True, "reason": None}
        held = next((f[7:-1] for f in self.facts if f.startswith("inhand(")), None)
        if a == "grab(a)" and "on(b,c)" in self.facts:
            self.report = {"action": a, "success": False, "reason": "unreachable",
                           "obstacle": "b"}
        elif action.name == "grab" and held is None:
            self.facts = {f for f in self.facts if not f.startswith(f"on({x},")} | \
                {f"inhand({x})"}
        elif action.name == "puton" and held is not None:
            self.facts = (self.facts - {f"inhand({held})"}) | {f"on({held},{x})"}
        else:
            self.report = {"action": a, "success": False, "reason": None,
                           "not_attempted": "stub"}
        return self.state()


def test_a_grab_blocked_by_a_neighbour_makes_room_and_is_taken_again(tmp_path):
    """The planner wants a on c; grab(a) has no motion plan because of b (on c): the agent
    puts b on the table, grabs a again without asking the planner, and the planner's next
    answer gets a on c. The planner is never asked to plan around grab(a): room was made
    first."""
    asked: list[list[str]] = []

    def decide(state: State, exclude=()) -> dict:
        asked.append(list(exclude))
        facts = {str(f) for f in state.facts}
        action = "puton(c)" if "inhand(a)" in facts else "grab(a)"
        if action in exclude:
            return {"action": None, "plan": [], "value": 0.0, "time_s": 0.0,
                    "reason": "no plan"}
        return {"action": action, "plan": [action], "value": 1.0, "time_s": 0.0}

    ex = _CrampedExecutor()
    goal = goal_from_json({"literals": ["on(a,c)"]}, "goal")
    summary = run_agent(ex, None, goal, decide, tmp_path, 10)
    assert ex.actions == ["grab(a)", "grab(b)", "puton(t)", "grab(a)", "puton(c)"]
    assert summary.outcome == "goal_reached"
    assert asked == [[], []]
    steps = [json.loads(line) for line in (tmp_path / "steps.jsonl").open()][1:]
    assert "closest to b" in steps[1]["decision"]["make_room"]
    assert "make_room" in steps[2]["decision"] and "retry" in steps[3]["decision"]


def test_the_planner_plans_without_an_action_that_had_no_motion_plan(tmp_path):
    """Without an obstacle to move, the planner is asked again without grab(a), in the state
    where it had no motion plan (here it then has nothing to offer, and the run ends)."""
    asked: list[list[str]] = []

    def decide(state: State, exclude=()) -> dict:
        asked.append(list(exclude))
        if "grab(a)" in exclude:
            return {"action": None, "plan": [], "value": 0.0, "time_s": 0.0,
                    "reason": "no plan"}
        return {"action": "grab(a)", "plan": ["grab(a)"], "value": 1.0, "time_s": 0.0}

    ex = _CrampedExecutor()
    original = ex.act

    def act(action):  # the robot names no obstacle
        state = original(action)
        ex.report.pop("obstacle", None)
        return state

    ex.act = act
    summary = run_agent(ex, None, goal_from_json({"literals": ["on(a,c)"]}, "goal"), decide,
                        tmp_path, 10)
    assert ex.actions == ["grab(a)"] and summary.outcome == "no_plan"
    assert asked == [[], ["grab(a)"]]


def test_making_room_takes_the_top_of_the_obstacles_pile_once():
    from pbi.agent.room import make_room_action, pile_top
    state = State.from_json({"objects": ["t", "a", "b", "c", "d"], "values": {},
                             "facts": ["table(t)", "on(a,t)", "on(c,t)", "on(b,c)", "on(d,b)"]})
    facts = {str(f) for f in state.facts}
    assert pile_top(facts, "c") == "d" and pile_top(facts, "a") == "a"
    room = make_room_action(state, {"grab(a)": "c"})
    assert room is not None and room[0] == "grab(d)" and room[2] == "grab(a)"
    assert make_room_action(state, {"grab(a)": "c"}, done={"d"}) is None
    held = State.from_json({**state.to_json(), "facts": sorted(facts | {"inhand(a)"})})
    assert make_room_action(held, {"grab(c)": "b"}) is None


def test_a_reveal_sets_the_pile_top_aside_while_the_hidden_object_is_not_seen():
    """After a reveal's grab of c (the top of the pile that may hide d), the next action is
    puton(t) while d is still not located, so that the pile's next object can be revealed
    (the planner would put c back on its pile), d's support unknown or d dropped by a slip
    and seen in no view since (believed off the table); once d is seen the planner decides."""
    def state(facts):
        return State.from_json({"objects": ["t", "a", "b", "c", "d"], "values": {},
                                "facts": ["table(t)"] + sorted(facts)})

    pile = {"on(a,t)", "on(b,a)"}
    for unseen, gone, expected in ((("d",), set(), "puton(t)"), ((), {"d"}, "puton(t)"),
                                   ((), set(), None)):
        reflexes = _Reflexes()
        executor = SimpleNamespace(relational=SimpleNamespace(unsupported=unseen), gone=gone)
        reflexes.after(frozenset(pile | {"on(c,b)"}), {"reveal": "reveal: ..."}, "grab(c)",
                       {"success": True})
        held = state(pile | {"inhand(c)"})
        chosen = reflexes.choose(executor, held, frozenset(str(f) for f in held.facts))
        if expected is None:
            assert chosen is None
        else:
            assert chosen is not None and chosen[:2] == (expected, "reveal")
            assert "c set aside" in chosen[2] and "d is still not seen" in chosen[2]


def test_after_a_set_aside_the_next_reveal_comes_before_the_planner(monkeypatch):
    """c, lifted to reveal d and set aside, left d unseen: the next action reveals again (the
    top of the pile that may still hide d), not what the planner would do; c is not grabbed
    for it twice."""
    calls = []

    def reveal(executor, state, done=frozenset()):
        calls.append(set(done))
        return None if "b" in done else ("grab(b)", "reveal: the pile of a may hide d")

    reflexes = _Reflexes()
    executor = SimpleNamespace(relational=SimpleNamespace(unsupported=("d",)))
    before = frozenset({"on(a,t)", "on(b,a)", "on(c,b)"})
    reflexes.after(before, {"reveal": "..."}, "grab(c)", {"success": True})
    aside = frozenset({"on(a,t)", "on(b,a)", "on(c,t)"})
    reflexes.after(frozenset({"on(a,t)", "on(b,a)", "inhand(c)"}), {"reveal": "..."},
                   "puton(t)", {"success": True})
    monkeypatch.setattr("pbi.agent.loop.reveal_action", reveal)
    chosen = reflexes.choose(executor, State.from_json(
        {"objects": ["t", "a", "b", "c", "d"], "values": {}, "facts": sorted(aside)}), aside)
    assert chosen == ("grab(b)", "reveal", "reveal: the pile of a may hide d")
    assert calls == [{"c"}]
