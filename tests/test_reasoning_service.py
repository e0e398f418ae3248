"""The planner service and the plan/simulate commands, run as subprocesses."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from pbi.data import packaged_path

REPO = Path(__file__).resolve().parents[1]
BENCH = packaged_path("ppddl")


def pbi(*args):
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return [sys.executable, "-m", "pbi.cli.main", *args], env


@pytest.fixture(scope="module")
def ex():
    return REPO / "tests" / "data" / "reasoning"


def test_service_answers_each_line_and_survives_malformed_requests(ex):
    cmd, env = pbi("plan", "--rules", str(ex / "rules_upright.json"), "--goal",
                   str(ex / "goal_clearance.json"), "--serve", "--seed", "1")
    proc = subprocess.Popen(cmd, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    state = json.loads((ex / "state_paper.json").read_text())

    def ask(line):
        proc.stdin.write(line + "\n")
        proc.stdin.flush()
        return json.loads(proc.stdout.readline())  # answered (and flushed) before EOF

    try:
        first = ask(json.dumps({"state": state}))
        assert first["action"] in ("grab(r1)", "grab(r3)")
        assert first["plan"][0] == first["action"]
        assert isinstance(first["value"], float) and first["time_s"] >= 0
        bad = ask("{not json")
        assert set(bad) == {"error"} and "request 2" in bad["error"]
        wrong = ask(json.dumps({"state": {"objects": ["t"], "facts": ["on(t,x)"]}}))
        assert "error" in wrong and "facts[0]" in wrong["error"]
        missing = ask(json.dumps({"world": {}}))
        assert "error" in missing
        again = ask(json.dumps({"state": state}))
        assert again["action"] in ("grab(r1)", "grab(r3)")
        done = dict(state, facts=["table(t)"] + [f for f in state["facts"] if not
                                                 f.startswith(("on(", "table("))]
                    + ["on(r2,t)", "on(r1,r2)", "on(r3,r1)", "on(g1,t)", "on(g2,g1)"])
        reached = ask(json.dumps({"state": done}))
        assert reached["action"] is None and reached["reason"]
    finally:
        proc.stdin.close()
    assert proc.wait(timeout=30) == 0


def test_one_shot_plan(ex):
    cmd, env = pbi("plan", "--rules", str(ex / "rules_upright.json"), "--goal",
                   str(ex / "goal_tower.json"), "--state", str(ex / "state_paper.json"),
                   "--planner", "a-prada")
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    answer = json.loads(out.stdout.strip().splitlines()[-1])
    assert answer["action"] == "grab(r1)"


def test_bad_rules_file_is_a_user_error(tmp_path, ex):
    bad = tmp_path / "rules.json"
    bad.write_text('{"format": "pbi-rules/1"}')
    cmd, env = pbi("plan", "--rules", str(bad), "--goal", str(ex / "goal_clearance.json"),
                   "--state", str(ex / "state_paper.json"))
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and out.stderr.startswith("pbi: error:")


def test_simulate_json_figures(ex):
    cmd, env = pbi("simulate", "--rules", str(ex / "rules_upright.json"), "--goal",
                   str(ex / "goal_clearance.json"), "--state", str(ex / "state_paper.json"),
                   "--planner", "prada", "--episodes", "2", "--seed", "4", "--json")
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    figures = json.loads(out.stdout.strip().splitlines()[-1])
    for key in ("episodes", "success_rate", "steps_mean", "decision_s_median"):
        assert key in figures
    assert figures["episodes"] == 2


def test_simulate_ppddl_with_the_optimum():
    d = BENCH / "triangle-tireworld"
    cmd, env = pbi("simulate", "--ppddl", str(d / "domain.pddl"), str(d / "p01.pddl"),
                   "--planner", "prada", "--episodes", "3", "--optimal", "--json")
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    figures = json.loads(out.stdout.strip().splitlines()[-1])
    assert figures["optimal_success"] == pytest.approx(1.0)
    assert figures["episodes"] == 3


def test_the_service_plans_from_beliefs_and_diagnoses_a_no_plan(ex):
    cmd, env = pbi("plan", "--rules", str(ex / "rules_upright.json"), "--goal",
                   str(ex / "goal_clearance.json"), "--serve", "--planner", "prada")
    belief = {"objects": ["t", "a", "b", "h1"],
              "facts": ["table(t)", "block(a)", "block(b)", "on(a,t)", "upright(a)",
                        "upright(b)"],
              "values": {"colour(a)": 1, "colour(b)": 1},
              "beliefs": {"on(b,a)": 0.7, "on(b,h1)": 0.2}, "presence": {"h1": 0.5}}
    bad = dict(belief, beliefs={"on(b,a)": 1.5})
    lines = [json.dumps({"state": belief}), json.dumps({"state": bad})]
    out = subprocess.run(cmd, env=env, input="\n".join(lines) + "\n", capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    first, second = (json.loads(x) for x in out.stdout.splitlines())
    # b probably stands on a already; nothing the planner can do makes that certain, and it
    # says which objects stand on a support it does not know
    assert first["action"] is None
    assert first["diagnosis"] == {"unreached": [], "unsupported": ["b", "h1"]}
    assert set(second) == {"error"} and "beliefs['on(b,a)']" in second["error"]


def test_one_shot_ppddl_plan_from_a_file_holding_domain_and_problem():
    cmd, env = pbi("plan", "--ppddl", str(REPO / "tests" / "data" / "ppddl" / "combined.pddl"),
                   "--planner", "lrtdp")
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.strip().splitlines()[-1])["action"] == "toss()"


def test_the_service_plans_without_the_actions_a_request_excludes(ex):
    """The paper's scene: r1 and r3 stand on greens, so grab(r1) or grab(r3) starts every good
    plan. With grab(r1) excluded the plan starts with grab(r3) and never grabs r1; with both
    excluded nothing reaches the goal; a bad exclusion gets an error naming it, and the
    service keeps serving."""
    cmd, env = pbi("plan", "--rules", str(ex / "rules_upright.json"), "--goal",
                   str(ex / "goal_clearance.json"), "--serve", "--planner", "prada",
                   "--seed", "1")
    state = json.loads((ex / "state_paper.json").read_text())
    lines = [json.dumps({"state": state, "exclude": ["grab(r1)"]}),
             json.dumps({"state": state, "exclude": ["grab(r1)", "grab(r3)"]}),
             json.dumps({"state": state, "exclude": ["grab(X)"]}),
             json.dumps({"state": state, "exclude": ["grab(z9)"]}),
             json.dumps({"state": state, "exclude": "grab(r1)"}),
             json.dumps({"state": state, "exclude": []})]
    out = subprocess.run(cmd, env=env, input="\n".join(lines) + "\n", capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    around, stuck, variable, unknown, not_list, none = (json.loads(x) for x in
                                                        out.stdout.splitlines())
    assert around["action"] == "grab(r3)" and "grab(r1)" not in around["plan"]
    assert stuck["action"] is None and stuck["diagnosis"]["unreached"] == ["clearance"]
    assert set(variable) == {"error"} and "request 3: exclude[0]" in variable["error"]
    assert set(unknown) == {"error"} and "request 4: exclude[0]" in unknown["error"] \
        and "grab(z9)" in unknown["error"]
    assert set(not_list) == {"error"} and "request 5: exclude" in not_list["error"]
    assert none["action"] in ("grab(r1)", "grab(r3)")  # nothing excluded: as without it
