"""pbi bench agent: the campaign's figures from per-scene results, the failure reasons read
from the truth, the command's settings, and a campaign that resumes from its run folders."""

from __future__ import annotations

import json

import pytest

from pbi.bench.agent import CampaignSpec, _check_campaign, _failure, scene_of, summarise
from pbi.cli.main import main
from pbi.errors import InputError


def _result(true: bool, perceived: bool, failure: str | None = None, **kw) -> dict:
    base = {"success_true": true, "success_perceived": perceived, "failure": failure,
            "actions": 4, "looks": 1, "reveals": 0, "plan_s": [0.1, 0.3],
            "perceive_s": [2.0], "motor_compute_s": [0.5], "sim_s": 40.0, "look_s": 1.0,
            "act_s": 4.0, "look_sim_s": 2.0, "act_sim_s": 20.0, "wall_s": 10.0}
    return {**base, **kw}


def test_summary_counts_the_verdicts_by_hand():
    results = [_result(True, True), _result(False, False, "no_plan", actions=2),
               _result(False, True, "false_goal"),
               {"success_true": False, "success_perceived": False, "failure": "error",
                "error": "RuntimeError: x", "wall_s": 1.0}]
    fig = summarise(results)
    assert fig["scenes"] == 4
    assert fig["success_true"] == 0.25 and fig["success_perceived"] == 0.5
    assert fig["verdict_agreement"] == 0.75  # the false goal disagrees
    assert fig["false_goal_reached"] == 1
    assert fig["failures"] == {"error": 1, "false_goal": 1, "no_plan": 1}
    assert fig["actions_mean"] == pytest.approx((4 + 2 + 4) / 3, abs=1e-3)  # errors left out
    assert fig["plan_s_mean"] == pytest.approx(0.2)
    assert fig["look_to_act"] == pytest.approx(3.0 / 12.0, abs=1e-4)
    assert fig["look_to_act_sim"] == pytest.approx(6.0 / 60.0, abs=1e-4)
    assert summarise([]) == {"scenes": 0}


def test_failures_are_read_from_the_true_state():
    upright = ["block(a)", "block(b)", "upright(a)", "upright(b)", "on(a,t)", "on(b,t)"]
    assert _failure("goal_reached", True, True, {"facts": upright}) is None
    assert _failure("goal_reached", True, False, {"facts": upright}) == "false_goal"
    assert _failure("no_plan", False, False, {"facts": upright}) == "no_plan"
    assert _failure("no_plan", False, False, {"facts": upright + ["out(b)"]}) \
        == "object_off_table"
    lying = [f for f in upright if f != "upright(b)"]
    assert _failure("step_budget", False, False, {"facts": lying}) == "object_fallen"


def test_scenes_are_a_function_of_their_index_alone():
    a, b = CampaignSpec(seed=3, scenes=5), CampaignSpec(seed=3, scenes=9)
    for i in range(5):
        (sa, ka), (sb, kb) = scene_of(a, i), scene_of(b, i)
        assert ka == kb and sa.to_dict() == sb.to_dict()
    assert scene_of(a, 0)[0].to_dict() != scene_of(a, 1)[0].to_dict()


def test_bad_settings_name_their_flag(capsys):
    assert main(["bench", "agent", "--json", "--scenes", "-1"]) == 2
    assert "--scenes" in capsys.readouterr().err
    assert main(["bench", "agent", "--json", "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["bench", "agent", "--planner", "nonesuch"])


@pytest.mark.physics
@pytest.mark.render
def test_a_campaign_resumes_from_its_run_folders(tmp_path, capsys):
    args = ["bench", "agent", "--json", "--scenes", "0", "--scenario", "paper_clearance",
            "--max-steps", "1", "--samples", "100", "--workers", "1", "--out", str(tmp_path)]
    assert main(args) == 0
    first = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert first["scenes"] == 1 and first["runs"][0]["actions"] == 1
    assert first["success_true"] == 0.0  # one action cannot clear the paper's table
    assert first["failures"] == {"step_budget": 1}
    scene = tmp_path / "scene_000"
    assert (scene / "result.json").is_file() and (scene / "report.html").is_file()
    # the truth after the reset and after every look and action, for tracing a failure
    trace = [json.loads(x) for x in (scene / "truth.jsonl").read_text().splitlines()]
    assert trace[0]["after"] == "reset"
    assert [t["after"] for t in trace if not t["after"].startswith(("reset", "look "))] == \
        [s["action"] for s in map(json.loads, (scene / "steps.jsonl").read_text().splitlines())
         if isinstance(s.get("step"), int) and s.get("action")]
    assert trace[-1]["facts"] == json.loads((scene / "result.json").read_text())["truth_facts"]
    assert main(args) == 0  # read back, not run again
    again = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert again["runs"] == first["runs"]
    with pytest.raises(InputError):
        _check_campaign(tmp_path, CampaignSpec(seed=9, out=str(tmp_path)))
