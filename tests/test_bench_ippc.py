"""``pbi bench ippc``: its figures on a small problem, its progress bar, its flag errors."""

from __future__ import annotations

import io
import sys

import pytest

from pbi.bench import ippc
from pbi.cli import bench
from pbi.cli.main import build_parser
from pbi.errors import InputError


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _args(*extra: str):
    return build_parser().parse_args(
        ["bench", "ippc", "--problems", "sysadmin/p01", "--planners", "prada,lrtdp",
         "--episodes", "2", "--max-steps", "8", "--time-limit", "0.05", "--jobs", "1", *extra])


def test_the_figures_hold_every_planner_and_the_optimum(monkeypatch):
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    figures = ippc.run(_args())
    problem = figures["problems"]["sysadmin/p01"]
    assert 0.0 <= problem["optimal_success"] <= 1.0
    for name in ("prada", "lrtdp"):
        assert 0.0 <= problem[name]["success_rate"] <= 1.0
        assert problem[name]["decision_s_median"] >= 0.0
        assert figures["summary"][name]["within_0.05_of_optimum"].endswith("/1")
    assert "bench ippc" in term.getvalue() and "3/3" in term.getvalue()  # optimum + 2 planners


def test_json_is_quiet(monkeypatch):
    term = _Terminal()
    monkeypatch.setattr(sys, "stderr", term)
    ippc.run(_args("--json", "--planners", "lrtdp"))
    assert "bench ippc" not in term.getvalue()


def test_an_invalid_setting_names_its_flag():
    args = _args("--horizon", "0", "--json")
    with pytest.raises(InputError) as err:
        bench._run("ippc", ippc, args)
    assert str(err.value) == "--horizon: expected a positive integer, got 0 (setting horizon)"
    with pytest.raises(InputError, match="--trials: expected a positive integer"):
        ippc.run(_args("--trials", "0"))
