"""AICO: reach/pre-grasp and place plans in the paper scene (time, sweeps, cost, clearance).

For each problem, ``time_s`` is the median over ``--repeats`` (5) solves to convergence of the
planning — warm start by inverse kinematics plus the AICO sweeps, not the assessment of the
result (``aico_s``: the sweeps alone, median too) — on the internal
model of the paper scene (objects at the scene file's nominal poses), T = 400, tau = 0.01 s:

- ``reach``: reach and pre-grasp r2 (alone on its pile) from the home posture;
- ``place``: r2 grasped at the end of that reach, placed onto r1 (the top of the g1+r1 pile).

``sweeps``, ``cost`` (the last accepted sweep's), ``final_error_m``, ``min_clearance_m`` (over
the trajectory, excluding the target object for reach, and for place the held object's contact
with its support at the start and at the end, see :func:`pbi.motion.assessment.assess`) and
``converged`` come from the first solve (all solves are identical: AICO is deterministic).

Before the timed solves, one reach and one place are solved untimed: the first solve in a
process loads the compiled message recursions (:mod:`pbi.motion.messages`; compiles them, in a
fresh installation). ``warmup_s`` is its time, reach and place together.

``anytime``: the same reach and place as anytime plans (:mod:`pbi.motion.anytime`: a first
window of 100 slices executed at once, the rest refined from its predicted state at slice 50
while the robot moves), ``--repeats`` times each, against the one-shot plans above, per problem:
``first_motion_s`` (median wall time from the request to the first command: the warm start,
the window's sweeps and its clearance check; ``first_motion_parts_s``: each of the three,
median), ``refine_s`` (the refinement's compute time),
``wait_s`` (how long the robot waits at the switch: max(0, refine_s - 0.5 s)), ``routine_s``
(first_motion_s + the execution of the T slices at tau, 4 s, + wait_s) and
``one_shot_routine_s`` (the one-shot ``time_s`` + 4 s), all medians; from the first plan (all
are identical) ``min_clearance_m`` and ``final_error_m`` of the trajectory the controller
follows (the window's slices up to the switch, then the refinement's; pbi's model, as the
assessment measures), the one-shot plan's for comparison, the window's and the refinement's
sweeps, the cost and convergence.

``--peer komo`` adds ``komo``: the same problems solved by KOMO (rai's ``robotic``, an optional
extra: ``make setup-komo``) in the same run, measured on the same internal model, one object
per formulation (:data:`KOMO_FORMULATIONS`, ``--komo`` picks some), and ``ratio``: per
formulation, pbi's ``time_s`` of that problem over KOMO's. KOMO solves ``--komo-repeats``
times (default 1: one solve takes seconds to many minutes); see
:mod:`pbi.bench.komo_peer`.
"""

from __future__ import annotations

import argparse
import logging
import statistics
import time
from collections.abc import Sequence
from typing import cast

from pbi.belief.belief import Belief
from pbi.belief.configuration import Configuration
from pbi.belief.kinematic_model import KinematicModel
from pbi.bench import komo_peer
from pbi.errors import InputError, SettingError
from pbi.motion.anytime import AnytimePlan, AnytimeSettings
from pbi.motion.planner import Plan, grasp_posture, plan_place, plan_reach
from pbi.progress import tracked
from pbi.robot.description import DOF, HOME_Q
from pbi.sim.scene_belief import belief_from_scene
from pbi.world.scene import PAPER_SCENE, Scene, load_scene

log = logging.getLogger(__name__)


#: KOMO's formulations: (problem, collisions, from pbi's warm start); ``reach_pairs_komo_init``
#: (1,000 evaluations, over ten minutes) runs only when named
KOMO_FORMULATIONS = {
    "reach_pairs_warm": ("reach", "pairs", True),
    "reach_accumulated_warm": ("reach", "accumulated", True),
    "reach_accumulated_komo_init": ("reach", "accumulated", False),
    "place_accumulated_warm": ("place", "accumulated", True),
    "place_accumulated_komo_init": ("place", "accumulated", False),
    "reach_pairs_komo_init": ("reach", "pairs", False),
}
KOMO_DEFAULT = tuple(k for k in KOMO_FORMULATIONS if k != "reach_pairs_komo_init")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--repeats", type=int, default=5, help="solves per problem (default 5)")
    parser.add_argument("--object", default="r2", help="object to reach (default r2)")
    parser.add_argument("--place-on", default="r1", help="pile top to place on (default r1)")
    parser.add_argument("--window", type=int, default=AnytimeSettings.window,
                        help="the anytime plans' first window, slices (default 100)")
    parser.add_argument("--switch", type=int, default=AnytimeSettings.switch,
                        help="the anytime plans' switch slice (default 50)")
    parser.add_argument("--peer", choices=["komo"], default=None,
                        help="also solve the problems with a peer optimiser (komo: rai's KOMO, "
                             "needs `make setup-komo`)")
    parser.add_argument("--komo", default=",".join(KOMO_DEFAULT),
                        help="KOMO formulations to run, comma-separated (default: "
                             f"{','.join(KOMO_DEFAULT)}; also: reach_pairs_komo_init)")
    parser.add_argument("--komo-repeats", type=int, default=1,
                        help="KOMO solves per formulation (default 1)")


def _figures(plan: Plan | AnytimePlan, plans: Sequence[Plan | AnytimePlan]) -> dict:
    r, rep = plan.result, plan.report
    times = [p.time_s for p in plans]
    return {
        "time_s": round(statistics.median(times), 4),
        "time_s_all": [round(t, 4) for t in times],
        "aico_s": round(statistics.median(p.result.wall_s for p in plans), 4),
        "sweeps": len(r.sweeps),
        "cost": round(r.cost, 6),
        "min_clearance_m": round(rep.min_clearance_m, 5),
        "final_error_m": round(rep.final_error_m, 5),
        "max_tilt_rad": round(rep.max_tilt_rad, 5),
        "converged": rep.converged,
        "reason": rep.reason,
    }


def _anytime_figures(plans: Sequence[AnytimePlan], one_shot: dict) -> dict:
    first = plans[0]
    timings = [p.timing for p in plans]
    med = lambda xs: round(statistics.median(xs), 4)  # noqa: E731
    execution = first.timing.execution_s
    return {
        "first_motion_s": med([t.first_motion_s for t in timings]),
        "first_motion_s_all": [round(t.first_motion_s, 4) for t in timings],
        "first_motion_parts_s": {name: med([dict(t.parts_s)[name] for t in timings])
                                 for name, _ in first.timing.parts_s},
        "refine_s": med([t.refine_s for t in timings]),
        "wait_s": med([t.wait_s for t in timings]),
        "routine_s": med([t.routine_s for t in timings]),
        "one_shot_routine_s": round(one_shot["time_s"] + execution, 4),
        "execution_s": round(execution, 4),
        "min_clearance_m": round(first.report.min_clearance_m, 5),
        "one_shot_min_clearance_m": one_shot["min_clearance_m"],
        "final_error_m": round(first.report.final_error_m, 5),
        "one_shot_final_error_m": one_shot["final_error_m"],
        "cost": round(first.result.cost, 6),
        "one_shot_cost": one_shot["cost"],
        "window_sweeps": len(first.window.sweeps),
        "refine_sweeps": len(first.refined.sweeps) if first.refined is not None else None,
        "switch": first.switch,
        "window": first.window_problem.T,
        "converged": first.report.converged,
        "fallback": first.fallback,
    }


def _komo_names(args: argparse.Namespace) -> list[str]:
    names = [n.strip() for n in str(getattr(args, "komo", ",".join(KOMO_DEFAULT))).split(",")
             if n.strip()]
    unknown = [n for n in names if n not in KOMO_FORMULATIONS]
    if unknown or not names:
        raise InputError("--komo", f"unknown formulation(s) {', '.join(unknown) or '(none)'}; "
                                   f"expected some of {', '.join(KOMO_FORMULATIONS)}")
    return names


def run_komo(scene: Scene, args: argparse.Namespace, reach: Plan | AnytimePlan,
             ours: dict) -> tuple[dict, dict]:
    """The ``komo`` objects and their ``ratio`` (pbi's ``time_s`` of the problem / KOMO's)."""
    make_belief = lambda: belief_from_scene(scene)  # noqa: E731
    q_grasp = grasp_posture(reach.result.b[-1, :DOF])

    def holding() -> Belief:
        belief = make_belief()
        model = KinematicModel(belief.objects)
        belief.hold(Configuration(model, belief, q_grasp).grasp(args.object))
        return belief

    repeats = max(getattr(args, "komo_repeats", 1), 1)
    komo, ratio = {}, {}
    for name in _komo_names(args):
        problem, collisions, warm = KOMO_FORMULATIONS[name]
        log.info("KOMO %s", name)
        if problem == "reach":
            fig = komo_peer.peer_figures(make_belief, HOME_Q, args.object, repeats,
                                         ours=reach.result.b[:, :DOF], warm_start=warm,
                                         collisions=collisions)
        else:
            fig = komo_peer.place_figures(holding, q_grasp, args.object, args.place_on,
                                          repeats, warm_start=warm)
        komo[name] = fig
        ratio[name] = round(ours[problem]["time_s"] / fig["time_s"], 5)
        komo[name]["ratio"] = ratio[name]
    return komo, ratio


def run(args: argparse.Namespace) -> dict:
    scene = load_scene(PAPER_SCENE)
    try:
        settings = AnytimeSettings(window=getattr(args, "window", AnytimeSettings.window),
                                   switch=getattr(args, "switch", AnytimeSettings.switch))
    except SettingError as exc:  # window and switch come from --window and --switch
        raise InputError(f"--{exc.where}", exc.message) from exc
    if getattr(args, "peer", None) == "komo":
        _komo_names(args)
        komo_peer.import_robotic()  # fail before the benchmark runs, not after

    def reach_and_place(anytime: AnytimeSettings | None = None
                        ) -> tuple[Plan | AnytimePlan, Plan | AnytimePlan]:
        belief = belief_from_scene(scene)
        model = KinematicModel(belief.objects)
        reach = plan_reach(model, belief, HOME_Q, args.object, anytime=anytime)
        q = grasp_posture(reach.result.b[-1, :DOF])
        belief.hold(Configuration(model, belief, q).grasp(args.object))
        return reach, plan_place(model, belief, q, args.object, args.place_on, anytime=anytime)

    t0 = time.perf_counter()
    reach_and_place()
    warmup = time.perf_counter() - t0
    reaches, places = zip(*(reach_and_place() for _ in tracked(
        range(max(args.repeats, 1)), "bench aico", args.json, unit="repeat")),
                          strict=True)
    out = {"reach": _figures(reaches[0], reaches),
           "place": _figures(places[0], places),
           "horizon": reaches[0].problem.T,
           "warmup_s": round(warmup, 4)}
    any_reaches, any_places = zip(*(reach_and_place(settings) for _ in tracked(
        range(max(args.repeats, 1)), "bench aico anytime", args.json, unit="repeat")),
                                  strict=True)
    # planned with anytime settings: anytime plans
    out["anytime"] = {"reach": _anytime_figures(cast(tuple[AnytimePlan, ...], any_reaches),
                                                out["reach"]),
                      "place": _anytime_figures(cast(tuple[AnytimePlan, ...], any_places),
                                                out["place"])}
    if getattr(args, "peer", None) == "komo":
        out["komo"], out["ratio"] = run_komo(scene, args, reaches[0], out)
    return out
