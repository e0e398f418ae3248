"""TAC: the tactile scalars y_i = (sum of array i's cells)^0.7, read from the robot.

phi is not computed from q: it is the reading measured at the configuration
(``Configuration.tactile_scalars``, which the controller sets from the robot's latest
``TactileReading.scalars``). Its Jacobian is approximated by one row per array,
J_i = kappa n_i^T J_p(c_i): moving segment i along its pad normal n_i (the pad site's local +x,
toward the palm axis) at the pad centre c_i raises its pressure, at ``gain_per_m`` (kappa,
tactile units per metre of pad motion).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike

from pbi.belief.configuration import Configuration
from pbi.control.tasks.base import TaskVariable
from pbi.errors import InputError
from pbi.robot.description import DOF, SEGMENTS, pad_site

#: tactile scalar gained per metre of pad motion into the object (the Jacobian's scale)
TACTILE_GAIN_PER_M = 20.0


class Tactile(TaskVariable):
    """phi = tactile scalars of ``segments`` (indices into SEGMENTS; all six by default)."""

    def __init__(self, segments: Iterable[int] | None = None, rho: float = 0.0,
                 target: ArrayLike | None = None, gain_per_m: float = TACTILE_GAIN_PER_M) -> None:
        self.segments = tuple(range(len(SEGMENTS))) if segments is None else tuple(segments)
        self.dim = len(self.segments)
        super().__init__(rho, target, 0.0, None)
        self.gain_per_m = float(gain_per_m)
        self.name = "TAC"

    def pads(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        """(pad centres (k, 3), pad normals (k, 3)) of the selected arrays, world frame."""
        sites = [pad_site(SEGMENTS[s]) for s in self.segments]
        return (np.array([configuration.site_position(site) for site in sites]),
                np.array([configuration.site_rotation(site)[:, 0] for site in sites]))

    def compute(self, configuration: Configuration) -> tuple[np.ndarray, np.ndarray]:
        if configuration.tactile_scalars is None:
            raise InputError("TAC", "the configuration has no tactile reading (give the "
                                    "robot's scalars to Configuration.update)")
        J = np.empty((self.dim, DOF))
        for k, s in enumerate(self.segments):
            site = pad_site(SEGMENTS[s])
            n = configuration.site_rotation(site)[:, 0]
            J[k] = self.gain_per_m * n @ configuration.site_jacobian(site)
        return configuration.tactile_scalars[list(self.segments)].copy(), J
