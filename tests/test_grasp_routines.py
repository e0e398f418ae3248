"""grab and puton in simulation (judged from simulator ground truth, in tests only)."""

from dataclasses import replace
from types import SimpleNamespace

import numpy as np
import pytest

import pbi.grasp.routines as routines
from pbi.belief import Belief, Configuration, KinematicModel, ObjectShape
from pbi.errors import InputError
from pbi.grasp.routines import (
    FAILURE_REASONS,
    MotorParameters,
    free_table_spot,
    grab,
    let_go_if_lost,
    puton,
)
from pbi.grasp.tactile import TactileParameters
from pbi.robot.description import ARM_DOF, FINGERTIPS, HOME_Q
from pbi.robot.objects import SIZES, ObjectSpec
from pbi.sim.scene_belief import belief_from_scene
from pbi.world.scene import PAPER_SCENE, Pile, Scene, load_scene
from pbi.world.sim_robot import SimRobot

PAPER = PAPER_SCENE


def _tilt(R: np.ndarray) -> float:
    return float(np.arccos(np.clip(R[2, 2], -1.0, 1.0)))


@pytest.mark.physics
def test_grab_and_puton_on_the_paper_scene():
    scene = load_scene(PAPER)
    robot = SimRobot(scene)
    belief = belief_from_scene(scene)
    model = KinematicModel(belief.objects)
    g = grab(robot, model, belief, "r1")  # anytime plans by default
    assert g.success and g.reason is None, g.details
    assert g.details["plan"]["anytime"]["fallback"] is None, g.details
    tips = g.tactile.fingertips
    # the three fingertips reached y* = 0.2 as the closing defines it (the overshoot backing off)
    tp = TactileParameters()
    assert np.all(tips[-1] >= tp.reached_fraction * np.array(tp.tip_target)), tips[-1]
    assert belief.held_object == "r1"
    assert g.execution_s > 0 and g.compute_s > 0
    u = puton(robot, model, belief, "r2")
    assert u.success and u.reason is None, u.details
    assert u.details["plan"]["anytime"]["fallback"] is None, u.details
    assert belief.held_object is None
    poses = robot.debug_ground_truth_poses()
    (p1, R1), (p2, _) = poses["r1"], poses["r2"]
    h1, h2 = scene.object("r1").height_m, scene.object("r2").height_m
    assert np.hypot(*(p1[:2] - p2[:2])) < 0.01
    assert abs(p1[2] - (p2[2] + h2 / 2 + h1 / 2)) < 0.01
    assert _tilt(R1) < 0.05
    assert np.all(robot.read_tactile().scalars == 0)
    robot.close()


@pytest.mark.physics
def test_grab_of_an_absent_object_ends_as_no_contact_with_the_hand_open():
    scene = load_scene(PAPER)
    robot = SimRobot(scene)
    belief = belief_from_scene(scene)
    belief.set_object_pose("r2", (0.42, -0.05, 0.05))  # believed where nothing stands
    g = grab(robot, KinematicModel(belief.objects), belief, "r2")
    assert not g.success and g.reason == "no_contact"
    assert g.reason in FAILURE_REASONS
    assert belief.held_object is None
    assert np.all(robot.read_tactile().scalars == 0)
    hand = robot.read_joints().q[ARM_DOF + 1:]
    assert np.all(hand[0::2] < 0.1)  # proximal joints open
    robot.close()


@pytest.mark.physics
def test_closing_on_the_top_of_a_pile_leaves_the_pile_in_place(monkeypatch):
    """The three pads touch together, so closing barely moves the object or what it stands on
    (a thumb that touched first pushed the object 5-7 mm and dragged the object below)."""
    scene = Scene("pile", (ObjectSpec("low", "small", "red", 3, *SIZES["small"][1:]),
                           ObjectSpec("top", "small", "green", 4, *SIZES["small"][1:])),
                  (Pile(("low", "top"), (0.45, 0.15)),))
    robot = SimRobot(scene)
    belief = belief_from_scene(scene)
    poses = []
    close = routines.close_hand

    def recorded(*args, **kwargs):
        poses.append(robot.debug_ground_truth_poses())
        out = close(*args, **kwargs)
        poses.append(robot.debug_ground_truth_poses())
        return out

    monkeypatch.setattr(routines, "close_hand", recorded)
    g = grab(robot, KinematicModel(belief.objects), belief, "top")
    assert g.success, g.details
    (before, after), moved = poses, {}
    for oid in ("low", "top"):
        moved[oid] = float(np.linalg.norm(after[oid][0] - before[oid][0]))
    # measured 3.0 and 1.0 mm; with the thumb touching first 11.5 and 4.2 mm
    assert moved["top"] < 0.005 and moved["low"] < 0.002, moved
    assert _tilt(after["low"][1]) < 0.05
    robot.close()


@pytest.mark.physics
def test_puton_onto_a_far_three_high_pile_sets_the_object_on_top():
    """Far out and high up the place plan ends with the hand tilted by a few degrees; the
    set-down keeps that tilt (turned vertical, it swung the object 3 cm off the pile, and it
    fell)."""
    small = SIZES["small"][1:]
    scene = Scene("tower", tuple(ObjectSpec(f"r{k}", "small", "red", 20 + k, *small)
                                 for k in range(1, 5)),
                  (Pile(("r1", "r2", "r4"), (0.5975, -0.2184)), Pile(("r3",), (0.3832, 0.3284))))
    robot = SimRobot(scene)
    belief = belief_from_scene(scene)
    model = KinematicModel(belief.objects)
    assert grab(robot, model, belief, "r3").success
    u = puton(robot, model, belief, "r4")
    assert u.success, (u.reason, u.details)
    poses = robot.debug_ground_truth_poses()
    (p3, R3), (p4, _) = poses["r3"], poses["r4"]
    assert np.hypot(*(p3[:2] - p4[:2])) < 0.01
    assert abs(p3[2] - p4[2] - small[1]) < 0.005
    assert _tilt(R3) < 0.05
    robot.close()


@pytest.mark.physics
def test_an_object_the_fingertips_no_longer_feel_is_let_go():
    """After a grab the hand holds r1 and the fingertips feel it: nothing changes. When the
    belief holds an object the empty hand does not feel (it left the hand after the routine),
    the belief lets it go."""
    scene = load_scene(PAPER)
    robot = SimRobot(scene)
    belief = belief_from_scene(scene)
    model = KinematicModel(belief.objects)
    assert let_go_if_lost(robot, model, belief) is None  # holds nothing
    assert grab(robot, model, belief, "r1").success
    assert let_go_if_lost(robot, model, belief) is None and belief.held_object == "r1"
    robot.close()
    robot = SimRobot(scene)  # an empty hand at home, while the belief holds g1
    belief = belief_from_scene(scene)
    belief.hold(Configuration(model, belief, robot.read_joints().q).grasp("g1"))
    assert let_go_if_lost(robot, model, belief) == "g1"
    assert belief.held_object is None
    robot.close()


def test_bad_requests_are_clear_errors():
    belief = Belief([ObjectShape("a", 0.034, 0.1)])
    model = KinematicModel(belief.objects)
    with pytest.raises(InputError, match="unknown object id 'zz'"):
        grab(None, model, belief, "zz")
    with pytest.raises(InputError, match="holds nothing"):
        puton(None, model, belief, "a")


@pytest.mark.parametrize("anytime", [True, False])
def test_the_routines_plan_anytime_by_default_and_one_shot_when_asked(monkeypatch, anytime):
    """grab asks the planner for an anytime plan unless MotorParameters(anytime=False); the
    planning is stubbed (an unusable plan), the request is what is checked."""
    asked = {}

    def planner(*args, anytime=None):
        asked["anytime"] = anytime
        report = SimpleNamespace(converged=False, reason="stub", min_clearance_m=0.0,
                                 usable=False, keeps_margin=False, closest=())
        return SimpleNamespace(report=report, result=SimpleNamespace(sweeps=()), time_s=0.0,
                               problem=SimpleNamespace(info={}))

    class Robot:
        def time_s(self):
            return 0.0

        def read_joints(self):
            return SimpleNamespace(q=np.array(HOME_Q))

    belief = Belief([ObjectShape("a", 0.034, 0.1)])
    monkeypatch.setattr(routines, "plan_reach", planner)
    monkeypatch.setattr(routines, "plan_figure_data", lambda plan: {})
    monkeypatch.setattr(routines, "_safe_posture", lambda *a, **k: None)
    params = routines.MotorParameters(anytime=anytime)
    g = grab(Robot(), KinematicModel(belief.objects), belief, "a", params)
    assert g.reason == "unreachable"
    assert asked["anytime"] == (params.anytime_settings if anytime else None)


def test_free_table_spot_keeps_the_pile_gap():
    belief = Belief([ObjectShape("a", 0.034, 0.1), ObjectShape("b", 0.034, 0.1)])
    belief.set_object_pose("a", (0.6, 0.0, 0.05))
    belief.set_object_pose("b", (0.5, 0.2, 0.05))
    x, y = free_table_spot(belief, "b")
    assert np.hypot(x - 0.6, y) >= 0.034 * 2 + 0.10 - 1e-9
    assert free_table_spot(belief, "b") == (x, y)  # deterministic


@pytest.mark.parametrize("tips_placed, reason", [((0.03, 0.01, 0.0), None),
                                                 ((0.01, 0.01, 0.0), "slip")])
def test_puton_sets_down_an_object_one_fingertip_still_feels(monkeypatch, tips_placed, reason):
    """At the end of the place motion the support may already carry an object that slid down
    in the grasp on the way (the tips then feel less): one fingertip in contact is enough to
    set it down and release it; none is a slip. The planning and the motions are stubbed: this
    is the routine's decision on the tactile readings alone."""
    class Robot:
        readings = [(0.3, 0.3, 0.3), tips_placed, (0.0, 0.0, 0.0)]

        def time_s(self):
            return 0.0

        def read_joints(self):
            return SimpleNamespace(q=np.array(HOME_Q))

        def read_tactile(self):
            tips = self.readings[min(self.calls, len(self.readings) - 1)]
            self.calls += 1
            y = np.zeros(6)
            y[list(FINGERTIPS)] = tips
            return SimpleNamespace(scalars=y)

        calls = 0

    belief = Belief([ObjectShape("a", 0.034, 0.1), ObjectShape("b", 0.034, 0.1)])
    model = KinematicModel(belief.objects)
    belief.hold(Configuration(model, belief).grasp("a"))
    monkeypatch.setattr(routines, "_plan_and_execute",
                        lambda *a, **k: SimpleNamespace(final_error_m=0.0))
    monkeypatch.setattr(routines, "_move_hand_centre", lambda *a, **k: 0.03)
    monkeypatch.setattr(routines, "_safe_posture", lambda *a, **k: None)
    monkeypatch.setattr(routines, "open_hand",
                        lambda *a, **k: SimpleNamespace(released=True, clear=True, trace=None))
    u = puton(Robot(), model, belief, "b")
    assert u.reason == reason and u.success == (reason is None)
    assert u.details["contacts_placed"] == (1 if reason is None else 0)


@pytest.mark.physics
def test_a_place_whose_motion_ends_short_of_its_goal_keeps_the_object(monkeypatch):
    """The place motion is followed, and then the arm is raised 4 cm (as if an obstacle the
    internal model does not know had stopped it above the goal): puton does not let go of r1
    there (in the agent's campaigns such objects fell beside their supports), but keeps it
    and reports ``unreachable``."""
    scene = load_scene(PAPER)
    robot = SimRobot(scene)
    belief = belief_from_scene(scene)
    model = KinematicModel(belief.objects)
    assert grab(robot, model, belief, "r1").success
    real_execute = routines.execute

    def stopped_short(robot_, problem, plan, **kwargs):
        ex = real_execute(robot_, problem, plan, **kwargs)
        hold = robot_.read_joints().q[list(routines.HAND_JOINT_INDICES)]
        routines._move_hand_centre(robot_, model, belief, (0.0, 0.0, 0.04), MotorParameters(),
                                   hold)
        goal = problem.info["goal_task"]
        measured = Configuration(model, belief, robot_.read_joints().q)
        error = float(np.linalg.norm(goal.target - goal.compute(measured)[0]))
        return replace(ex, final_error_m=error)

    monkeypatch.setattr(routines, "execute", stopped_short)
    u = puton(robot, model, belief, "r2")
    assert not u.success and u.reason == "unreachable", u.details
    assert u.details["place_error_m"] > 0.03
    assert belief.held_object == "r1"
    assert routines._fingertips_in_contact(robot, MotorParameters()) >= 2
    (p1, _), (p2, _) = (robot.debug_ground_truth_poses()[o] for o in ("r1", "r2"))
    assert p1[2] - p2[2] > 0.13  # in the hand above r2, not set down
    robot.close()
