"""LIM: the joint-limit cost, phi = sum_j theta(eps - d_j) (eps - d_j)^2, eps = 0.1 rad.

d_j = min(q_j - lower_j, upper_j - q_j) is joint j's distance to its nearer limit (negative
beyond it). J_j = -2 (eps - d_j) dd_j/dq_j with dd_j/dq_j = +1 near the lower, -1 near the upper
limit. Conditioned to 0 with a high precision it keeps every joint eps inside its range.
As for COL (:mod:`pbi.control.tasks.collision`), ``form="norm"`` (the default) is sqrt(phi),
whose task cost rho sum_j (eps - d_j)^2 is quadratic in the violations; ``form="sum"`` is phi.
A joint-space task: ``compute_many`` gives phi and J at many q at once.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import ArrayLike

from pbi.control.tasks.base import JointSpaceTask

LIMIT_MARGIN_RAD = 0.1


class JointLimitCost(JointSpaceTask):
    dim = 1

    def __init__(self, limits: np.ndarray, margin_rad: float = LIMIT_MARGIN_RAD,
                 rho: float = 0.0, indices: ArrayLike | None = None, form: str = "norm") -> None:
        if form not in ("norm", "sum"):
            raise ValueError(f"form: expected 'norm' or 'sum', got {form!r}")
        super().__init__(rho, 0.0, 0.0, 0.0)
        self.form = form
        self.limits = np.asarray(limits, float)
        self.margin_rad = float(margin_rad)
        n = len(self.limits)
        self.mask = np.ones(n, bool) if indices is None else np.isin(np.arange(n), indices)
        self.name = "LIM"

    def distances(self, q: np.ndarray) -> np.ndarray:
        """(14,) distance of each joint to its nearer limit, rad."""
        return np.minimum(q - self.limits[:, 0], self.limits[:, 1] - q)

    def compute_many(self, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(phi (S, 1), J (S, 1, 14)) at joint vectors Q (S, 14), stacked."""
        lo, hi = Q - self.limits[:, 0], self.limits[:, 1] - Q
        viol = np.where(self.mask, np.maximum(self.margin_rad - np.minimum(lo, hi), 0.0), 0.0)
        J = -2.0 * viol * np.where(lo <= hi, 1.0, -1.0)
        phi = np.einsum("sj,sj->s", viol, viol)
        if self.form == "norm":
            root = np.sqrt(phi)
            inside = phi > 0.0
            J[inside] /= 2.0 * root[inside, None]
            J[~inside] = 0.0
            phi = root
        return phi[:, None], J[:, None, :]

    def compute_at(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        J = np.empty((1, len(self.limits)))
        phi = _limit_cost(np.asarray(q, float), self.limits, self.mask, self.margin_rad,
                          self.form == "norm", J[0])
        return np.array([phi]), J


@njit(cache=True)
def _limit_cost(q: np.ndarray, limits: np.ndarray, mask: np.ndarray, margin: float,
                norm: bool, J: np.ndarray) -> float:
    """phi at q (14,), its gradient into J (14,): :meth:`JointLimitCost.compute_at` as one
    compiled loop (the controller evaluates LIM every step)."""
    phi = 0.0
    for j in range(q.shape[0]):
        lo, hi = q[j] - limits[j, 0], limits[j, 1] - q[j]
        viol = max(margin - min(lo, hi), 0.0) if mask[j] else 0.0
        J[j] = -2.0 * viol * (1.0 if lo <= hi else -1.0)
        phi += viol * viol
    if not norm:
        return phi
    if phi == 0.0:
        J[:] = 0.0
        return 0.0
    root = np.sqrt(phi)
    for j in range(q.shape[0]):
        J[j] /= 2.0 * root
    return root
