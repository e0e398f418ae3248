"""Eq. 8: against the direct solution of its quadratic objective, the pseudo-inverse limit,
singular configurations, and the pseudo-dynamics' matrices."""

from __future__ import annotations

import numpy as np
import pytest

from pbi.belief.internal_model import InternalModel
from pbi.control import tasks as T
from pbi.control.eq8 import (
    BackwardMessage,
    ControlParameters,
    PhaseSpace,
    eq8_step,
    task_message,
)
from pbi.robot.description import DOF, HOME_Q, RobotParameters

n = DOF


@pytest.fixture(scope="module")
def model() -> InternalModel:
    return InternalModel([])


def test_phase_space_matrices():
    ph = PhaseSpace(ControlParameters(tau_s=0.02, h_rate=5.0, q_pos=1e-8, q_vel=1e-6))
    tau = 0.02
    assert np.allclose(ph.A[:n, n:], tau * np.eye(n)) and np.allclose(ph.A[n:, :n], 0)
    assert np.allclose(ph.B[:n], tau**2 * np.eye(n)) and np.allclose(ph.B[n:], tau * np.eye(n))
    # S = Q + B H^-1 B^T, H = h_rate tau I
    S = ph.Q + ph.B @ np.linalg.inv(5.0 * tau * np.eye(n)) @ ph.B.T
    assert np.allclose(ph.S, S, rtol=0, atol=1e-15)
    assert np.allclose(ph.S_inv @ ph.S, np.eye(2 * n), atol=1e-8)
    assert np.allclose(ph.A_inv @ ph.A, np.eye(2 * n))
    x = np.arange(2 * n, dtype=float)
    assert np.allclose(ph.predict(x), ph.A @ x)


def direct_solution(ph, tasks, model, x_prev, backward=None):
    """Minimise the quadratic objective of Eq. 8 by least squares on whitened residuals."""
    q0 = x_prev[:n]
    model.set_q(q0)
    rows, rhs = [], []
    L = np.linalg.cholesky(np.linalg.inv(ph.S))  # S^-1 = L L^T: |L^T (x - s)|^2
    rows.append(L.T)
    rhs.append(L.T @ (ph.A @ x_prev))
    if backward is not None:
        Lv = np.linalg.cholesky(backward.V_inv)
        rows.append(Lv.T)
        rhs.append(Lv.T @ backward.v)
    for t in tasks:
        phi, J = t.evaluate(model)
        Z = np.zeros_like(J)
        if t.rho > 0:
            w = np.sqrt(t.rho)
            rows.append(w * np.hstack([J, Z]))
            rhs.append(w * (t.target - phi + J @ q0))
        if t.nu > 0:
            w = np.sqrt(t.nu)
            rows.append(w * np.hstack([Z, J]))
            rhs.append(w * t.velocity_target)
    x, *_ = np.linalg.lstsq(np.vstack(rows), np.concatenate(rhs), rcond=None)
    return x


def random_state(rng) -> np.ndarray:
    return np.r_[HOME_Q + rng.uniform(-0.4, 0.4, n), rng.uniform(-0.5, 0.5, n)]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_eq8_equals_direct_solution(model, seed):
    rng = np.random.default_rng(seed)
    ph = PhaseSpace()
    x_prev = random_state(rng)
    tasks = [
        T.EndEffectorPosition(1e4, rng.uniform(0.2, 0.6, 3), nu=50.0,
                              velocity_target=rng.normal(0, 0.1, 3)),
        T.JointVector(nu=30.0, velocity_target=rng.normal(0, 0.1, n)),
        T.JointVector(T.HAND_JOINT_INDICES, 1e3, rng.uniform(-0.3, 0.3, 7)),
        T.up1(rho=1e3),
        T.FingerAlignment(rho=1e2),
        T.JointLimitCost(RobotParameters().limits() * 0.3, rho=1e4),
    ]
    # a random backward message N(v, V) in information form
    M = rng.normal(size=(2 * n, 2 * n))
    V_inv = M @ M.T + 1e3 * np.eye(2 * n)
    v = random_state(rng)
    bw = BackwardMessage(V_inv, V_inv @ v)
    for backward in (None, bw):
        x = eq8_step(ph, tasks, model, x_prev, backward)
        xd = direct_solution(ph, tasks, model, x_prev, backward)
        assert np.linalg.norm(x - xd) / np.linalg.norm(xd) < 1e-8


def test_task_message_is_the_sum_of_the_tasks(model):
    rng = np.random.default_rng(5)
    q0 = HOME_Q + rng.uniform(-0.3, 0.3, n)
    model.set_q(q0)
    eff = T.EndEffectorPosition(10.0, (0.4, 0.1, 0.3), nu=2.0, velocity_target=(0.1, 0, 0))
    phi, J = eff.evaluate(model)
    msg = task_message([eff, T.JointVector(rho=0.0)], model, q0)
    assert np.allclose(msg.R[:n, :n], 10.0 * J.T @ J)
    assert np.allclose(msg.R[n:, n:], 2.0 * J.T @ J)
    assert np.allclose(msg.R[:n, n:], 0)
    assert np.allclose(msg.r[:n], 10.0 * J.T @ (eff.target - phi + J @ q0))
    assert np.allclose(msg.r[n:], 2.0 * J.T @ eff.velocity_target)
    assert msg.cost == pytest.approx(10.0 * np.sum((eff.target - phi) ** 2))


def test_infinite_precision_is_the_pseudo_inverse_step(model):
    """One task, rho -> inf: q_t = s_q + J^+ (y* - phi - J (s_q - q0))."""
    ph = PhaseSpace()
    rng = np.random.default_rng(3)
    x_prev = random_state(rng)
    q0 = x_prev[:n]
    model.set_q(q0)
    eff = T.EndEffectorPosition(1e14, model.site_pos("hand_centre") + (0.01, -0.02, 0.005))
    phi, J = eff.evaluate(model)
    s = ph.predict(x_prev)
    expected = s[:n] + np.linalg.pinv(J) @ (eff.target - phi - J @ (s[:n] - q0))
    x = eq8_step(ph, [eff], model, x_prev)
    assert np.linalg.norm(x[:n] - expected) / np.linalg.norm(expected - s[:n]) < 1e-4
    # the linearised task is met exactly
    assert np.allclose(J @ (x[:n] - q0), eff.target - phi, atol=1e-8)


def test_zero_precision_switches_a_task_off(model):
    ph = PhaseSpace()
    x_prev = random_state(np.random.default_rng(4))
    free = eq8_step(ph, [], model, x_prev)
    assert np.allclose(free, ph.predict(x_prev))  # no task: the prior's mean
    off = eq8_step(ph, [T.EndEffectorPosition(0.0, (9.0, 9.0, 9.0))], model, x_prev)
    assert np.array_equal(off, free)


def test_stretched_arm_does_not_blow_up(model):
    """The arm stretched out horizontally (J loses rank along the arm), the target 30 cm
    further out: with finite precisions (the typical one and 300 times more) the steps stay
    bounded, since S^-1 damps the directions the Jacobian has lost."""
    ph = PhaseSpace()
    q = np.zeros(n)
    q[1] = np.pi / 2  # shoulder pitch: the arm points along world x
    model.set_q(q)
    shoulder = model.data.xpos[model.body_id("link_2")].copy()
    hand = model.site_pos("hand_centre")
    length = np.linalg.norm(hand - shoulder)
    target = hand + 0.3 * (hand - shoulder) / length
    for rho in (3e5, 1e8):
        tasks = [T.EndEffectorPosition(rho, target), T.JointVector(nu=100.0)]
        x = np.r_[q, np.zeros(n)]
        worst = 0.0
        for _ in range(200):
            x = eq8_step(ph, tasks, model, x)
            worst = max(worst, np.abs(x[n:]).max())
        assert np.all(np.isfinite(x)), rho
        assert worst < 2.0, (rho, worst)
        model.set_q(x[:n])
        stretched = np.linalg.norm(model.site_pos("hand_centre") - shoulder)
        assert stretched > 0.99 * length  # still reaching out as far as it can
