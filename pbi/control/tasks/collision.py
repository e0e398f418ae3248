"""COL: the collision cost, phi = sum_j theta(eps - d_j) (eps - d_j)^2, eps = 0.03 m.

The sum runs over the collidable shape pairs j of the internal model (robot-table,
robot-objects, the robot self-pairs that can meet, and the held object against the table and
the other objects); d_j is their shortest distance (negative when they penetrate), computed with
witness points p1, p2 and gradient dd_j/dq = n^T (J(p2) - J(p1)), n the unit vector from p1 to
p2. Only pairs closer than eps count, so

    J = sum_{j: d_j < eps} -2 (eps - d_j) dd_j/dq.

Two forms of the same quantity. ``form="sum"`` is phi itself. Conditioned to 0, its task cost
rho phi^2 is *quartic* in the violations: 5 mm inside the margin, a precision of 1e11 still pulls
less than an end-effector task of 3e5 that is 8 cm off. ``form="norm"`` (the default) is
phi_n = sqrt(phi), with J_n = J / (2 phi_n) (0 when no pair is inside the margin); its task cost
rho phi_n^2 = rho sum_j (eps - d_j)^2 is quadratic, a stiff spring at the margin, and the
Gauss-Newton step phi_n + J_n dq = 0 removes the violation in one step of the linearisation.
"""

from __future__ import annotations

import numpy as np

from pbi.belief.internal_model import InternalModel, Proximity
from pbi.control.tasks.base import TaskVariable

COLLISION_MARGIN_M = 0.03


class CollisionCost(TaskVariable):
    dim = 1

    def __init__(self, pairs: list[tuple[int, int]], margin_m: float = COLLISION_MARGIN_M,
                 rho: float = 0.0, form: str = "norm"):
        if form not in ("norm", "sum"):
            raise ValueError(f"form: expected 'norm' or 'sum', got {form!r}")
        super().__init__(rho, 0.0, 0.0, 0.0)
        self.form = form
        self.margin_m = float(margin_m)
        self.pairs = np.asarray(pairs, dtype=int).reshape(-1, 2)
        self.name = "COL"
        #: (K,) bool or None: which pairs count now (a schedule may switch pairs on and off)
        self.pair_mask: np.ndarray | None = None
        #: the pairs inside the margin at the last evaluation
        self.last_proximities: list[Proximity] = []

    def set_pairs(self, pairs: list[tuple[int, int]]) -> None:
        """The geom pairs counted (stored as a (K, 2) array, which the queries use directly)."""
        self.pairs = np.asarray(pairs, dtype=int).reshape(-1, 2)

    def evaluate(self, model: InternalModel) -> tuple[np.ndarray, np.ndarray]:
        prox = model.proximities(self.pairs, self.margin_m, active=self.pair_mask)
        self.last_proximities = prox
        J = np.zeros((1, model.nq))
        if not prox:
            return np.zeros(1), J
        viol = np.array([self.margin_m - p.d for p in prox])
        grads = np.array([p.J for p in prox])
        J[0] = -2.0 * viol @ grads
        phi = float(viol @ viol)
        if self.form == "sum":
            return np.array([phi]), J
        root = np.sqrt(phi)
        return np.array([root]), J / (2.0 * root)

    def gather(self, model: InternalModel):
        """The geoms' poses and the current pair mask (the exact distances come later, only
        where a bound says a pair may be inside the margin)."""
        return model.data.geom_xpos.copy(), model.data.geom_xmat.copy(), self.pair_mask

    def evaluate_gathered(self, model: InternalModel, gathered: list, redo) -> list:
        """The distance bounds of every configuration at once
        (:meth:`InternalModel.lower_bounds_many`); a configuration with no active pair bounded
        inside the margin has phi = 0, J = 0 (what :meth:`evaluate` gives it), the others are
        evaluated again at their configuration."""
        if not gathered:
            return []
        bounds = model.lower_bounds_many(self.pairs, np.array([g[0] for g in gathered]),
                                         np.array([g[1] for g in gathered]))
        near = bounds < self.margin_m
        masks = [g[2] for g in gathered]
        if all(m is not None for m in masks):
            near &= np.array(masks)
        elif any(m is not None for m in masks):
            near &= np.array([np.ones(len(self.pairs), bool) if m is None else m for m in masks])
        far = (np.zeros(1), np.zeros((1, model.nq)))  # shared, read-only
        out = []
        for i, any_near in enumerate(near.any(axis=1)):
            if any_near:
                redo(i)
                out.append(self.evaluate(model))
            else:
                out.append(far)
        return out

    def min_distance(self) -> float:
        """Smallest distance among the pairs inside the margin at the last evaluation."""
        return min((p.d for p in self.last_proximities), default=self.margin_m)
