"""One step of the multi-task controller: the paper's Eq. (8), in phase space.

State x = (q, qdot) in R^{2n}, n = 14. Pseudo-dynamics of a unit-mass double integrator
(M = I, F = 0, a = 0), control u an acceleration held for one period tau:

    x_t = A x_{t-1} + B u_t + noise,   A = [[I, tau I], [0, I]],   B = [[tau^2 I], [tau I]],

noise covariance Q = blockdiag(q_pos I, q_vel I) and control cost u^T H u per step with
H = h_rate tau I (a cost *rate*: sum_t u^T H u approximates h_rate * integral |qddot|^2 dt, so
the costs do not depend on tau). Integrating u out gives the transition prior
x_t ~ N(s, S) with

    s = a + A x_{t-1},   S = Q + B H^{-1} B^T.

Each task variable i linearised at q_{t-1} adds the task message (see
:mod:`pbi.control.tasks.base`)

    r = sum_i [rho_i J_i^T (y*_i - phi_i(q_{t-1}) + J_i q_{t-1}) ;  nu_i J_i^T ydot*_i]
    R = sum_i blockdiag(rho_i J_i^T J_i,  nu_i J_i^T J_i),

and an optional backward message N(v, V) of an optimised trajectory (AICO) another Gaussian
factor. The step is the mode of the product:

    x_t* = (S^{-1} + V^{-1} + R)^{-1} (S^{-1} s + V^{-1} v + r).              (Eq. 8)

Equivalently x_t* minimises (x - s)^T S^{-1} (x - s) + (x - v)^T V^{-1} (x - v)
+ sum_i rho_i |y*_i - phi_i - J_i (q - q_{t-1})|^2 + nu_i |ydot*_i - J_i qdot|^2. S^{-1} is
positive definite, so the system matrix is too whatever the tasks' Jacobians: near a
singularity the step is damped (singularity-robust IK), never unbounded. With one task and
rho -> infinity the q part of the step tends to the pseudo-inverse step
q_t = s_q + J^+ (y* - phi - J (s_q - q_{t-1})), since S's position block is a multiple of I.

Backward messages are carried in information form (V^{-1}, V^{-1} v), so no inverse is formed.
S^{-1} and S^{-1} A are computed once (Cholesky of S); each step factors the 2n x 2n system
matrix and solves by a compiled Cholesky loop (:func:`pbi.control.cholesky.compiled_solve`).

The tasks are evaluated on a :class:`~pbi.belief.configuration.Configuration` that the step
moves to the linearisation point: the controller's own scratch, which the tasks only read.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import chain

import numpy as np
from numba import njit

from pbi.belief.configuration import Configuration
from pbi.control.cholesky import cholesky_inverse, compiled_solve
from pbi.control.tasks.base import TaskVariable
from pbi.robot.description import DOF

N_DOF = DOF


@dataclass(frozen=True)
class ControlParameters:
    """Pseudo-dynamics and costs of Eq. 8 (defaults: pbi's tuning, see docs/control.md).

    ``tau_s`` the control period; ``h_rate`` the control-cost rate (H = h_rate tau I per step);
    ``q_pos``, ``q_vel`` the per-step transition noise variances of joint angles (rad^2) and
    velocities ((rad/s)^2).
    """

    tau_s: float = 0.01
    h_rate: float = 10.0
    q_pos: float = 1e-9
    q_vel: float = 1e-7
    n: int = N_DOF

    def __post_init__(self) -> None:
        for name in ("tau_s", "h_rate", "q_pos", "q_vel"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name}: expected a positive number, got {getattr(self, name)}")


@dataclass(frozen=True)
class BackwardMessage:
    """A backward message N(v, V) in information form: ``V_inv`` (2n, 2n), ``V_inv_v`` (2n,)."""

    V_inv: np.ndarray
    V_inv_v: np.ndarray

    @property
    def v(self) -> np.ndarray:
        """The message's mean v (2n,) (solves V^{-1} v = V^{-1} v; for plots and tests)."""
        return np.linalg.solve(self.V_inv, self.V_inv_v)


class PhaseSpace:
    """The constant matrices of the pseudo-dynamics: A, B, H, Q, S, S^{-1}, S^{-1} A."""
    def __init__(self, params: ControlParameters | None = None) -> None:
        p = params or ControlParameters()
        self.params = p
        n, tau = p.n, p.tau_s
        I = np.eye(n)
        Z = np.zeros((n, n))
        self.n = n
        self.A = np.block([[I, tau * I], [Z, I]])
        self.B = np.vstack([tau * tau * I, tau * I])
        self.H = p.h_rate * tau * I
        self.Q = np.diag(np.r_[np.full(n, p.q_pos), np.full(n, p.q_vel)])
        self.S = self.Q + self.B @ self.B.T / (p.h_rate * tau)
        self.S_inv = cholesky_inverse(self.S)
        self.S_inv_A = self.S_inv @ self.A
        self.A_inv = np.block([[I, -tau * I], [Z, I]])

    def predict(self, x_prev: np.ndarray) -> np.ndarray:
        """s = a + A x_{t-1} (a = 0)."""
        n = self.n
        s = x_prev.copy()
        s[:n] += self.params.tau_s * x_prev[n:]
        return s


@dataclass(frozen=True)
class TaskMessage:
    """The linearised tasks of one time slice: r (2n,), R (2n, 2n), and the task cost at q0."""
    r: np.ndarray
    R: np.ndarray
    cost: float


def task_message(tasks: list[TaskVariable], configuration: Configuration,
                 n: int = N_DOF) -> TaskMessage:
    """(r, R) of every active task linearised at the configuration's q0.

    The rows of all tasks are stacked, weighted by the square roots of their precisions, and
    R and r come from one compiled pass over them (:func:`_weighted_normal_equations`).
    ``cost`` is sum_i rho_i |y*_i - phi_i(q0)|^2 (the state part; velocity terms depend on
    qdot and are not included).
    """
    q0 = configuration.q
    pos_J, pos_e, pos_w, vel_J, vel_y, vel_w = [], [], [], [], [], []
    for t in tasks:
        if not t.active:
            continue
        phi, J = t.compute(configuration)
        if t.rho > 0.0:
            pos_J.append(J)
            pos_e.append(t.target - phi)
            pos_w.append((math.sqrt(t.rho),) * len(phi))
        if t.nu > 0.0:
            vel_J.append(J)
            vel_y.append(t.velocity_target)
            vel_w.append((math.sqrt(t.nu),) * len(phi))
    r = np.zeros(2 * n)
    R = np.zeros((2 * n, 2 * n))
    cost = 0.0
    if pos_J:  # the rows of all tasks stacked, weighted by the square roots of their rho
        cost = _weighted_normal_equations(
            np.concatenate(pos_J), np.concatenate(pos_e),
            np.fromiter(chain.from_iterable(pos_w), float), q0, R, r, 0)
    if vel_J:
        _weighted_normal_equations(
            np.concatenate(vel_J), np.concatenate(vel_y),
            np.fromiter(chain.from_iterable(vel_w), float), np.zeros(n), R, r, n)
    return TaskMessage(r, R, cost)


@njit(cache=True)
def _weighted_normal_equations(J: np.ndarray, e: np.ndarray, w: np.ndarray, q0: np.ndarray,
                               R: np.ndarray, r: np.ndarray, at: int) -> float:
    """With the rows J (m, n) weighted by w (m,): R[at:at+n, at:at+n] = (WJ)^T WJ and
    r[at:at+n] = (WJ)^T W (e + J q0); returns |W e|^2. A compiled loop: the controller
    assembles a dozen rows every step, where numpy's dispatch costs more than the arithmetic."""
    m, n = J.shape
    Jw = np.empty((m, n))
    y = np.empty(m)
    cost = 0.0
    for i in range(m):
        s = 0.0
        for j in range(n):
            Jw[i, j] = w[i] * J[i, j]
            s += Jw[i, j] * q0[j]
        we = w[i] * e[i]
        cost += we * we
        y[i] = we + s
    for a in range(n):
        s = 0.0
        for i in range(m):
            s += Jw[i, a] * y[i]
        r[at + a] = s
        for b in range(a + 1):
            s = 0.0
            for i in range(m):
                s += Jw[i, a] * Jw[i, b]
            R[at + a, at + b] = s
            R[at + b, at + a] = s
    return cost


def eq8_solve(phase: PhaseSpace, x_prev: np.ndarray, msg: TaskMessage,
              backward: BackwardMessage | None = None) -> np.ndarray:
    """x_t* = (S^{-1} + V^{-1} + R)^{-1} (S^{-1} s + V^{-1} v + r) for given task message."""
    M = phase.S_inv + msg.R
    b = phase.S_inv_A @ x_prev + msg.r
    if backward is not None:
        M = M + backward.V_inv
        b = b + backward.V_inv_v
    return compiled_solve(M, b)


def eq8_step(phase: PhaseSpace, tasks: list[TaskVariable], configuration: Configuration,
             x_prev: np.ndarray, backward: BackwardMessage | None = None,
             linearise_at: str = "previous", tactile_scalars: np.ndarray | None = None
             ) -> np.ndarray:
    """One controller step from x_{t-1} (2n,): linearise the tasks, solve Eq. 8.

    ``linearise_at="previous"`` linearises at q_{t-1} (as written above);
    ``"prediction"`` at the prior's mean s_q = q_{t-1} + tau qdot_{t-1}, where the step is
    heading: a collision pair that this step would bring inside the margin is then already
    counted (at speed v the hand moves v tau per step, 7 mm at 0.7 m/s). Moves
    ``configuration`` to the linearisation point (with ``tactile_scalars``, the latest tactile
    reading, for TAC) before evaluating the tasks there.
    """
    n = phase.n
    if linearise_at == "previous":
        q0 = x_prev[:n]
    elif linearise_at == "prediction":
        q0 = x_prev[:n] + phase.params.tau_s * x_prev[n:]
    else:
        raise ValueError(f"linearise_at: expected 'previous' or 'prediction', got {linearise_at!r}")
    configuration.update(q0, tactile_scalars)
    msg = task_message(tasks, configuration, n)
    return eq8_solve(phase, x_prev, msg, backward)
