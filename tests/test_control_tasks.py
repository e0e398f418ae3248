"""Every task variable's Jacobian against central finite differences of its map phi(q)."""

from __future__ import annotations

import numpy as np
import pytest

from pbi.belief.internal_model import InternalModel, ObjectShape
from pbi.control import tasks as T
from pbi.robot.description import DOF, HOME_Q, SEGMENTS, RobotParameters

H = 1e-5  # finite-difference step (rad)


@pytest.fixture(scope="module")
def model() -> InternalModel:
    im = InternalModel([ObjectShape("a", 0.03, 0.1), ObjectShape("b", 0.034, 0.1)])
    # distances exact well below the finite differences' resolution (default 1e-6 m)
    im.model.opt.ccd_tolerance = 1e-10
    im.model.opt.ccd_iterations = 200
    return im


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


def numeric_jacobian(task: T.TaskVariable, model: InternalModel, q: np.ndarray) -> np.ndarray:
    cols = []
    for k in range(len(q)):
        e = np.zeros(len(q))
        e[k] = H
        model.set_q(q + e)
        hi = task.evaluate(model)[0]
        model.set_q(q - e)
        lo = task.evaluate(model)[0]
        cols.append((hi - lo) / (2 * H))
    model.set_q(q)
    return np.stack(cols, axis=1)


def assert_jacobian(task: T.TaskVariable, model: InternalModel, q: np.ndarray) -> None:
    model.set_q(q)
    phi, J = task.evaluate(model)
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
    model.release_object()
    model.set_object_pose("a", (0.5, 0.2, 0.05))
    model.set_object_pose("b", (0.4, -0.2, 0.05))
    for q in random_configurations(4, seed=1):
        assert_jacobian(make(model), model, q)


def test_held_object_tasks(model):
    """A held object moves with the palm: its position and uprightness Jacobians."""
    for q in random_configurations(3, seed=2):
        model.release_object()
        model.set_q(q)
        model.set_object_pose("a", model.site_pos("hand_centre"), (0.9, 0.1, 0.3, 0.2))
        model.grasp_object("a")
        for task in (T.HeldObjectPosition("a", offset=(0.0, 0.0, -0.05)), T.HeldObjectAbove("a"),
                     T.up1("object:a"), T.up2("object:a")):
            assert_jacobian(task, model, q)
    model.release_object()


def test_joint_limit_cost(model):
    lim = RobotParameters().limits()
    task = T.JointLimitCost(lim, form="sum")
    q = HOME_Q.copy()
    q[0] = lim[0, 1] - 0.04  # 0.06 inside the margin at the upper limit
    q[1] = lim[1, 0] + 0.07  # 0.03 inside at the lower limit
    q[7] = 0.5  # the knuckle far from both limits
    model.set_q(q)
    phi, J = task.evaluate(model)
    assert phi[0] == pytest.approx(0.06**2 + 0.03**2)
    assert J[0, 0] == pytest.approx(2 * 0.06) and J[0, 1] == pytest.approx(-2 * 0.03)
    assert_jacobian(task, model, q)
    norm = T.JointLimitCost(lim)  # the default form: sqrt of the sum
    phi_n, J_n = norm.evaluate(model)
    assert phi_n[0] == pytest.approx(np.sqrt(0.06**2 + 0.03**2))
    assert np.allclose(J_n, J / (2 * phi_n[0]))
    assert_jacobian(norm, model, q)


def hand_near_table(model: InternalModel) -> np.ndarray:
    """A configuration with the fingertips about 1-2 cm above the table (Eq. 8 as plain IK)."""
    from pbi.control.eq8 import PhaseSpace, eq8_step

    phase = PhaseSpace()
    tasks = [T.EndEffectorPosition(3e5, (0.45, 0.05, 0.075)), T.JointVector(nu=100.0)]
    x = np.r_[HOME_Q, np.zeros(DOF)]
    for _ in range(300):
        x = eq8_step(phase, tasks, model, x)
    return x[:DOF]


def place_at_clearance(model: InternalModel, oid: str, point, direction, clearance: float):
    """Put object ``oid`` on the ray point + s direction where it is ``clearance`` from the robot
    (bisection on s)."""
    d = np.asarray(direction, float) / np.linalg.norm(direction)
    g = model.object_geom(oid)
    pairs = [p for p in model.collision_pairs() if g in p]
    lo, hi = 0.0, 0.5
    for _ in range(40):
        s = 0.5 * (lo + hi)
        model.set_object_pose(oid, np.asarray(point) + s * d)
        if model.min_distance(pairs) < clearance:
            lo = s
        else:
            hi = s
    model.set_object_pose(oid, np.asarray(point) + hi * d)


def test_collision_cost_with_pairs_inside_the_margin(model):
    """COL where the table, objects and robot links are inside the 3 cm margin."""
    model.release_object()
    configurations = random_configurations(10, seed=3)
    model.set_object_pose("a", (0.9, 0.6, 0.05))
    model.set_object_pose("b", (0.9, -0.6, 0.05))
    configurations.insert(0, hand_near_table(model))
    tested, kinds = 0, set()
    for k, q in enumerate(configurations):
        model.set_q(q)
        if k > 0:
            n = model.site_xmat("f1_dist_pad")[:, 0]
            place_at_clearance(model, "a", model.site_pos("f1_dist_pad"), -n, 0.012)
            elbow = model.data.xpos[model.body_id("link_4")]
            place_at_clearance(model, "b", elbow, np.array([0.3, 0.0, -1.0]), 0.018)
        task = T.CollisionCost(model.collision_pairs(), rho=1.0)
        task.evaluate(model)
        prox = task.last_proximities
        if not prox or min(p.d for p in prox) < 0.002:
            continue  # penetration depths are not what this test checks
        assert all(p.d < task.margin_m for p in prox)
        assert_jacobian(task, model, q)
        assert_jacobian(T.CollisionCost(model.collision_pairs(), form="sum"), model, q)
        kinds |= {"table" if "table" in p.names else "object" if any(
            n.startswith("obj_") for n in p.names) else "self" for p in prox}
        tested += 1
    assert tested >= 4
    assert {"table", "object"} <= kinds


def test_collision_cost_value(model):
    """phi = sum of (eps - d)^2 over the pairs inside the margin, 0 far from everything."""
    model.release_object()
    q = HOME_Q.copy()
    model.set_q(q)
    pad = model.site_pos("f2_dist_pad")
    n = model.site_xmat("f2_dist_pad")[:, 0]
    model.set_object_pose("a", pad + n * (0.03 + 0.01))
    model.set_object_pose("b", (0.9, 0.6, 0.05))
    task = T.CollisionCost(model.collision_pairs(), rho=1.0, form="sum")
    phi, J = task.evaluate(model)
    ds = [p.d for p in task.last_proximities]
    assert ds and phi[0] == pytest.approx(sum((0.03 - d) ** 2 for d in ds))
    phi_n, J_n = T.CollisionCost(model.collision_pairs()).evaluate(model)
    assert phi_n[0] == pytest.approx(np.sqrt(phi[0])) and np.allclose(J_n, J / (2 * phi_n[0]))
    model.set_object_pose("a", (0.9, -0.6, 0.05))
    far = T.CollisionCost([(model.object_geom("a"), model.geom_id("f2_dist_geom"))], rho=1.0)
    phi, J = far.evaluate(model)
    assert phi[0] == 0.0 and not J.any()


def test_tactile_jacobian_rows_are_pad_normals(model):
    """TAC's row i is kappa n_i^T J(pad_i): the derivative of n_i . pad_i(q), normal frozen."""
    task = T.Tactile(rho=1.0, gain_per_m=20.0)
    task.set_reading(np.arange(6.0))
    for q in random_configurations(2, seed=4):
        model.set_q(q)
        phi, J = task.evaluate(model)
        assert np.array_equal(phi, np.arange(6.0))
        centres, normals = task.normals(model)
        for i, seg in enumerate(SEGMENTS):
            frozen = normals[i].copy()
            site = f"{seg}_pad"

            class Along(T.TaskVariable):
                dim = 1

                def evaluate(self, m, frozen=frozen, site=site):
                    return (np.array([20.0 * frozen @ m.site_pos(site)]),
                            (20.0 * frozen @ m.site_jacobian(site))[None, :])

            Jn = numeric_jacobian(Along(), model, q)
            assert np.linalg.norm(J[i] - Jn[0]) / np.linalg.norm(Jn) < 1e-4
