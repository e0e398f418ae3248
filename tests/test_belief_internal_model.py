"""The internal model: forward kinematics against the simulator, distance Jacobians against
finite differences, held objects moving with the palm, collision pairs."""

import mujoco
import numpy as np
import pytest

from pbi.belief.internal_model import InternalModel, ObjectShape
from pbi.robot.description import HOME_Q
from pbi.world.sim_robot import SimRobot


@pytest.fixture(scope="module")
def model():
    im = InternalModel([ObjectShape("a", 0.034, 0.10), ObjectShape("b", 0.026, 0.085)])
    im.set_object_pose("a", [0.5, 0.0, 0.05])
    im.set_object_pose("b", [0.5, 0.2, 0.0425])
    return im


@pytest.mark.physics
def test_kinematics_match_the_simulated_robot(model):
    robot = SimRobot(None)
    q = np.array(HOME_Q) + 0.1
    robot.world.set_robot_q(robot.data, q)
    mujoco.mj_kinematics(robot.model, robot.data)
    model.set_q(q)
    for site in ("hand_centre", "f1_tip", "f2_tip", "f3_tip"):
        assert np.allclose(model.site_pos(site), robot.data.site(site).xpos, atol=1e-9)
    robot.close()


def test_site_jacobian_matches_finite_differences(model):
    rng = np.random.default_rng(1)
    for _ in range(3):
        q = np.array(HOME_Q) + rng.normal(0, 0.3, 14)
        model.set_q(q)
        J = model.site_jacobian("f1_tip")
        num = np.zeros((3, 14))
        for k in range(14):
            e = np.zeros(14)
            e[k] = 1e-6
            model.set_q(q + e)
            p = model.site_pos("f1_tip")
            model.set_q(q - e)
            num[:, k] = (p - model.site_pos("f1_tip")) / 2e-6
        assert np.abs(J - num).max() / np.abs(num).max() < 1e-5


def _pose_near_object(model):
    """A configuration with the hand close to object a (found by a few gradient steps)."""
    q = np.array(HOME_Q)
    target = np.array([0.5, 0.0, 0.16])
    for _ in range(200):
        model.set_q(q)
        J = model.site_jacobian("hand_centre")[:, :7]
        e = target - model.site_pos("hand_centre")
        q[:7] += J.T @ np.linalg.solve(J @ J.T + 1e-3 * np.eye(3), e)
    return q


def test_distance_jacobians_match_finite_differences(model):
    model.model.opt.ccd_tolerance = 1e-10  # the default (1e-6) is noisier than the FD step
    q = _pose_near_object(model)
    # a generic hand posture: parallel faces (knuckle 0) make box-box distances non-smooth
    q[7:] += np.random.default_rng(2).uniform(0.05, 0.2, 7)
    pairs = model.collision_pairs()
    model.set_q(q)
    near = model.proximities(pairs, 0.05)
    assert near, "no pair within 5 cm"
    assert any("obj_a" in n for p in near for n in p.names)
    for prox in near:
        num = np.zeros(14)
        for k in range(14):
            e = np.zeros(14)
            e[k] = 1e-5
            vals = []
            for sign in (1, -1):
                model.set_q(q + sign * e)
                d = [p.d for p in model.proximities(pairs, 0.2, False) if p.names == prox.names]
                vals.append(d[0])
            num[k] = (vals[0] - vals[1]) / 2e-5
        model.set_q(q)
        scale = max(np.abs(num).max(), 1e-2)
        assert np.abs(prox.J - num).max() / scale < 1e-4, prox.names


def test_penetration_is_negative_distance(model):
    q = _pose_near_object(model)
    model.set_q(q)
    model.set_object_pose("b", model.site_pos("palm_face"))  # an object inside the palm
    pen = [p for p in model.proximities(model.collision_pairs(), 0.03) if "obj_b_col" in p.names]
    assert pen and min(p.d for p in pen) < 0
    model.set_object_pose("b", [0.5, 0.2, 0.0425])


def test_held_object_moves_with_the_palm():
    im = InternalModel([ObjectShape("a", 0.034, 0.10)])
    q = np.array(HOME_Q)
    im.set_q(q)
    c = im.site_pos("hand_centre")
    im.set_object_pose("a", c)
    im.grasp_object("a")
    assert im.held_object == "a"
    q2 = q.copy()
    q2[0] += 0.3
    im.set_q(q2)
    pos, _ = im.object_pose("a")
    assert np.allclose(pos, im.site_pos("hand_centre"), atol=1e-9)
    pairs = im.collision_pairs()
    names = {im.geom_name(g) for pair in pairs for g in pair}
    held = im.geom_id("obj_a_col")
    assert all(im.geom_name(b) in ("table",) or b == held or a == held
               for a, b in pairs if held in (a, b))
    assert "obj_a_col" in names
    im.release_object()
    im.set_q(q)
    assert np.allclose(im.object_pose("a")[0], pos)


def test_the_held_object_has_the_frames_forward_kinematics_gives_it():
    """set_q moves a held object without a second kinematics pass: its body's and geom's world
    frames are those mj_kinematics computes from the mocap pose set_q leaves."""
    import mujoco

    im = InternalModel([ObjectShape("a", 0.034, 0.10), ObjectShape("b", 0.03, 0.08)])
    q = np.array(HOME_Q)
    im.set_q(q)
    im.set_object_pose("a", im.site_pos("hand_centre") + [0.0, 0.01, -0.02],
                       (0.9, 0.1, -0.3, 0.2) / np.linalg.norm((0.9, 0.1, -0.3, 0.2)))
    im.grasp_object("a")
    rng = np.random.default_rng(0)
    for _ in range(3):
        im.set_q(q + rng.normal(size=q.shape) * 0.2)
        d = im.data
        b, g = im.body_id("obj_a"), im.geom_id("obj_a_col")
        fast = [d.xpos[b].copy(), d.xmat[b].copy(), d.xquat[b].copy(), d.geom_xpos[g].copy(),
                d.geom_xmat[g].copy()]
        mujoco.mj_kinematics(im.model, d)
        full = [d.xpos[b], d.xmat[b], d.xquat[b], d.geom_xpos[g], d.geom_xmat[g]]
        for a_, b_ in zip(fast, full, strict=True):
            np.testing.assert_allclose(a_, b_, atol=1e-12)


def test_excluding_the_target_object(model):
    all_pairs = model.collision_pairs()
    without = model.collision_pairs(exclude_objects=("a",))
    ga = model.geom_id("obj_a_col")
    assert any(ga in p for p in all_pairs) and not any(ga in p for p in without)


def test_unknown_object_is_an_error(model):
    from pbi.errors import InputError

    with pytest.raises(InputError, match="zz"):
        model.set_object_pose("zz", [0, 0, 0])


def test_bounds_of_many_stored_configurations_equal_those_of_each(model):
    """lower_bounds_many over stored geom poses equals lower_bounds at each configuration,
    and every bound is below the exact distance of its (separated) pair."""
    rng = np.random.default_rng(5)
    pairs = np.asarray(model.collision_pairs(), dtype=int)
    qs = np.array(HOME_Q) + rng.normal(0, 0.4, (6, 14))
    xpos, xmat, single = [], [], []
    for q in qs:
        model.set_q(q)
        xpos.append(model.data.geom_xpos.copy())
        xmat.append(model.data.geom_xmat.copy())
        single.append(model.lower_bounds(pairs))
    many = model.lower_bounds_many(pairs, np.array(xpos), np.array(xmat))
    np.testing.assert_allclose(many, np.array(single), rtol=1e-12, atol=1e-12)
    model.set_q(qs[-1])
    for p in model.proximities(pairs, 1.0, with_jacobians=False):
        if p.d <= 0.0:
            continue  # bounds are for separated shapes
        k = next(j for j, (a, b) in enumerate(pairs)
                 if {model.geom_name(a), model.geom_name(b)} == set(p.names))
        assert many[-1, k] <= p.d + 1e-9
