"""The task-variable protocol shared by the controller (Eq. 8) and AICO.

A task variable i is a differentiable map y_i = phi_i(q) of the robot's joints q (n = 14) with
Jacobian J_i = d phi_i / dq (shape (d_i, n)). It carries a target y*_i with precision rho_i
(conditioning the state) and a target velocity ydot*_i with precision nu_i (conditioning the
velocity). Linearised at q0, it contributes to one time slice the quadratic cost

    rho_i |y*_i - phi_i(q0) - J_i (q - q0)|^2 + nu_i |ydot*_i - J_i qdot|^2,

that is, in phase space x = (q, qdot), the task message (see :mod:`pbi.control.eq8`)

    r_i = [rho_i J_i^T (y*_i - phi_i(q0) + J_i q0) ;  nu_i J_i^T ydot*_i],
    R_i = blockdiag(rho_i J_i^T J_i, nu_i J_i^T J_i).

A precision of 0 switches that part off; targets and precisions may change every time step.

A task is a pure function of a :class:`~pbi.belief.configuration.Configuration`:
``compute(configuration) -> (phi, J)`` reads the configuration (q, its kinematics, Jacobians,
distances, tactile reading) and keeps nothing between calls, so one task evaluates the same on
any configuration (a trajectory slice, the measured state). A :class:`JointSpaceTask` depends
on q alone; its :meth:`JointSpaceTask.compute_many` gives phi and J at many q at once.
"""

from __future__ import annotations

import abc

import numpy as np
from numpy.typing import ArrayLike

from pbi.belief.configuration import Configuration


class TaskVariable(abc.ABC):
    """Base class: ``dim``, a target and a precision for state and velocity, and phi/J."""

    name: str = "task"
    dim: int = 1

    def __init__(self, rho: float = 0.0, target: ArrayLike | None = None, nu: float = 0.0,
                 velocity_target: ArrayLike | None = None) -> None:
        self.rho = float(rho)
        self.nu = float(nu)
        self.target = np.zeros(self.dim) if target is None else _vector(target, self.dim)
        self.velocity_target = (np.zeros(self.dim) if velocity_target is None
                                else _vector(velocity_target, self.dim))

    @property
    def active(self) -> bool:
        return self.rho > 0.0 or self.nu > 0.0

    def set_target(self, target: ArrayLike, rho: float | None = None) -> None:
        self.target = _vector(target, self.dim)
        if rho is not None:
            self.rho = float(rho)

    def set_velocity_target(self, velocity_target: ArrayLike, nu: float | None = None) -> None:
        self.velocity_target = _vector(velocity_target, self.dim)
        if nu is not None:
            self.nu = float(nu)

    @abc.abstractmethod
    def compute(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        """(phi (dim,), J (dim, 14)) at the configuration."""

    def error(self, configuration: Configuration) -> np.ndarray:
        """y* - phi(q) at the configuration."""
        return self.target - self.compute(configuration)[0]

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.name}, rho={self.rho:g}, nu={self.nu:g})"


class JointSpaceTask(TaskVariable):
    """A task variable of the joint angles alone: phi(q), J(q)."""

    def compute(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        return self.compute_at(configuration.q)

    @abc.abstractmethod
    def compute_at(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(phi (dim,), J (dim, 14)) at joint angles q (14,)."""

    def compute_many(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(phi (S, dim), J (S, dim, 14)) at S joint vectors Q (S, 14); by default
        :meth:`compute_at` row by row."""
        values = [self.compute_at(q) for q in Q]
        return np.array([v[0] for v in values]), np.array([v[1] for v in values])


def _vector(value: ArrayLike, dim: int) -> np.ndarray:
    v = np.atleast_1d(np.asarray(value, dtype=float)).ravel()
    if v.shape == (1,) and dim > 1:
        v = np.full(dim, v[0])
    if v.shape != (dim,):
        raise ValueError(f"expected {dim} values, got {v.shape[0]}")
    return v
