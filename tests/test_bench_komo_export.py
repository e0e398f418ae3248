"""The rai ``.g`` export of the robot and scene against the internal model's MuJoCo kinematics."""

from __future__ import annotations

import sys

import mujoco
import numpy as np
import pytest

from pbi.belief import Belief, Configuration, KinematicModel, ObjectShape
from pbi.bench import komo_export as rx
from pbi.bench import komo_peer
from pbi.cli.main import main
from pbi.errors import InputError
from pbi.motion.planner import grasp_posture, plan_reach
from pbi.motion.problems import HORIZON, reach_problem
from pbi.motion.warm_start import initial_trajectory
from pbi.robot.description import DOF, HOME_Q, JOINTS, RobotParameters
from pbi.sim.scene_belief import belief_from_scene
from pbi.world.scene import PAPER_SCENE, load_scene

SITES = ("hand_centre", "palm_face", "f1_tip", "f2_tip", "f3_tip", "f1_dist_pad", "f3_prox_pad")


@pytest.fixture
def model() -> Configuration:
    shapes = [ObjectShape("a", 0.035, 0.08), ObjectShape("b", 0.025, 0.05)]
    belief = Belief(shapes)
    belief.set_object_pose("a", (0.5, 0.1, 0.04))
    belief.set_object_pose("b", (0.45, -0.2, 0.025), (np.cos(0.3), 0.0, 0.0, np.sin(0.3)))
    return Configuration(KinematicModel(shapes), belief)


def _random_qs(model: Configuration, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    limits = model.model.limits
    return rng.uniform(limits[:, 0], limits[:, 1], size=(n, DOF))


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


def test_text_round_trip_keeps_every_frame(model: Configuration) -> None:
    frames = rx.world_frames(model)
    back = rx.parse_g(rx.to_text(frames))
    assert [f.name for f in back] == [f.name for f in frames]
    assert len({f.name for f in frames}) == len(frames)  # rai needs unique names
    for f, g in zip(frames, back, strict=True):
        assert (g.parent, g.joint, g.mimic, g.shape, g.contact) == \
            (f.parent, f.joint, f.mimic, f.shape, f.contact)
        np.testing.assert_allclose(g.pos + g.quat, f.pos + f.quat, atol=1e-11)


def test_joints_are_the_robot_joints_with_their_limits(model: Configuration) -> None:
    frames = rx.robot_frames()
    joints = [f for f in frames if f.joint and not f.mimic]
    assert tuple(f.name for f in joints) == JOINTS
    np.testing.assert_allclose([f.limits for f in joints], RobotParameters().limits(),
                               atol=1e-5)
    mimics = [f for f in frames if f.mimic]
    assert [(f.name, f.mimic) for f in mimics] == [("knuckle_3", "knuckle")]


def test_forward_kinematics_matches_mujoco(model: Configuration) -> None:
    frames = rx.parse_g(rx.to_text(rx.world_frames(model)))
    for q in _random_qs(model, 6, seed=3):
        model.update(q)
        poses = rx.frame_poses(frames, dict(zip(JOINTS, q, strict=True)))
        for s in SITES:
            np.testing.assert_allclose(poses[s][0], model.site_position(s), atol=1e-9)
            np.testing.assert_allclose(poses[s][1], model.site_rotation(s), atol=1e-9)
        # every collision shape sits where MuJoCo's geom does, its z on the geom's axis
        for f in frames:
            if not f.contact or f.name.startswith("obj_"):
                continue
            g = model.model.geom_id(f.name)
            np.testing.assert_allclose(poses[f.name][0], model.data.geom_xpos[g], atol=1e-9)


def test_shapes_have_the_mujoco_dimensions(model: Configuration) -> None:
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


def test_robotic_loads_the_export_with_the_same_kinematics(model: Configuration,
                                                           tmp_path) -> None:
    ry = pytest.importorskip("robotic")
    path = tmp_path / "world.g"
    path.write_text(rx.to_text(rx.world_frames(model)))
    C = ry.Config()
    C.addFile(str(path))
    assert C.getJointDimension() == DOF
    for q in _random_qs(model, 5, seed=11):
        model.update(q)
        C.setJointState(q, list(JOINTS))
        for s in ("hand_centre", "f1_tip", "f2_tip", "f3_tip"):
            np.testing.assert_allclose(C.getFrame(s).getPosition(), model.site_position(s),
                                       atol=1e-6)


def test_peer_komo_without_robotic_is_a_clear_error(monkeypatch, capsys) -> None:
    monkeypatch.setitem(sys.modules, "robotic", None)  # import robotic -> ImportError
    with pytest.raises(InputError, match="--peer komo.*make setup-komo"):
        komo_peer.import_robotic()
    assert main(["bench", "aico", "--json", "--peer", "komo", "--repeats", "1"]) == 2
    err = capsys.readouterr().err
    assert "--peer komo" in err and "make setup-komo" in err


def test_robotic_distances_match_mujoco_on_pbi_pairs(model: Configuration, tmp_path) -> None:
    """Capsules and boxes are exact in both; rai's cylinders are polygonal meshes (mm off)."""
    ry = pytest.importorskip("robotic")
    path = tmp_path / "world.g"
    path.write_text(rx.to_text(rx.world_frames(model)))
    C = ry.Config()
    C.addFile(str(path))
    cylinder = int(mujoco.mjtGeom.mjGEOM_CYLINDER)
    fromto = np.zeros(6)
    worst_exact = worst_cylinder = 0.0
    km = model.model
    for q in _random_qs(model, 4, seed=5):
        model.update(q)
        C.setJointState(q, list(JOINTS))
        for a, b in km.collision_pairs(None):
            d = mujoco.mj_geomDistance(km.mj_model, model.data, a, b, 10.0, fromto)
            if d <= 0:
                continue  # penetration depths are computed differently
            theirs = -C.eval(ry.FS.negDistance, [km.geom_name(a), km.geom_name(b)])[0][0]
            if cylinder in (km.mj_model.geom_type[a], km.mj_model.geom_type[b]):
                worst_cylinder = max(worst_cylinder, abs(theirs - d))
            else:
                worst_exact = max(worst_exact, abs(theirs - d))
    assert worst_exact < 1e-6
    assert worst_cylinder < 3e-3


def test_komo_reach_slices_are_pbi_slices() -> None:
    """KOMO's 4 phases x 100 slices are pbi's slices 1..400: the warm start put into KOMO
    comes back slice for slice, and KOMO's hand centre at phase time 4 is ours at t = T."""
    ry = pytest.importorskip("robotic")
    belief = belief_from_scene(load_scene(PAPER_SCENE))
    model = KinematicModel(belief.objects)
    init = initial_trajectory(reach_problem(model, belief, HOME_Q, "r2"))
    komo, grip = komo_peer.build_komo(ry, model, belief, HOME_Q, "r2")
    assert komo.getT() == HORIZON
    komo.initWithPath(np.ascontiguousarray(init[1:, :DOF]))
    np.testing.assert_allclose(komo.getPath(), init[1:, :DOF], atol=1e-12)
    end = Configuration(model, belief, init[-1, :DOF])
    np.testing.assert_allclose(komo.getFrame("hand_centre", 4.0).getPosition(),
                               end.site_position("hand_centre"), atol=1e-9)
    centre, _ = end.object_pose("r2")
    np.testing.assert_allclose(grip, centre + [0.0, 0.0, 0.03])


def test_peer_assessment_measures_pbi_plan_as_pbi_does() -> None:
    """The peer's clearance and final error, applied to pbi's own reach plan, are the figures
    pbi's assessment reports for it (the same pairs, the same model)."""
    scene = load_scene(PAPER_SCENE)
    belief = belief_from_scene(scene)
    model = KinematicModel(belief.objects)
    plan = plan_reach(model, belief_from_scene(scene), HOME_Q, "r2")
    centre, _ = belief.object_pose("r2")
    err, clearance, closest = komo_peer.assess_path(model, belief, plan.result.b[:, :DOF], "r2",
                                                    centre + [0.0, 0.0, 0.03])
    assert err == pytest.approx(plan.report.final_error_m, abs=1e-12)
    assert clearance == pytest.approx(plan.report.min_clearance_m, abs=1e-12)
    assert all(name != "obj_r2_col" for name in closest)
    end = komo_peer.end_conditions(model, belief, plan.result.b[:, :DOF], "r2")
    assert end["knuckle_rad"] == pytest.approx(np.pi / 3, abs=0.01)
    assert end["hand_tilt_rad"] < 0.02 and end["final_speed_rad_s"] < 0.01


def test_sphere_swept_grows_each_shape_by_the_radius() -> None:
    m = 0.015
    f = rx.GFrame("c", shape="cylinder", size=(0.1, 0.03), contact=1)
    assert rx.sphere_swept(f, m).shape == "ssCylinder"
    np.testing.assert_allclose(rx.sphere_swept(f, m).size, (0.13, 0.045, 0.015))
    box = rx.GFrame("b", shape="ssBox", size=(0.1, 0.06, 0.04, 0.01))
    np.testing.assert_allclose(rx.sphere_swept(box, m).size, (0.13, 0.09, 0.07, 0.025))
    cap = rx.GFrame("k", shape="capsule", size=(0.2, 0.05))
    np.testing.assert_allclose(rx.sphere_swept(cap, m).size, (0.2, 0.065))
    np.testing.assert_allclose(rx.sphere_swept(rx.GFrame("s", shape="sphere", size=(0.01,)),
                                               m).size, (0.025,))
    assert rx.sphere_swept(rx.GFrame("site"), m) == rx.GFrame("site")
    with pytest.raises(InputError, match="mesh"):
        rx.sphere_swept(rx.GFrame("x", shape="mesh", size=(1.0,)), m)


def test_swept_world_hangs_the_objects_from_the_table_with_rai_flags(
        model: Configuration) -> None:
    frames = rx.swept_world_frames(model, 0.015)
    by = {f.name: f for f in frames}
    assert {f.shape for f in frames if f.contact} == {"ssBox", "ssCylinder", "capsule"}
    assert by["obj_a"].parent == "table" and by["obj_a_col"].contact == 1
    assert by["link_3_geom"].contact == rx.ARM_CONTACT
    assert by["f2_knuckle_geom"].contact == by["f1_dist_geom"].contact == rx.FINGER_CONTACT
    back = {f.name: f for f in rx.parse_g(rx.to_text(frames))}
    assert all(back[n].contact == f.contact for n, f in by.items())
    # the objects keep their world poses under the table
    poses = rx.frame_poses(list(back.values()), {})
    for o in ("a", "b"):
        p, R = model.object_pose(o)
        np.testing.assert_allclose(poses[f"obj_{o}"][0], p, atol=1e-12)
        np.testing.assert_allclose(poses[f"obj_{o}"][1], R, atol=1e-12)


def _swept_config(ry, configuration: Configuration, tmp_path, margin_m):
    path = tmp_path / "swept.g"
    path.write_text(rx.to_text(rx.swept_world_frames(configuration, margin_m / 2)))
    C = ry.Config()
    C.addFile(str(path))
    return C


def test_rai_swept_distances_are_mujoco_distances_less_the_margin(model: Configuration,
                                                                  tmp_path) -> None:
    """Two shapes grown by m/2 each are m closer than the true ones: exact for capsules and
    boxes, within rai's cylinder meshes for the cylinders."""
    ry = pytest.importorskip("robotic")
    margin = 0.03
    C = _swept_config(ry, model, tmp_path, margin)
    cylinder = int(mujoco.mjtGeom.mjGEOM_CYLINDER)
    worst_exact = worst_cylinder = 0.0
    km = model.model
    for q in _random_qs(model, 3, seed=7):
        model.update(q)
        C.setJointState(q, list(JOINTS))
        for a, b in km.collision_pairs(None):
            d = mujoco.mj_geomDistance(km.mj_model, model.data, a, b, 10.0, np.zeros(6))
            if d <= margin:
                continue  # the grown shapes overlap: rai reports a penetration depth
            theirs = -C.eval(ry.FS.negDistance, [km.geom_name(a), km.geom_name(b)])[0][0]
            err = abs(theirs - (d - margin))
            if cylinder in (km.mj_model.geom_type[a], km.mj_model.geom_type[b]):
                worst_cylinder = max(worst_cylinder, err)
            else:
                worst_exact = max(worst_exact, err)
    assert worst_exact < 1e-6
    assert worst_cylinder < 3e-3


def test_rai_flags_give_pbi_pairs_but_the_middle_knuckle_ones(tmp_path) -> None:
    """rai's collidable pairs of the swept world, against pbi's collision pairs: all of pbi's
    but those of the middle finger's knuckle (on the palm's link, which the fingers' flag
    leaves out) and two arm pairs three links apart; none inside the margin at home."""
    ry = pytest.importorskip("robotic")
    belief = belief_from_scene(load_scene(PAPER_SCENE))
    model = KinematicModel(belief.objects)
    C = _swept_config(ry, Configuration(model, belief), tmp_path, 0.03)
    C.setJointState(HOME_Q, list(JOINTS))
    names = C.getCollidablePairs()
    rai = {frozenset(names[i:i + 2]) for i in range(0, len(names), 2)}
    pbi = {frozenset((model.geom_name(a), model.geom_name(b))) for a, b in
           model.collision_pairs(None)}
    missing = pbi - rai
    assert missing and all("f2_knuckle_geom" in p or "link_4_geom" in p for p in missing)
    assert len(missing) <= 8
    objects = {f"obj_{o.id}_col" for o in model.objects}
    assert not any(p <= objects | {"table"} for p in rai)  # the world never collides itself
    assert C.coll_totalViolation() == 0.0


@pytest.fixture(scope="module")
def paper_grasp():
    """The paper scene, pbi's reach of r2, the grasp posture at its end, and beliefs that hold
    r2 there."""
    scene = load_scene(PAPER_SCENE)
    belief = belief_from_scene(scene)
    model = KinematicModel(belief.objects)
    reach = plan_reach(model, belief, HOME_Q, "r2")
    q = grasp_posture(reach.result.b[-1, :DOF])

    def holding() -> Belief:
        b = belief_from_scene(scene)
        b.hold(Configuration(model, b, q).grasp("r2"))
        return b

    return scene, model, q, holding


def test_komo_place_carries_the_object_as_pbi_does(paper_grasp) -> None:
    """KOMO's place: the held object hangs from the palm, so along pbi's warm start of the
    place it sits where pbi's internal model puts it; its shape is out of the accumulated
    collisions."""
    ry = pytest.importorskip("robotic")
    _, model, q, holding = paper_grasp
    belief = holding()
    komo, problem = komo_peer.build_place(ry, model, belief, q, "r2", "r1")
    init = initial_trajectory(problem)
    komo.initWithPath(np.ascontiguousarray(init[1:, :DOF]))
    c = Configuration(model, belief)
    for t in (100, 250, 400):
        c.update(init[t, :DOF])
        p, R = c.object_pose("r2")
        f = komo.getFrame("obj_r2", t / 100)
        np.testing.assert_allclose(f.getPosition(), p, atol=1e-9)
        np.testing.assert_allclose(f.getRotationMatrix(), R, atol=1e-9)
    np.testing.assert_allclose(problem.info["target"], [0.55, -0.24, 0.255])
    belief.release(*c.held_object_placement())
    with pytest.raises(InputError, match="does not hold"):
        komo_peer.build_place(ry, model, belief, q, "r2", "r1")


def test_peer_figures_of_each_formulation_are_measured_by_pbi(paper_grasp) -> None:
    """A few KOMO evaluations of the accumulated reach and of the place: the figures carry the
    formulation and pbi's own measurements of KOMO's path (the solve is cut short: its
    feasibility is not the point here)."""
    pytest.importorskip("robotic")
    scene, model, q, holding = paper_grasp
    cut = {"stopEvals": 2}
    reach = komo_peer.peer_figures(lambda: belief_from_scene(scene), HOME_Q, "r2", 1,
                                   options=cut, collisions="accumulated")
    assert reach["collisions"] == "accumulated" and reach["init"] == "pbi warm start"
    assert reach["evals"] <= 3 and np.isfinite(reach["min_clearance_m"])
    assert reach["final_error_m"] >= 0 and len(reach["time_s_all"]) == 1
    place = komo_peer.place_figures(holding, q, "r2", "r1", 1, options=cut, warm_start=False)
    assert place["problem"] == "place r2 on r1" and place["init"].startswith("KOMO")
    # from KOMO's own initialisation (the grasp held) two evaluations leave the object far
    # from its place: pbi's assessment says so
    assert place["final_error_m"] > 0.1
    with pytest.raises(InputError, match="collisions"):
        komo_peer.solve_reach(model, belief_from_scene(scene), HOME_Q, "r2",
                              collisions="nearest")


def test_unknown_komo_formulation_is_a_clear_error(capsys) -> None:
    assert main(["bench", "aico", "--json", "--peer", "komo", "--komo", "reach_pairs_warm,x",
                 "--repeats", "1"]) == 2
    err = capsys.readouterr().err
    assert "--komo" in err and "unknown formulation(s) x;" in err
