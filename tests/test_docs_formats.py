"""The examples of docs/formats.md are what pbi reads and writes, and equal the example files."""

from __future__ import annotations

import json
import re
from pathlib import Path

from pbi.reasoning.goals import goal_from_json
from pbi.symbols.experience import Experience
from pbi.symbols.rules import RuleSet, load_rules
from pbi.symbols.state import State, load_state

REPO = Path(__file__).resolve().parents[1]
FORMATS = REPO / "tests" / "data" / "formats"
DOC = REPO / "docs" / "formats.md"


def json_blocks() -> list[object]:
    """Every ```json block of the page that is JSON (blocks with placeholders are skipped);
    a block of several lines each holding one object is JSON Lines."""
    out: list[object] = []
    for block in re.findall(r"```json\n(.*?)```", DOC.read_text(), flags=re.S):
        try:
            out.append(json.loads(block))
        except json.JSONDecodeError:
            try:
                out.extend(json.loads(line) for line in block.splitlines() if line.strip())
            except json.JSONDecodeError:
                continue
    return out


def test_every_example_of_the_page_is_read_as_its_format():
    kinds: dict[str, list] = {}
    for obj in json_blocks():
        assert isinstance(obj, dict)
        if "format" in obj:
            kinds.setdefault("rules", []).append(RuleSet.from_json(obj, "rules"))
        elif "beliefs" in obj:
            kinds.setdefault("beliefs", []).append(obj)
        elif "objects" in obj:
            kinds.setdefault("state", []).append(State.from_json(obj, "state"))
        elif "next" in obj:
            kinds.setdefault("experience", []).append(Experience.from_json(obj, "experience"))
        elif set(obj) in ({"literals"}, {"builtin"}):
            kinds.setdefault("goal", []).append(goal_from_json(obj, "goal"))
        elif "error" in obj:
            assert set(obj) == {"error"} and obj["error"].startswith("request ")
            kinds.setdefault("error", []).append(obj)
        else:
            assert {"action", "plan", "value", "time_s"} <= set(obj)
            assert (obj["action"] is None) == ("reason" in obj)
            assert obj["action"] is None or obj["action"] == obj["plan"][0]
            kinds.setdefault("answer", []).append(obj)
    assert {k: len(v) for k, v in kinds.items()} == {
        "state": 1, "beliefs": 1, "experience": 1, "rules": 1, "goal": 2, "answer": 3, "error": 3}
    assert kinds["state"][0] == load_state(FORMATS / "state_paper.json")
    assert kinds["rules"][0] == load_rules(FORMATS / "rules_blocks.json")
    assert kinds["beliefs"][0] == json.loads((FORMATS / "state_paper_beliefs.json").read_text())
    tower = json.loads((FORMATS / "goal_tower.json").read_text())
    assert kinds["goal"][0] == goal_from_json(tower)
