"""PPDDL: read domain and problem files (:mod:`.sexpr`, :mod:`.reader`) and ground them into a
planning model (:mod:`.grounder`). :func:`load_ppddl` does both."""

from __future__ import annotations

from pathlib import Path

from pbi.reasoning.goals import GroundGoal, cube_goal
from pbi.reasoning.ppddl.grounder import GroundProblem, ground_problem
from pbi.reasoning.ppddl.reader import read_ppddl
from pbi.reasoning.ppddl.syntax import Domain, Problem

__all__ = ["Domain", "GroundProblem", "Problem", "ground_problem", "load_ppddl", "ppddl_goal",
           "read_ppddl"]


def load_ppddl(*paths: str | Path) -> GroundProblem:
    """Read and ground a PPDDL domain and problem: one file holding both, or two files (either
    may hold both)."""
    domain, problem = read_ppddl(*paths)
    return ground_problem(domain, problem)


def ppddl_goal(problem: GroundProblem) -> GroundGoal:
    """The goal of a grounded PPDDL problem, compiled for planning."""
    return cube_goal(problem.model, problem.goal)
