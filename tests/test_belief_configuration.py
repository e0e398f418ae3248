"""The internal model: forward kinematics against the simulator, distance Jacobians against
finite differences, held objects moving with the palm, collision pairs, and a configuration
that follows its belief."""

import mujoco
import numpy as np
import pytest

from pbi.belief import Belief, Configuration, KinematicModel, ObjectShape
from pbi.belief.kinematic_model import FIXED_GEOMETRY_ALLOWANCE_M
from pbi.errors import InputError
from pbi.robot.description import HOME_Q
from pbi.world.sim_robot import SimRobot

SHAPES = [ObjectShape("a", 0.034, 0.10), ObjectShape("b", 0.026, 0.085)]


def _belief() -> Belief:
    belief = Belief(SHAPES)
    belief.set_object_pose("a", [0.5, 0.0, 0.05])
    belief.set_object_pose("b", [0.5, 0.2, 0.0425])
    return belief


@pytest.fixture(scope="module")
def model() -> KinematicModel:
    return KinematicModel(SHAPES)


@pytest.fixture(scope="module")
def exact_model() -> KinematicModel:
    """Distances exact well below the finite differences' resolution (default 1e-6 m)."""
    return KinematicModel(SHAPES, ccd_tolerance=1e-10)


@pytest.mark.physics
def test_kinematics_match_the_simulated_robot(model):
    robot = SimRobot(None)
    q = np.array(HOME_Q) + 0.1
    robot.world.set_robot_q(robot.data, q)
    mujoco.mj_kinematics(robot.model, robot.data)
    c = Configuration(model, _belief(), q)
    for site in ("hand_centre", "f1_tip", "f2_tip", "f3_tip"):
        assert np.allclose(c.site_position(site), robot.data.site(site).xpos, atol=1e-9)
    robot.close()


def test_site_jacobian_matches_finite_differences(model):
    rng = np.random.default_rng(1)
    c = Configuration(model, _belief())
    for _ in range(3):
        q = np.array(HOME_Q) + rng.normal(0, 0.3, 14)
        c.update(q)
        J = c.site_jacobian("f1_tip")
        num = np.zeros((3, 14))
        for k in range(14):
            e = np.zeros(14)
            e[k] = 1e-6
            c.update(q + e)
            p = c.site_position("f1_tip")
            c.update(q - e)
            num[:, k] = (p - c.site_position("f1_tip")) / 2e-6
        assert np.abs(J - num).max() / np.abs(num).max() < 1e-5


def _pose_near_object(c: Configuration) -> np.ndarray:
    """A configuration with the hand close to object a (found by a few gradient steps)."""
    q = np.array(HOME_Q)
    target = np.array([0.5, 0.0, 0.16])
    for _ in range(200):
        c.update(q)
        J = c.site_jacobian("hand_centre")[:, :7]
        e = target - c.site_position("hand_centre")
        q[:7] += J.T @ np.linalg.solve(J @ J.T + 1e-3 * np.eye(3), e)
    return q


def test_distance_jacobians_match_finite_differences(exact_model):
    belief = _belief()
    c = Configuration(exact_model, belief)
    q = _pose_near_object(c)
    # a generic hand posture: parallel faces (knuckle 0) make box-box distances non-smooth
    q[7:] += np.random.default_rng(2).uniform(0.05, 0.2, 7)
    pairs = exact_model.collision_pairs(belief.held_object)
    c.update(q)
    near = c.proximities(pairs, 0.05)
    assert near, "no pair within 5 cm"
    assert any("obj_a" in n for p in near for n in p.names)
    for prox in near:
        num = np.zeros(14)
        for k in range(14):
            e = np.zeros(14)
            e[k] = 1e-5
            vals = []
            for sign in (1, -1):
                c.update(q + sign * e)
                d = [p.d for p in c.proximities(pairs, 0.2, False) if p.geoms == prox.geoms]
                vals.append(d[0])
            num[k] = (vals[0] - vals[1]) / 2e-5
        scale = max(np.abs(num).max(), 1e-2)
        assert np.abs(prox.J - num).max() / scale < 1e-4, prox.names


def test_penetration_is_negative_distance(model):
    belief = _belief()
    c = Configuration(model, belief)
    q = _pose_near_object(c)
    c.update(q)
    belief.set_object_pose("b", c.site_position("palm_face"))  # an object inside the palm
    c.update(q)
    pairs = model.collision_pairs(belief.held_object)
    pen = [p for p in c.proximities(pairs, 0.03) if "obj_b_col" in p.names]
    assert pen and min(p.d for p in pen) < 0


def test_held_object_moves_with_the_palm(model):
    belief = Belief(SHAPES)
    q = np.array(HOME_Q)
    c = Configuration(model, belief, q)
    belief.set_object_pose("a", c.site_position("hand_centre"))
    c.update(q)
    belief.hold(c.grasp("a"))
    assert belief.held_object == "a"
    q2 = q.copy()
    q2[0] += 0.3
    c.update(q2)
    pos, _ = c.object_pose("a")
    assert np.allclose(pos, c.site_position("hand_centre"), atol=1e-9)
    pairs = model.collision_pairs(belief.held_object)
    held = model.object_geom("a")
    assert all(model.geom_name(b) == "table" or b == held or a == held
               for a, b in pairs if held in (a, b))
    assert "obj_a_col" in {model.geom_name(g) for pair in pairs for g in pair}
    assert not any(held in p for p in model.collision_pairs(None, exclude_objects=("a",)))
    belief.release(*c.held_object_placement())
    c.update(q)
    assert belief.held_object is None
    assert np.allclose(c.object_pose("a")[0], pos, atol=1e-12)


def test_the_held_object_has_the_frames_forward_kinematics_gives_it(model):
    """update moves a held object without a second kinematics pass: its body's and geom's
    world frames are those full forward kinematics gives an object standing at that pose."""
    belief = Belief(SHAPES)
    q = np.array(HOME_Q)
    c = Configuration(model, belief, q)
    quat = np.array((0.9, 0.1, -0.3, 0.2)) / np.linalg.norm((0.9, 0.1, -0.3, 0.2))
    belief.set_object_pose("a", c.site_position("hand_centre") + [0.0, 0.01, -0.02], quat)
    c.update(q)
    belief.hold(c.grasp("a"))
    rng = np.random.default_rng(0)
    b, g = model.object_body("a"), model.object_geom("a")
    for _ in range(3):
        c.update(q + rng.normal(size=q.shape) * 0.2)
        standing = Belief(SHAPES)
        standing.set_object_pose("a", *c.held_object_placement())
        full = Configuration(model, standing, c.q)
        for name in ("xpos", "xmat"):
            np.testing.assert_allclose(getattr(c.data, name)[b], getattr(full.data, name)[b],
                                       atol=1e-12)
        for name in ("geom_xpos", "geom_xmat"):
            np.testing.assert_allclose(getattr(c.data, name)[g], getattr(full.data, name)[g],
                                       atol=1e-12)


@pytest.mark.parametrize("holding", [False, True])
def test_geom_poses_of_many_configurations_are_those_of_one_at_a_time(model, holding):
    belief = _belief()
    c = Configuration(model, belief)
    if holding:
        belief.set_object_pose("a", c.site_position("hand_centre") + [0.0, 0.01, -0.02])
        c.update(c.q)
        belief.hold(c.grasp("a"))
    qs = np.array(HOME_Q) + np.random.default_rng(1).normal(size=(5, len(HOME_Q))) * 0.3
    xpos, xmat = c.geom_poses_many(qs)
    one = Configuration(model, belief)
    for i, q in enumerate(qs):
        one.update(q)
        np.testing.assert_array_equal(xpos[i], one.geom_poses()[0])
        np.testing.assert_array_equal(xmat[i], one.geom_poses()[1])
    # left at the last q, Jacobians included
    np.testing.assert_array_equal(c.q, qs[-1])
    np.testing.assert_array_equal(c.site_jacobian("hand_centre"),
                                  one.site_jacobian("hand_centre"))
    assert c.geom_poses_many(qs[:0])[0].shape == (0, model.mj_model.ngeom, 3)


def test_a_configuration_reads_the_belief_again_at_its_next_update(model):
    belief = _belief()
    c = Configuration(model, belief)
    np.testing.assert_array_equal(c.object_pose("a")[0], [0.5, 0.0, 0.05])
    belief.set_object_pose("a", [0.4, 0.1, 0.05])
    np.testing.assert_array_equal(c.object_pose("a")[0], [0.5, 0.0, 0.05])  # until it moves
    c.update(c.q)
    np.testing.assert_array_equal(c.object_pose("a")[0], [0.4, 0.1, 0.05])
    with pytest.raises(InputError, match="objects"):
        Configuration(model, Belief(SHAPES[:1]))


def test_a_query_is_answered_once_per_configuration(model):
    """The same proximity query before the next update returns the configuration's result;
    after an update it is computed there again."""
    belief = _belief()
    c = Configuration(model, belief)
    pairs = model.collision_pairs(None)
    first = c.proximities(pairs, 0.3)
    assert first and c.proximities(pairs, 0.3) is first
    assert c.proximities(pairs, 0.3, with_jacobians=False) is not first
    c.update(np.array(HOME_Q) + 0.05)
    again = c.proximities(pairs, 0.3)
    assert again is not first and [p.d for p in again] != [p.d for p in first]


def test_unknown_object_is_an_error(model):
    with pytest.raises(InputError, match="zz"):
        _belief().set_object_pose("zz", [0, 0, 0])
    with pytest.raises(InputError, match="zz"):
        Configuration(model, _belief()).object_pose("zz")


def test_bounds_are_below_the_distances_and_the_capsules_tighten_them(model):
    """lower_bounds_many over stored geom poses equals lower_bounds at each configuration;
    the enclosing capsules raise the spheres' and boxes' bounds (tighten_below=-inf leaves
    them out) by a millimetre or more for most of the proximal finger segments' pairs; every
    bound is below the exact distance of its (separated) pair, and negative where the shapes
    penetrate; so with the fingers' allowances against the table and the base, below the
    counted distance."""
    rng = np.random.default_rng(5)
    belief = _belief()
    pairs = model.with_allowance(model.collision_pairs(None))
    qs = np.array(HOME_Q) + rng.normal(0, 0.4, (6, 14))
    c = Configuration(model, belief)
    xpos, xmat, single = [], [], []
    for q in qs:
        c.update(q)
        pos, mat = c.geom_poses()
        xpos.append(pos)
        xmat.append(mat)
        single.append(c.lower_bounds(pairs))
    single = np.array(single)
    many = pairs.lower_bounds_many(np.array(xpos), np.array(xmat))
    np.testing.assert_array_equal(many, single)
    loose = pairs.lower_bounds_many(np.array(xpos), np.array(xmat), -np.inf)
    assert np.all(many >= loose)
    fingers = [k for k, (a, b) in enumerate(pairs)
               if "prox" in model.geom_name(a) and "prox" in model.geom_name(b)]
    assert fingers and (many[:, fingers] > loose[:, fingers] + 1e-3).mean() > 0.5
    m, fromto = model.mj_model, np.zeros(6)
    for q, bounds in zip(qs, many, strict=True):
        c.update(q)
        exact = np.array([mujoco.mj_geomDistance(m, c.data, a, b, 10.0, fromto)
                          for a, b in pairs])
        counted = exact + pairs.allowance  # the fingers' pairs with the table and the base
        assert np.all(bounds <= np.maximum(counted, 0.0) + 1e-9)
        assert np.all(bounds[exact < 0.0] < 0.0)


def test_min_distance_is_the_minimum_over_every_pair(model):
    """The branch and bound over the pairs' lower bounds gives the exhaustive minimum of the
    exact distances (capped at the horizon), also where shapes penetrate, and with the
    fingers' allowances."""
    rng = np.random.default_rng(11)
    belief = _belief()
    pairs = model.with_allowance(model.collision_pairs(None))
    c = Configuration(model, belief)
    m, fromto = model.mj_model, np.zeros(6)
    for q in np.array(HOME_Q) + rng.normal(0, 0.6, (12, 14)):
        c.update(q)
        exact = [mujoco.mj_geomDistance(m, c.data, a, b, 0.2, fromto) + pairs.allowance_of(k)
                 for k, (a, b) in enumerate(pairs)]
        assert c.min_distance(pairs, 0.2) == pytest.approx(min(min(exact), 0.2), abs=1e-12)


def test_the_fingers_may_come_nearer_the_table_and_the_base(model):
    """With the allowance (a plan's check), the fingers' pairs with the table and the base
    column, and only those, count their distance plus FIXED_GEOMETRY_ALLOWANCE_M, in the
    proximities and in the minimum; the collision cost's pairs carry none."""
    assert model.collision_pairs(None).allowance is None
    pairs = model.with_allowance(model.collision_pairs(None))
    names = [(model.geom_name(a), model.geom_name(b)) for a, b in pairs]
    allowed = {n for n, a in zip(names, pairs.allowance, strict=True) if a > 0}
    assert np.all(pairs.allowance[pairs.allowance > 0] == FIXED_GEOMETRY_ALLOWANCE_M)
    fingers = {f"f{k}_{s}_geom" for k in (1, 2, 3) for s in ("knuckle", "prox", "dist")}
    assert allowed == {n for n in names if {*n} & fingers and {*n} & {"table", "base_column"}}
    assert len(allowed) == 18
    # the hand lowered until a fingertip is 1 cm above the table: inside the 3 cm margin
    # geometrically, 2.5 cm as counted
    c = Configuration(model, _belief(), HOME_Q)
    table = model.geom_id("table")
    tip = model.geom_id("f1_dist_geom")
    only = model.pairs([(tip, table)], allowance=True)
    fromto = np.zeros(6)
    lo, hi = 0.0, 0.6  # the elbow opened by lo: the tip 11 cm above the table, by hi 2.9 cm in it

    def gap_at(elbow: float) -> float:
        q = np.array(HOME_Q)
        q[1] += 1.3
        q[3] -= elbow
        c.update(q)
        return mujoco.mj_geomDistance(model.mj_model, c.data, tip, table, 1.0, fromto)

    for _ in range(30):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if gap_at(mid) > 0.01 else (lo, mid)
    gap = gap_at(lo)
    assert gap == pytest.approx(0.01, abs=1e-4)
    (p,) = c.proximities(only, 0.03)
    assert p.d == pytest.approx(gap + FIXED_GEOMETRY_ALLOWANCE_M, abs=1e-9)
    assert c.min_distance(only, 0.2) == pytest.approx(p.d, abs=1e-9)
    assert c.proximities(only, 0.02) == []
    assert model.pairs([(tip, model.object_geom("a"))], allowance=True).allowance is None
    assert model.pairs([(tip, table)]).allowance is None
