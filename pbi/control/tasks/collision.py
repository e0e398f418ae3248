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

``pair_mask`` (K,) bool, if given, says which of the pairs count (a schedule that switches
pairs on and off has one task per mask, :meth:`CollisionCost.with_pair_mask`). The task keeps
nothing: the proximities it used are the configuration's (``Configuration.proximities``, which
returns the same list to the same query until the configuration moves).
"""

from __future__ import annotations

import copy

import numpy as np

from pbi.belief.configuration import Configuration
from pbi.belief.distances import CollisionPairs, Proximity
from pbi.control.tasks.base import TaskVariable
from pbi.robot.description import DOF

COLLISION_MARGIN_M = 0.03


class CollisionCost(TaskVariable):
    """COL over ``pairs`` (``KinematicModel.collision_pairs`` or ``.pairs``)."""

    dim = 1

    def __init__(self, pairs: CollisionPairs, margin_m: float = COLLISION_MARGIN_M,
                 rho: float = 0.0, form: str = "norm", pair_mask: np.ndarray | None = None) -> None:
        if form not in ("norm", "sum"):
            raise ValueError(f"form: expected 'norm' or 'sum', got {form!r}")
        if not isinstance(pairs, CollisionPairs):
            raise TypeError("pairs: expected CollisionPairs (KinematicModel.collision_pairs "
                            f"or KinematicModel.pairs), got {type(pairs).__name__}")
        if pair_mask is not None and np.shape(pair_mask) != (len(pairs),):
            raise ValueError(f"pair_mask: expected {len(pairs)} values, got "
                             f"{np.shape(pair_mask)}")
        super().__init__(rho, 0.0, 0.0, 0.0)
        self.form = form
        self.margin_m = float(margin_m)
        self.pairs = pairs
        self.pair_mask = pair_mask
        self.name = "COL"

    def with_pair_mask(self, pair_mask: np.ndarray | None) -> CollisionCost:
        """The same task counting only the pairs ``pair_mask`` (K,) says."""
        task = copy.copy(self)
        task.pair_mask = pair_mask
        return task

    def proximities(self, configuration: Configuration) -> list[Proximity]:
        """The counted pairs inside the margin at the configuration."""
        return configuration.proximities(self.pairs, self.margin_m, active=self.pair_mask)

    def compute(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        prox = self.proximities(configuration)
        J = np.zeros((1, DOF))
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

    def clearance(self, configuration: Configuration, pairs: CollisionPairs | None = None
                  ) -> float:
        """Smallest distance among the counted pairs inside the margin (the margin when none
        is); ``pairs``: the task's pairs as another query counts them (with allowances,
        :meth:`~pbi.belief.kinematic_model.KinematicModel.with_allowance`)."""
        if pairs is None:
            prox = self.proximities(configuration)
        else:
            prox = configuration.proximities(pairs, self.margin_m, with_jacobians=False,
                                             active=self.pair_mask)
        return min((p.d for p in prox), default=self.margin_m)
