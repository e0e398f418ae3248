"""Judging a run on the simulator's truth (benchmarks and tests only, never the agent).

:func:`truth_state` is the relational state of the simulated world as it really is: the
abstraction rules of :mod:`pbi.symbols.abstraction` applied to the simulator's true object
poses (``debug_ground_truth_poses``), its tactile readings and the true fingertip positions;
an object below the table top by more than ``off_table_m`` is ``out`` (it fell off). A run's
two verdicts are the goal on the agent's final perceived state and on this one.
"""

from __future__ import annotations

import numpy as np

from pbi.reasoning.goals import Goal
from pbi.symbols.abstraction import FINGERTIP_SITES, ObjectBelief, relational_state
from pbi.symbols.state import State
from pbi.world.sim_robot import SimRobot

OFF_TABLE_M = 0.05


def truth_state(robot: SimRobot, off_table_m: float = OFF_TABLE_M) -> State:
    """The relational state of the simulated world (module docstring)."""
    scene = robot.world.require_scene()
    truth = robot.debug_ground_truth_poses()
    on_table, fell = [], []
    for o in scene.objects:
        pos, rot = truth[o.id]
        if pos[2] < -off_table_m:
            fell.append(o)
            continue
        on_table.append(ObjectBelief(o.id, pos, rot[:, 2], o.radius_m, o.height_m, o.size_id,
                                     o.colour_id))
    tips = np.stack([robot.data.site(s).xpos for s in FINGERTIP_SITES])
    obj = relational_state(on_table, robot.read_tactile().scalars, tips)
    for o in fell:
        obj["objects"].append(o.id)
        obj["facts"] += [f"block({o.id})", f"out({o.id})"]
        obj["values"].update({f"size({o.id})": o.size_id, f"colour({o.id})": o.colour_id})
    obj["facts"] = sorted(obj["facts"])
    return State.from_json(obj, "simulator truth")


def verdicts(goal: Goal, perceived: State, robot: SimRobot) -> dict:
    """The goal judged on the perceived state and on the truth, with the true state."""
    truth = truth_state(robot)
    return {"perceived": goal.satisfied(perceived), "true": goal.satisfied(truth),
            "truth_state": truth.to_json()}
