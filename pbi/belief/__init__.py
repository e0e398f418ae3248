"""The robot's internal model: what it believes about the objects (:mod:`~pbi.belief.belief`),
its kinematic model of itself and of them (:mod:`~pbi.belief.kinematic_model`), and the
configuration that algorithms compute on (:mod:`~pbi.belief.configuration`: kinematics,
Jacobians, distances at one q; :mod:`~pbi.belief.distances`: collision pairs and proximities).
"""

from pbi.belief.belief import Belief, Grasp, ObjectShape
from pbi.belief.configuration import Configuration
from pbi.belief.distances import CollisionPairs, Proximity
from pbi.belief.kinematic_model import KinematicModel

__all__ = ["Belief", "CollisionPairs", "Configuration", "Grasp", "KinematicModel",
           "ObjectShape", "Proximity"]
