"""TAC: the tactile scalars y_i = (sum of array i's cells)^0.7, read from the robot.

phi is not computed from q: it is the latest reading (:meth:`Tactile.set_reading`). Its
Jacobian is approximated by one row per array, J_i = kappa n_i^T J_p(c_i): moving segment i
along its pad normal n_i (the pad site's local +x, toward the palm axis) at the pad centre c_i
raises its pressure, at ``gain_per_m`` (kappa, tactile units per metre of pad motion).
"""

from __future__ import annotations

import mujoco
import numpy as np

from pbi.belief.internal_model import InternalModel
from pbi.control.tasks.base import TaskVariable
from pbi.robot.description import SEGMENTS

#: tactile scalar gained per metre of pad motion into the object (the Jacobian's scale)
TACTILE_GAIN_PER_M = 20.0


class Tactile(TaskVariable):
    """phi = tactile scalars of ``segments`` (indices into SEGMENTS; all six by default)."""

    def __init__(self, segments=None, rho: float = 0.0, target=None,
                 gain_per_m: float = TACTILE_GAIN_PER_M):
        self.segments = tuple(range(len(SEGMENTS))) if segments is None else tuple(segments)
        self.dim = len(self.segments)
        super().__init__(rho, target, 0.0, None)
        self.gain_per_m = float(gain_per_m)
        self.reading = np.zeros(self.dim)
        self.name = "TAC"

    def set_reading(self, scalars: np.ndarray) -> None:
        """The robot's six tactile scalars (``TactileReading.scalars``)."""
        self.reading = np.asarray(scalars, float)[list(self.segments)].copy()

    def normals(self, model: InternalModel) -> tuple[np.ndarray, np.ndarray]:
        """(pad centres (k, 3), pad normals (k, 3)) of the selected arrays, world frame."""
        c, n = [], []
        for s in self.segments:
            site = model.data.site(f"{SEGMENTS[s]}_pad")
            c.append(site.xpos.copy())
            n.append(site.xmat.reshape(3, 3)[:, 0].copy())
        return np.array(c), np.array(n)

    def evaluate(self, model: InternalModel) -> tuple[np.ndarray, np.ndarray]:
        J = np.empty((self.dim, model.nq))
        for k, s in enumerate(self.segments):
            sid = mujoco.mj_name2id(model.model, mujoco.mjtObj.mjOBJ_SITE,
                                    f"{SEGMENTS[s]}_pad")
            n = model.data.site_xmat[sid].reshape(3, 3)[:, 0]
            J[k] = self.gain_per_m * n @ model.site_jacobian(f"{SEGMENTS[s]}_pad")
        return self.reading.copy(), J
