"""The rai ``.g`` export of the robot and scene against the internal model's MuJoCo kinematics."""

from __future__ import annotations

import numpy as np
import pytest

from pbi.belief.internal_model import InternalModel, ObjectShape
from pbi.bench import komo_export as rx
from pbi.errors import InputError
from pbi.robot.description import DOF, HOME_Q, JOINTS, RobotParameters

SITES = ("hand_centre", "palm_face", "f1_tip", "f2_tip", "f3_tip", "f1_dist_pad", "f3_prox_pad")


@pytest.fixture(scope="module")
def model() -> InternalModel:
    im = InternalModel([ObjectShape("a", 0.035, 0.08), ObjectShape("b", 0.025, 0.05)])
    im.set_object_pose("a", (0.5, 0.1, 0.04))
    im.set_object_pose("b", (0.45, -0.2, 0.025), (np.cos(0.3), 0.0, 0.0, np.sin(0.3)))
    return im


def _random_qs(model: InternalModel, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return rng.uniform(model.limits[:, 0], model.limits[:, 1], size=(n, DOF))


def test_quaternion_helpers() -> None:
    # a quarter turn about x takes z onto -y
    q = rx.quat_z_to([0.0, -1.0, 0.0])
    np.testing.assert_allclose(rx.quat_matrix(q) @ [0, 0, 1], [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(q, [np.sqrt(0.5), np.sqrt(0.5), 0, 0], atol=1e-12)
    np.testing.assert_allclose(rx.quat_matrix(rx.quat_z_to([0, 0, -1])) @ [0, 0, 1],
                               [0, 0, -1], atol=1e-12)
    a, b = rx.quat_z_to([1, 2, 3]), rx.quat_z_to([-1, 0.5, 0.2])
    np.testing.assert_allclose(rx.quat_matrix(rx.quat_mul(a, b)),
                               rx.quat_matrix(a) @ rx.quat_matrix(b), atol=1e-12)


def test_text_round_trip_keeps_every_frame(model: InternalModel) -> None:
    frames = rx.world_frames(model)
    back = rx.parse_g(rx.to_text(frames))
    assert [f.name for f in back] == [f.name for f in frames]
    assert len({f.name for f in frames}) == len(frames)  # rai needs unique names
    for f, g in zip(frames, back, strict=True):
        assert (g.parent, g.joint, g.mimic, g.shape, g.contact) == \
            (f.parent, f.joint, f.mimic, f.shape, f.contact)
        np.testing.assert_allclose(g.pos + g.quat, f.pos + f.quat, atol=1e-11)


def test_joints_are_the_robot_joints_with_their_limits(model: InternalModel) -> None:
    frames = rx.robot_frames()
    joints = [f for f in frames if f.joint and not f.mimic]
    assert tuple(f.name for f in joints) == JOINTS
    np.testing.assert_allclose([f.limits for f in joints], RobotParameters().limits(),
                               atol=1e-5)
    mimics = [f for f in frames if f.mimic]
    assert [(f.name, f.mimic) for f in mimics] == [("knuckle_3", "knuckle")]


def test_forward_kinematics_matches_mujoco(model: InternalModel) -> None:
    frames = rx.parse_g(rx.to_text(rx.world_frames(model)))
    for q in _random_qs(model, 6, seed=3):
        model.set_q(q)
        poses = rx.frame_poses(frames, dict(zip(JOINTS, q, strict=True)))
        for s in SITES:
            np.testing.assert_allclose(poses[s][0], model.site_pos(s), atol=1e-9)
            np.testing.assert_allclose(poses[s][1], model.site_xmat(s), atol=1e-9)
        # every collision shape sits where MuJoCo's geom does, its z on the geom's axis
        for f in frames:
            if not f.contact or f.name.startswith("obj_"):
                continue
            g = model.geom_id(f.name)
            np.testing.assert_allclose(poses[f.name][0], model.data.geom_xpos[g], atol=1e-9)
    model.set_q(HOME_Q)


def test_shapes_have_the_mujoco_dimensions(model: InternalModel) -> None:
    frames = {f.name: f for f in rx.world_frames(model)}
    p = RobotParameters()
    # palm: cylinder radius 0.045, length 0.07; a proximal segment: box 2 x half sizes
    assert frames["palm_geom"].shape == "cylinder"
    np.testing.assert_allclose(frames["palm_geom"].size, (p.palm_length_m, p.palm_radius_m))
    np.testing.assert_allclose(frames["f1_prox_geom"].size,
                               (2 * p.finger_half_thickness_m, 2 * p.finger_half_width_m,
                                p.proximal_m, 0.0))
    # the upper arm's capsule: the segment between its fromto ends, radius 0.055
    r = p.arm_radius_m[2]
    np.testing.assert_allclose(frames["link_3_geom"].size,
                               (p.upper_arm_m - 2 * 0.9 * r, r), atol=1e-9)
    np.testing.assert_allclose(frames["obj_a_col"].size, (0.08, 0.035))
    np.testing.assert_allclose(frames["obj_b"].pos, (0.45, -0.2, 0.025))
    assert frames["table"].parent is None and frames["table"].contact


def test_parse_rejects_a_malformed_line() -> None:
    with pytest.raises(InputError, match="line 2"):
        rx.parse_g("a: { }\nthis is not a frame\n", "x.g")
    with pytest.raises(InputError, match="Q"):
        rx.parse_g("a: { }\nb(a): { Q: [1, 2] }\n", "x.g")


def test_robotic_loads_the_export_with_the_same_kinematics(model: InternalModel,
                                                           tmp_path) -> None:
    ry = pytest.importorskip("robotic")
    path = tmp_path / "world.g"
    path.write_text(rx.to_text(rx.world_frames(model)))
    C = ry.Config()
    C.addFile(str(path))
    assert C.getJointDimension() == DOF
    for q in _random_qs(model, 5, seed=11):
        model.set_q(q)
        C.setJointState(q, list(JOINTS))
        for s in ("hand_centre", "f1_tip", "f2_tip", "f3_tip"):
            np.testing.assert_allclose(C.getFrame(s).getPosition(), model.site_pos(s),
                                       atol=1e-6)
    model.set_q(HOME_Q)


def test_peer_komo_without_robotic_is_a_clear_error(monkeypatch, capsys) -> None:
    import sys

    from pbi.bench import komo_peer
    from pbi.cli.main import main

    monkeypatch.setitem(sys.modules, "robotic", None)  # import robotic -> ImportError
    with pytest.raises(InputError, match="--peer komo.*make setup-komo"):
        komo_peer.import_robotic()
    assert main(["bench", "aico", "--json", "--peer", "komo", "--repeats", "1"]) == 2
    err = capsys.readouterr().err
    assert "--peer komo" in err and "make setup-komo" in err


def test_robotic_distances_match_mujoco_on_pbi_pairs(model: InternalModel, tmp_path) -> None:
    """Capsules and boxes are exact in both; rai's cylinders are polygonal meshes (mm off)."""
    import mujoco

    ry = pytest.importorskip("robotic")
    path = tmp_path / "world.g"
    path.write_text(rx.to_text(rx.world_frames(model)))
    C = ry.Config()
    C.addFile(str(path))
    cylinder = int(mujoco.mjtGeom.mjGEOM_CYLINDER)
    fromto = np.zeros(6)
    worst_exact = worst_cylinder = 0.0
    for q in _random_qs(model, 4, seed=5):
        model.set_q(q)
        C.setJointState(q, list(JOINTS))
        for a, b in model.collision_pairs():
            d = mujoco.mj_geomDistance(model.model, model.data, a, b, 10.0, fromto)
            if d <= 0:
                continue  # penetration depths are computed differently
            theirs = -C.eval(ry.FS.negDistance, [model.geom_name(a), model.geom_name(b)])[0][0]
            if cylinder in (model.model.geom_type[a], model.model.geom_type[b]):
                worst_cylinder = max(worst_cylinder, abs(theirs - d))
            else:
                worst_exact = max(worst_exact, abs(theirs - d))
    model.set_q(HOME_Q)
    assert worst_exact < 1e-6
    assert worst_cylinder < 3e-3


def test_komo_reach_slices_are_pbi_slices() -> None:
    """KOMO's 4 phases x 100 slices are pbi's slices 1..400: the warm start put into KOMO
    comes back slice for slice, and KOMO's hand centre at phase time 4 is ours at t = T."""
    ry = pytest.importorskip("robotic")
    from pbi.bench import komo_peer
    from pbi.motion.problems import HORIZON, initial_trajectory, reach_problem
    from pbi.sim.scene_belief import internal_model_from_scene
    from pbi.world.scene import PAPER_SCENE, load_scene

    model = internal_model_from_scene(load_scene(PAPER_SCENE))
    init = initial_trajectory(reach_problem(model, HOME_Q, "r2"))
    komo, grip = komo_peer.build_komo(ry, model, HOME_Q, "r2")
    assert komo.getT() == HORIZON
    komo.initWithPath(np.ascontiguousarray(init[1:, :DOF]))
    np.testing.assert_allclose(komo.getPath(), init[1:, :DOF], atol=1e-12)
    model.set_q(init[-1, :DOF])
    np.testing.assert_allclose(komo.getFrame("hand_centre", 4.0).getPosition(),
                               model.site_pos("hand_centre"), atol=1e-9)
    centre, _ = model.object_pose("r2")
    np.testing.assert_allclose(grip, centre + [0.0, 0.0, 0.03])


def test_peer_assessment_measures_pbi_plan_as_pbi_does() -> None:
    """The peer's clearance and final error, applied to pbi's own reach plan, are the figures
    pbi's assessment reports for it (the same pairs, the same model)."""
    from pbi.bench import komo_peer
    from pbi.motion.planner import plan_reach
    from pbi.sim.scene_belief import internal_model_from_scene
    from pbi.world.scene import PAPER_SCENE, load_scene

    scene = load_scene(PAPER_SCENE)
    plan = plan_reach(internal_model_from_scene(scene), HOME_Q, "r2")
    model = internal_model_from_scene(scene)
    centre, _ = model.object_pose("r2")
    err, clearance, closest = komo_peer.assess_path(model, plan.result.b[:, :DOF], "r2",
                                                    centre + [0.0, 0.0, 0.03])
    assert err == pytest.approx(plan.report.final_error_m, abs=1e-12)
    assert clearance == pytest.approx(plan.report.min_clearance_m, abs=1e-12)
    assert all(name != "obj_r2_col" for name in closest)
    end = komo_peer.end_conditions(model, plan.result.b[:, :DOF], "r2")
    assert end["knuckle_rad"] == pytest.approx(np.pi / 3, abs=0.01)
    assert end["hand_tilt_rad"] < 0.02 and end["final_speed_rad_s"] < 0.01
