"""The planning layer's structure: its import graph, settings validated where they are made,
the planner registry, and no cache kept at module level."""

import ast
import subprocess
import sys
from pathlib import Path

import pytest

from pbi.errors import SettingError
from pbi.reasoning.decision import PlannerSettings
from pbi.reasoning.grounding import GroundingCache, ground_rules
from pbi.reasoning.registry import PLANNERS, make_planner, planner_names
from pbi.symbols.rules import load_rules
from pbi.symbols.state import load_state

REPO = Path(__file__).resolve().parents[1]
PACKAGE = REPO / "pbi" / "reasoning"
DATA = Path(__file__).parent / "data" / "reasoning"


def reasoning_imports() -> dict[str, set[str]]:
    mods = {}
    for p in PACKAGE.rglob("*.py"):
        parts = p.relative_to(REPO).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        mods[name] = p
    graph = {}
    for name, p in mods.items():
        tree = ast.parse(p.read_text())
        graph[name] = {node.module for node in ast.walk(tree)
                       if isinstance(node, ast.ImportFrom) and node.module in mods}
    return graph


def test_the_import_graph_has_no_cycle():
    graph = reasoning_imports()
    state: dict[str, int] = {}

    def visit(u, path):
        state[u] = 1
        for v in graph[u]:
            assert state.get(v) != 1, f"import cycle: {' -> '.join(path + [v])}"
            if v not in state:
                visit(v, path + [v])
        state[u] = 2

    for m in graph:
        if m not in state:
            visit(m, [m])


def test_imports_are_at_module_level():
    for p in PACKAGE.rglob("*.py"):
        for f in ast.walk(ast.parse(p.read_text())):
            if isinstance(f, ast.FunctionDef | ast.AsyncFunctionDef):
                inner = [n for n in ast.walk(f) if isinstance(n, ast.Import | ast.ImportFrom)]
                assert not inner, f"{p.name}: import inside {f.name}"


@pytest.mark.parametrize("field,value", [("horizon", 0), ("samples", -1), ("gamma", 1.5),
                                         ("time_limit_s", 0.0), ("objective", "best")])
def test_settings_are_validated_with_the_setting_named(field, value):
    with pytest.raises(SettingError) as err:
        PlannerSettings(**{field: value})
    assert err.value.where == field
    assert "--" not in str(err.value)


def test_the_command_line_adds_the_flag():
    out = subprocess.run([sys.executable, "-m", "pbi.cli.main", "plan", "--ppddl",
                          "x.pddl", "y.pddl", "--horizon", "0"], capture_output=True,
                         text=True, cwd=REPO, timeout=60)
    assert out.returncode == 2
    assert "--horizon: expected a positive integer, got 0 (setting horizon)" in out.stderr


def test_the_registry_names_every_planner():
    assert planner_names() == tuple(PLANNERS)
    for name in planner_names():
        assert make_planner(name, seed=1).name == name
    with pytest.raises(SettingError, match="unknown planner 'best'"):
        make_planner("best")


def test_grounding_caches_belong_to_their_owner():
    rules = load_rules(DATA / "rules_upright.json")
    state = load_state(DATA / "state_paper.json")
    cache = GroundingCache()
    m1, b1 = cache.ground(rules, state)
    m2, b2 = cache.ground(rules, state)
    assert m1 is m2 and b1 == b2
    # another cache (or none) grounds afresh: nothing is shared through module state
    m3, b3 = ground_rules(rules, state)
    assert m3 is not m1 and m3 == m1 and b3 == b1
    assert GroundingCache().ground(rules, state)[0] is not m1
