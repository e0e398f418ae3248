"""Every task variable's Jacobian against central finite differences of its map phi(q)."""

from __future__ import annotations

import numpy as np
import pytest

from pbi.belief import Belief, CollisionPairs, Configuration, KinematicModel, ObjectShape
from pbi.control import tasks as T
from pbi.control.eq8 import PhaseSpace, eq8_step
from pbi.errors import InputError
from pbi.robot.description import DOF, HOME_Q, SEGMENTS, RobotParameters

H = 1e-5  # finite-difference step (rad)
SHAPES = [ObjectShape("a", 0.03, 0.1), ObjectShape("b", 0.034, 0.1)]


@pytest.fixture(scope="module")
def kinematic_model() -> KinematicModel:
    # distances exact well below the finite differences' resolution (default 1e-6 m)
    return KinematicModel(SHAPES, ccd_tolerance=1e-10, ccd_iterations=200)


@pytest.fixture
def model(kinematic_model) -> Configuration:
    """A configuration of a belief of its own (each test places the objects)."""
    return Configuration(kinematic_model, Belief(SHAPES))


def place(c: Configuration, oid: str, pos, quat=(1.0, 0.0, 0.0, 0.0)) -> None:
    """Set an object's believed pose and move the configuration's objects there."""
    c.belief.set_object_pose(oid, pos, quat)
    c.update(c.q)


def pairs_of(c: Configuration) -> CollisionPairs:
    return c.model.collision_pairs(c.belief.held_object)


def random_configurations(count: int, seed: int) -> list[np.ndarray]:
    """Arm anywhere in 70 % of its range, hand near its home posture (no self-penetration)."""
    rng = np.random.default_rng(seed)
    lim = RobotParameters().limits()
    out = []
    for _ in range(count):
        q = HOME_Q.copy()
        q[:7] = rng.uniform(0.7 * lim[:7, 0], 0.7 * lim[:7, 1])
        q[7] = rng.uniform(0.2, 1.2)
        q[8:] += rng.uniform(-0.3, 0.3, 6)
        out.append(q)
    return out


def numeric_jacobian(task: T.TaskVariable, model: Configuration, q: np.ndarray) -> np.ndarray:
    cols = []
    for k in range(len(q)):
        e = np.zeros(len(q))
        e[k] = H
        model.update(q + e)
        hi = task.compute(model)[0]
        model.update(q - e)
        lo = task.compute(model)[0]
        cols.append((hi - lo) / (2 * H))
    model.update(q)
    return np.stack(cols, axis=1)


def assert_jacobian(task: T.TaskVariable, model: Configuration, q: np.ndarray) -> None:
    model.update(q)
    phi, J = task.compute(model)
    assert J.shape == (task.dim, DOF) and phi.shape == (task.dim,)
    Jn = numeric_jacobian(task, model, q)
    scale = np.linalg.norm(Jn)
    assert scale > 1e-8, f"{task.name}: degenerate test configuration"
    rel = np.linalg.norm(J - Jn) / scale
    assert rel < 1e-4, f"{task.name}: relative error {rel:.2e}"


GEOMETRIC_TASKS = [
    lambda im: T.EndEffectorPosition(),
    lambda im: T.FingertipPosition("f1"),
    lambda im: T.FingertipPosition("f2"),
    lambda im: T.PointPosition("palm_face"),
    lambda im: T.ObjectRelativePosition("hand_centre", "a"),
    lambda im: T.ObjectRelativePosition("f3_tip", "b", in_object_frame=False),
    lambda im: T.AxisDistance("f1_tip", "a"),
    lambda im: T.up1(),
    lambda im: T.up2(),
    lambda im: T.AxisAlignment("f2_dist_pad", "x", (0.3, -0.5, 0.8)),
    lambda im: T.FingerAlignment(),
    lambda im: T.JointVector(),
    lambda im: T.JointVector(T.HAND_JOINT_INDICES),
]


@pytest.mark.parametrize("make", GEOMETRIC_TASKS)
def test_geometric_jacobians(model, make):
    place(model, "a", (0.5, 0.2, 0.05))
    place(model, "b", (0.4, -0.2, 0.05))
    for q in random_configurations(4, seed=1):
        assert_jacobian(make(model), model, q)


def test_held_object_tasks(model):
    """A held object moves with the palm: its position and uprightness Jacobians."""
    for q in random_configurations(3, seed=2):
        model.update(q)
        place(model, "a", model.site_position("hand_centre"), (0.9, 0.1, 0.3, 0.2))
        model.belief.hold(model.grasp("a"))
        for task in (T.HeldObjectPosition("a", offset=(0.0, 0.0, -0.05)), T.HeldObjectAbove("a"),
                     T.up1("object:a"), T.up2("object:a")):
            assert_jacobian(task, model, q)
        model.belief.release(*model.held_object_placement())


def test_joint_limit_cost(model):
    lim = RobotParameters().limits()
    task = T.JointLimitCost(lim, form="sum")
    q = HOME_Q.copy()
    q[0] = lim[0, 1] - 0.04  # 0.06 inside the margin at the upper limit
    q[1] = lim[1, 0] + 0.07  # 0.03 inside at the lower limit
    q[7] = 0.5  # the knuckle far from both limits
    model.update(q)
    phi, J = task.compute(model)
    assert phi[0] == pytest.approx(0.06**2 + 0.03**2)
    assert J[0, 0] == pytest.approx(2 * 0.06) and J[0, 1] == pytest.approx(-2 * 0.03)
    assert_jacobian(task, model, q)
    norm = T.JointLimitCost(lim)  # the default form: sqrt of the sum
    phi_n, J_n = norm.compute(model)
    assert phi_n[0] == pytest.approx(np.sqrt(0.06**2 + 0.03**2))
    assert np.allclose(J_n, J / (2 * phi_n[0]))
    assert_jacobian(norm, model, q)


@pytest.mark.parametrize("make", [
    lambda: T.JointLimitCost(RobotParameters().limits(), indices=(0, 1, 5)),
    lambda: T.JointLimitCost(RobotParameters().limits(), form="sum"),
    lambda: T.JointVector(T.HAND_JOINT_INDICES),
    lambda: T.DistalPitch(),
])
def test_joint_space_tasks_stacked_equal_one_by_one(make):
    """compute_many over many q gives what compute_at gives at each (some q inside the
    margins, some not)."""
    task = make()
    Q = np.array(random_configurations(6, seed=9))
    Q[0, 0] = RobotParameters().limits()[0, 1] - 0.02
    phi, J = task.compute_many(Q)
    assert phi.shape == (6, task.dim) and J.shape == (6, task.dim, DOF)
    for i, q in enumerate(Q):
        phi_i, J_i = task.compute_at(q)
        np.testing.assert_allclose(phi[i], phi_i, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(J[i], J_i, rtol=1e-13, atol=1e-15)


def test_axis_alignment_stacked_equals_one_by_one(model):
    task = T.AxisAlignment("f2_dist_pad", "x", (0.3, -0.5, 0.8))
    axes, jacobians, single = [], [], []
    for q in random_configurations(4, seed=10):
        model.update(q)
        axes.append(task.axis_of(model))
        jacobians.append(model.frame_rotation_jacobian(task.frame))
        single.append(task.compute(model))
    phi, J = task.compute_many(np.array(axes), np.array(jacobians))
    for i, (phi_i, J_i) in enumerate(single):
        np.testing.assert_allclose(phi[i], phi_i, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(J[i], J_i, rtol=1e-13, atol=1e-15)


def hand_near_table(model: Configuration) -> np.ndarray:
    """A configuration with the fingertips about 1-2 cm above the table (Eq. 8 as plain IK)."""
    phase = PhaseSpace()
    tasks = [T.EndEffectorPosition(3e5, (0.45, 0.05, 0.075)), T.JointVector(nu=100.0)]
    x = np.r_[HOME_Q, np.zeros(DOF)]
    for _ in range(300):
        x = eq8_step(phase, tasks, model, x)
    return x[:DOF]


def place_at_clearance(model: Configuration, oid: str, point, direction, clearance: float):
    """Put object ``oid`` on the ray point + s direction where it is ``clearance`` from the robot
    (bisection on s)."""
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    g = model.model.object_geom(oid)
    pairs = model.model.pairs([p for p in pairs_of(model) if g in p])
    lo, hi = 0.0, 0.5
    for _ in range(40):
        s = 0.5 * (lo + hi)
        place(model, oid, np.asarray(point) + s * d)
        if model.min_distance(pairs) < clearance:
            lo = s
        else:
            hi = s
    place(model, oid, np.asarray(point) + hi * d)


def test_collision_cost_with_pairs_inside_the_margin(model):
    """COL where the table, objects and robot links are inside the 3 cm margin."""
    configurations = random_configurations(10, seed=3)
    place(model, "a", (0.9, 0.6, 0.05))
    place(model, "b", (0.9, -0.6, 0.05))
    configurations.insert(0, hand_near_table(model))
    tested, kinds = 0, set()
    for k, q in enumerate(configurations):
        model.update(q)
        if k > 0:
            n = model.site_rotation("f1_dist_pad")[:, 0]
            place_at_clearance(model, "a", model.site_position("f1_dist_pad"), -n, 0.012)
            elbow = model.body_position(model.model.body_id("link_4"))
            place_at_clearance(model, "b", elbow, np.array([0.3, 0.0, -1.0]), 0.018)
        task = T.CollisionCost(pairs_of(model), rho=1.0)
        task.compute(model)
        prox = task.proximities(model)
        if not prox or min(p.d for p in prox) < 0.002:
            continue  # penetration depths are not what this test checks
        assert all(p.d < task.margin_m for p in prox)
        assert_jacobian(task, model, q)
        assert_jacobian(T.CollisionCost(pairs_of(model), form="sum"), model, q)
        kinds |= {"table" if "table" in p.names else "object" if any(
            n.startswith("obj_") for n in p.names) else "self" for p in prox}
        tested += 1
    assert tested >= 4
    assert {"table", "object"} <= kinds


def test_collision_cost_value(model):
    """phi = sum of (eps - d)^2 over the pairs inside the margin, 0 far from everything."""
    q = HOME_Q.copy()
    model.update(q)
    pad = model.site_position("f2_dist_pad")
    n = model.site_rotation("f2_dist_pad")[:, 0]
    place(model, "a", pad + n * (0.03 + 0.01))
    place(model, "b", (0.9, 0.6, 0.05))
    task = T.CollisionCost(pairs_of(model), rho=1.0, form="sum")
    phi, J = task.compute(model)
    ds = [p.d for p in task.proximities(model)]
    assert ds and phi[0] == pytest.approx(sum((0.03 - d) ** 2 for d in ds))
    assert task.clearance(model) == min(ds)
    phi_n, J_n = T.CollisionCost(pairs_of(model)).compute(model)
    assert phi_n[0] == pytest.approx(np.sqrt(phi[0])) and np.allclose(J_n, J / (2 * phi_n[0]))
    # a mask that leaves out the pairs inside the margin: nothing counts
    inside = {p.geoms for p in task.proximities(model)}
    mask = np.array([pair not in inside for pair in task.pairs])
    masked = task.with_pair_mask(mask)
    assert masked.compute(model)[0][0] == 0.0 and task.compute(model)[0][0] == phi[0]
    place(model, "a", (0.9, -0.6, 0.05))
    km = model.model
    far = T.CollisionCost(km.pairs([(km.object_geom("a"), km.geom_id("f2_dist_geom"))]),
                          rho=1.0)
    phi, J = far.compute(model)
    assert phi[0] == 0.0 and not J.any()
    assert far.clearance(model) == far.margin_m


def test_tactile_jacobian_rows_are_pad_normals(model):
    """TAC's row i is kappa n_i^T J(pad_i): the derivative of n_i . pad_i(q), normal frozen."""
    task = T.Tactile(rho=1.0, gain_per_m=20.0)
    with pytest.raises(InputError, match="tactile reading"):
        task.compute(model)
    for q in random_configurations(2, seed=4):
        model.update(q, tactile_scalars=np.arange(6.0))
        phi, J = task.compute(model)
        assert np.array_equal(phi, np.arange(6.0))
        np.testing.assert_array_equal(T.Tactile([1, 5]).compute(model)[0], [1.0, 5.0])
        centres, normals = task.pads(model)
        for i, seg in enumerate(SEGMENTS):
            frozen = normals[i].copy()
            site = f"{seg}_pad"

            class Along(T.TaskVariable):
                dim = 1

                def compute(self, c, frozen=frozen, site=site):
                    return (np.array([20.0 * frozen @ c.site_position(site)]),
                            (20.0 * frozen @ c.site_jacobian(site))[None, :])

            Jn = numeric_jacobian(Along(), model, q)
            assert np.linalg.norm(J[i] - Jn[0]) / np.linalg.norm(Jn) < 1e-4
