"""The run report: piles of a state, predicted outcomes, the replay's recording, the page of a
symbolic run, bad inputs. The page in a real browser: tests/test_report_browser.py."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest

from pbi.agent.loop import AgentSettings
from pbi.belief import Belief, Configuration, KinematicModel, ObjectShape
from pbi.cli.main import main
from pbi.data import packaged_path
from pbi.errors import InputError
from pbi.reasoning.goals import goal_from_json
from pbi.reasoning.planner import PlannerSettings
from pbi.report import page
from pbi.report.page import MissingWebModules, build_report, piles, predicted_outcomes
from pbi.report.record import belief_snapshot
from pbi.report.replay import TrajectoryRecorder, world_geometry
from pbi.sim.agent_run import RunSettings, run_on_scene
from pbi.symbols.rules import RuleSet
from pbi.world.scene import PAPER_SCENE, load_scene
from pbi.world.sim_robot import SimRobot

STATE = {"objects": ["t", "a", "b", "c", "d"],
         "facts": ["table(t)", "on(a,t)", "on(b,a)", "inhand(c)", "out(d)", "upright(a)",
                   "upright(b)", "upright(c)"],
         "values": {"colour(a)": 1, "colour(b)": 2, "colour(c)": 1, "colour(d)": 2,
                    "size(a)": 2, "size(b)": 1, "size(c)": 2, "size(d)": 1}}


def test_piles_of_a_state():
    p = piles(STATE)
    assert p["piles"] == [["a", "b"]]
    assert p["held"] == ["c"] and p["out"] == ["d"] and p["loose"] == []
    assert p["objects"]["b"] == {"colour": 2, "size": 1, "upright": True}
    assert p["objects"]["d"]["upright"] is False
    svg = page.piles_svg(STATE)
    assert svg.count("<rect") == 3 and "lost: d" in svg and ">hand<" in svg


RULES = RuleSet.from_json({
    "format": "pbi-rules/1", "p_min": 1e-10, "default": {"p_noise": 0.5},
    "rules": [{"action": "grab(X)", "context": ["on(X,Y)"],
               "outcomes": [{"p": 0.7, "changes": ["inhand(X)", "-on(X,Y)"]},
                            {"p": 0.2, "changes": []}], "p_noise": 0.1}]})


def test_predicted_outcomes_mark_what_the_next_state_shows():
    state = {"objects": ["t", "a"], "facts": ["table(t)", "on(a,t)"], "values": {}}
    nxt = {"objects": ["t", "a"], "facts": ["table(t)", "inhand(a)"], "values": {}}
    pred = predicted_outcomes(RULES, state, "grab(a)", nxt)
    assert [r["p"] for r in pred["outcomes"]] == [0.7, 0.2, 0.1]
    assert [r["seen"] for r in pred["outcomes"]] == [True, False, False]
    assert pred["outcomes"][0]["changes"] == "inhand(a), -on(a,t)"
    odd = {"objects": ["t", "a"], "facts": ["table(t)"], "values": {}}  # a vanished: noise
    assert [r["seen"] for r in predicted_outcomes(RULES, state, "grab(a)", odd)["outcomes"]] \
        == [False, False, True]
    # no rule covers puton: the default rule, no change seen
    pred = predicted_outcomes(RULES, state, "puton(t)", state)
    assert pred["rule"].startswith("default") and pred["outcomes"][0]["seen"]


def _symbolic_run(tmp_path, request, steps=3):
    scene = load_scene(request.config.rootpath / "tests" / "data" / "report_scene.yaml")
    rules = RuleSet.from_json(json.loads(packaged_path("rules", "blocksworld.json").read_text()))
    settings = RunSettings(AgentSettings(max_steps=steps,
                                         planning=PlannerSettings(samples=100)),
                           executor="symbolic")
    out = tmp_path / "run"
    summary = run_on_scene(scene, goal_from_json({"builtin": "clearance"}), rules, out,
                           settings, seed=3,
                           extra={"rules": str(packaged_path("rules", "blocksworld.json"))})
    return out, summary


def test_report_of_a_symbolic_run_has_one_timeline_entry_per_step(tmp_path, request):
    out, summary = _symbolic_run(tmp_path, request)
    html = (out / "report.html").read_text()
    lines = [json.loads(x) for x in (out / "steps.jsonl").read_text().splitlines()]
    n_steps = sum(isinstance(x["step"], int) for x in lines)
    assert n_steps >= 1
    assert len(re.findall(r'<li class="step" data-step="\d+"', html)) == n_steps
    assert len(re.findall(r'<article class="detail" id="step-\d+"', html)) == n_steps
    assert summary.outcome.replace("_", "") in html.replace("_", "")
    assert "Predicted outcomes" in html  # the rules named in the summary were read
    assert 'id="replay-data"' not in html and "No 3-D replay" in html  # nothing simulated
    assert "<script src=" not in html and "http://" not in html and "https://" not in html


def test_looks_from_other_views_are_timeline_entries_between_the_steps(tmp_path, request):
    out, _ = _symbolic_run(tmp_path, request)
    path = out / "steps.jsonl"
    lines = [json.loads(x) for x in path.read_text().splitlines()]
    first = next(i for i, x in enumerate(lines) if isinstance(x["step"], int))
    look = {"step": "look", "view": "far", "why": "an object stands on nothing seen",
            "state": lines[first]["next"], "result": {"look": "far"}}
    lines.insert(first + 1, look)
    path.write_text("".join(json.dumps(x) + "\n" for x in lines))
    html = build_report(out).read_text()
    n_steps = sum(isinstance(x["step"], int) for x in lines)
    assert len(re.findall(r'<li class="step" data-step="\d+"', html)) == n_steps
    entries = re.findall(r'<li class="(start|step|look|end)"', html)
    assert entries[:3] == ["start", "step", "look"] and entries.count("look") == 1
    assert "look: far" in html and "an object stands on nothing seen" in html
    with path.open("a") as f:
        f.write(json.dumps({**look, "step": "peek"}) + "\n")
    with pytest.raises(InputError, match=r"steps.jsonl:\d+.*'peek'"):
        build_report(out)


def test_pbi_report_rebuilds_the_page_and_bad_runs_are_named(tmp_path, request, capsys):
    out, _ = _symbolic_run(tmp_path, request, steps=1)
    (out / "report.html").unlink()
    assert main(["report", str(out), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["report_s"] > 0
    assert (out / "report.html").exists()
    with (out / "steps.jsonl").open("a") as f:
        f.write("{not json\n")
    with pytest.raises(InputError, match=r"steps.jsonl:\d+"):
        build_report(out)
    with pytest.raises(InputError, match="steps.jsonl"):
        build_report(tmp_path)
    assert main(["report", str(tmp_path / "nowhere")]) == 2


def test_missing_three_js_is_a_clear_error(tmp_path, request, monkeypatch):
    out, _ = _symbolic_run(tmp_path, request, steps=1)
    monkeypatch.setenv(page.WEB_MODULES_ENV, str(tmp_path / "empty"))
    with pytest.raises(MissingWebModules, match="make setup"):
        build_report(out)


def test_replay_records_the_world_at_its_rate(request):
    scene = load_scene(request.config.rootpath / "tests" / "data" / "report_scene.yaml")
    robot = SimRobot(scene, seed=0)
    try:
        rec = TrajectoryRecorder(robot, {o.id: o.colour for o in scene.objects}, fps=20)
        robot.step_callbacks.append(rec)
        q = robot.read_joints().q[:7].copy()
        for k in range(100):  # one simulated second, the first joint turning
            robot.send_arm_positions(q + [0.3 * (k + 1) / 100, 0, 0, 0, 0, 0, 0])
            robot.step()
        geo = world_geometry(robot.model, robot.data, {o.id: o.colour for o in scene.objects})
    finally:
        robot.close()
    assert len(rec.time_s) in (20, 21)  # 0.0, 0.05, ..., 1.0
    assert np.allclose(np.diff(rec.time_s), 0.05, atol=0.011)
    objects = {g["object"]: g for g in geo["geoms"] if g["object"]}
    assert set(objects) == set(scene.ids)
    assert objects["g1"]["type"] == "cylinder" and objects["g1"]["rgba"][1] > 0.5  # green
    assert {"capsule", "box", "cylinder"} <= {g["type"] for g in geo["geoms"]}
    moving = geo["moving_bodies"]
    j = moving.index(next(int(b) for b, n in geo["body_names"].items() if n == "palm"))
    pos = np.array(rec.pos)[:, j]
    assert np.linalg.norm(pos[-1] - pos[0]) > 0.01  # the arm moved, the recording saw it
    table = [g for g in geo["geoms"] if g["name"] == "table"][0]
    assert str(table["body"]) in geo["static_bodies"]


def test_belief_snapshot_is_json():
    shapes = [ObjectShape("a", 0.03, 0.1)]
    belief = Belief(shapes)
    belief.set_object_pose("a", (0.5, 0.0, 0.05))
    snap = json.loads(json.dumps(belief_snapshot(Configuration(KinematicModel(shapes), belief))))
    assert snap["held"] is None and len(snap["q"]) == 14
    assert snap["objects"]["a"]["pos"] == [0.5, 0.0, 0.05]


@pytest.mark.render
def test_report_of_a_simulated_run_draws_every_figure(tmp_path, request):
    import shutil

    run = tmp_path / "run"
    shutil.copytree(request.config.rootpath / "tests" / "data" / "report_run", run)
    (run / "steps" / "1" / "tactile.npz").write_bytes(b"not an npz")  # one broken recording
    html = build_report(run).read_text()
    drawn = sorted(p.name for p in (run / "report").iterdir())
    assert drawn == ["fig2_0.png", "fig2_1.png", "fig2_reset.png", "fig3_0.png", "fig3_1.png",
                     "fig4_0.png", "fig4_1.png", "fig5_0.png"]
    for name in drawn:
        assert f'src="report/{name}"' in html
    assert "Figures not drawn" in html and "fig5_1.png" in html  # named, the rest still there
    assert html.count('id="replay-data"') == 1 and 'src="video.mp4"' in html
    assert "Predicted outcomes" in html  # the rules the summary names, now packaged


def test_a_run_without_three_js_fails_before_it_starts(tmp_path, monkeypatch):
    """The report needs three.js; a run that could not write it stops before acting, with the
    error naming what is missing, so no run is lost to it."""
    monkeypatch.setenv("PBI_WEB_MODULES", str(tmp_path / "nowhere"))
    out = tmp_path / "run"
    with pytest.raises(MissingWebModules, match="three.js is missing"):
        run_on_scene(load_scene(PAPER_SCENE), goal_from_json({"builtin": "clearance"}), None, out,
                     RunSettings(AgentSettings(max_steps=1), executor="symbolic"), seed=0)
    assert not (out / "steps.jsonl").exists()
