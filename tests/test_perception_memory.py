"""The object memory across views and actions: Kalman updates, misses in view, objects hidden
by others, growing uncertainty, the hand."""

import numpy as np
import pytest

from pbi.perception.fusion import FusedEstimate
from pbi.perception.memory import MemoryParameters, ObjectMemory, Occluder
from pbi.robot.objects import ObjectSpec
from pbi.robot.workcell import VIEWS, PanTiltUnit, StereoRig

A = ObjectSpec("a", "big", "red", 1, 0.034, 0.10)
B = ObjectSpec("b", "big", "green", 2, 0.034, 0.10)
CAL = PanTiltUnit().calibration(StereoRig(), VIEWS["centre"])
UP = np.array([0.0, 0.0, 1.0])


def det(oid, pos, std=0.002, presence=0.99, t=0.0):
    return FusedEstimate(oid, np.array(pos, float), UP, 0.9, 1, t, np.eye(3) * std ** 2, 0.01,
                         presence)


def test_consistent_detections_are_fused_and_inconsistent_ones_restart_the_track():
    mem = ObjectMemory([A], MemoryParameters(drift_m_per_sqrt_s=0.0))
    mem.update([det("a", [0.5, 0.0, 0.05])], CAL, 0.0)
    mem.update([det("a", [0.502, 0.0, 0.05])], CAL, 1.0)
    t = mem.track("a")
    assert t.status == "seen" and t.position[0] == pytest.approx(0.501)
    assert t.position_cov[0, 0] == pytest.approx(0.002 ** 2 / 2)  # two equal informations
    assert t.presence == pytest.approx(1 / (1 + (0.01 / 0.99) ** 2))  # odds multiply
    mem.update([det("a", [0.53, 0.0, 0.05])], CAL, 2.0)  # 3 cm away: it moved
    t = mem.track("a")
    assert t.position[0] == pytest.approx(0.53) and mem.moved == {"a"}
    assert t.position_cov[0, 0] == pytest.approx(0.002 ** 2)


def test_an_object_that_toppled_where_it_stood_moved_and_what_stood_on_it_is_lost():
    """a toppled in place: its centre 1.6 cm lower, inside the position gate, its axis turned
    by 90 degrees: it moved (the track restarts), and b, set down on it and not seen since,
    did not stay there. An axis 10 degrees off (a tilt the estimates disagree on) is fused."""
    mem = ObjectMemory([A, B], MemoryParameters(drift_m_per_sqrt_s=0.0))
    mem.update([det("a", [0.5, 0.0, 0.05], std=0.006)], CAL, 0.0)
    tilted = np.array([np.sin(np.radians(10)), 0.0, np.cos(np.radians(10))])
    mem.update([FusedEstimate("a", np.array([0.5, 0.0, 0.05]), tilted, 0.9, 1, 1.0,
                              np.eye(3) * 0.006 ** 2, 0.05, 0.99)], CAL, 1.0)
    assert mem.moved == set() and mem.track("a").axis[0] > 0.0  # fused
    mem.placed("b", [0.5, 0.0, 0.15], UP, 2.0)
    lying = FusedEstimate("a", np.array([0.505, 0.0, 0.034]), np.array([1.0, 0.0, 0.0]), 0.9, 1,
                          3.0, np.eye(3) * 0.006 ** 2, 0.05, 0.99)
    mem.update([lying], CAL, 3.0)
    assert mem.moved == {"a"}
    assert mem.track("a").axis == pytest.approx([1.0, 0.0, 0.0])
    assert mem.track("a").position == pytest.approx([0.505, 0.0, 0.034])
    assert mem.track("b").status == "lost"


def test_unseen_objects_keep_their_pose_with_growing_uncertainty():
    q = 1e-3
    mem = ObjectMemory([A, B], MemoryParameters(drift_m_per_sqrt_s=q))
    mem.update([det("a", [0.5, 0.0, 0.05])], CAL, 0.0)
    other_view = PanTiltUnit().calibration(StereoRig(), (1.2, 0.6))  # a looks past the table
    mem.update([], other_view, 100.0)
    t = mem.track("a")
    assert t.status == "remembered" and t.presence == pytest.approx(0.99)
    assert t.position_cov[0, 0] == pytest.approx(0.002 ** 2 + q * q * 100.0)


def test_a_miss_in_view_lowers_presence_until_the_track_is_lost():
    p = MemoryParameters(miss_likelihood_ratio=0.1, lost_presence=0.5)
    mem = ObjectMemory([A], p)
    mem.update([det("a", [0.55, 0.0, 0.05], presence=0.99)], CAL, 0.0)
    mem.update([], CAL, 1.0)
    assert mem.track("a").status == "remembered"
    assert mem.track("a").presence == pytest.approx(9.9 / 10.9)
    mem.update([], CAL, 2.0)
    assert mem.track("a").status == "lost" and mem.track("a").position is None


def test_no_miss_evidence_for_an_object_hidden_behind_another():
    mem = ObjectMemory([A, B])
    eye = CAL.left.position
    front = np.array([0.45, 0.1, 0.05])
    away = (front - eye)[:2] / np.linalg.norm((front - eye)[:2])
    behind = front + np.r_[away * 0.08, 0.0]  # just beyond it, seen from the camera
    mem.update([det("a", front), det("b", behind)], CAL, 0.0)
    pres = mem.track("b").presence
    mem.update([det("a", front)], CAL, 1.0)
    assert mem.track("b").presence == pytest.approx(pres)  # hidden: no evidence
    mem.update([det("b", behind)], CAL, 2.0)
    mem.update([], CAL, 3.0)  # both gone from view although both would be shown
    assert mem.track("a").presence < 0.99


def test_no_miss_evidence_for_an_object_the_arm_hides():
    """A part of the robot between the camera and a track (an Occluder, the wrist waiting in
    view with an object) hides it as an object would: not seen, it is not missed; the same
    view without the occluder misses it."""
    eye = CAL.left.position
    place = np.array([0.5, 0.0, 0.05])
    wrist = eye + 0.6 * (place - eye)  # on the line of sight, nearer to the camera
    for occluders, missed in (([(Occluder(0.06, 0.12), wrist)], False), ((), True)):
        mem = ObjectMemory([A])
        mem.update([det("a", place)], CAL, 0.0)
        mem.update([], CAL, 1.0, occluders=occluders)
        assert (mem.track("a").presence < 0.99) == missed


def test_the_hand_moves_the_track():
    mem = ObjectMemory([A])
    mem.update([det("a", [0.5, 0.0, 0.05])], CAL, 0.0)
    mem.held("a", [0.4, 0.1, 0.3], UP, 1.0)
    mem.update([], CAL, 2.0, exclude=("a",))  # held: not judged by the view
    assert mem.track("a").status == "held" and mem.track("a").position[2] == 0.3
    mem.placed("a", [0.6, 0.2, 0.05], UP, 3.0)
    assert mem.track("a").status == "placed"
    assert mem.track("a").position_cov[0, 0] == pytest.approx(0.01 ** 2)
    mem.lose("a", 4.0)
    assert mem.track("a").status == "lost" and not mem.track("a").located


def test_an_object_on_one_that_moved_is_lost_and_one_the_hand_missed_too():
    mem = ObjectMemory([A, B])
    mem.update([det("a", [0.5, 0.0, 0.05]), det("b", [0.5, 0.0, 0.15])], CAL, 0.0)
    mem.update([det("a", [0.55, 0.0, 0.05])], CAL, 1.0)  # a moved 5 cm, b not seen
    assert mem.moved == {"a"} and mem.track("b").status == "lost"
    mem.update([det("b", [0.6, 0.2, 0.05])], CAL, 2.0)
    mem.felt_nothing("b", 3.0)
    assert mem.track("b").status == "lost"


def test_a_remembered_object_whose_place_a_seen_one_takes_is_lost():
    mem = ObjectMemory([A, B], MemoryParameters(drift_m_per_sqrt_s=0.0))
    mem.update([det("a", [0.5, 0.0, 0.15]), det("b", [0.5, 0.2, 0.05])], CAL, 0.0)
    mem.update([det("b", [0.5, 0.2, 0.05])], CAL, 1.0)  # a hidden from this view: kept
    assert mem.track("a").status in ("remembered", "seen")
    mem.update([det("b", [0.503, 0.004, 0.148])], CAL, 2.0)  # b is where a was
    assert mem.track("b").status == "seen" and mem.track("a").status == "lost"
    # beside it, touching (centres 2 r apart), the other keeps its place
    mem.update([det("a", [0.5, 0.0, 0.05]), det("b", [0.5, 0.0, 0.15])], CAL, 3.0)
    mem.update([det("b", [0.5, 0.068, 0.05])], CAL, 4.0)
    assert mem.track("a").status == "remembered"
