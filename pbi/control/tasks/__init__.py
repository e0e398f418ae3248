"""Task variables: one small class each, with phi(q), J(q), targets and precisions.

See :mod:`pbi.control.tasks.base` for the protocol and the task message each one contributes.
"""

from pbi.control.tasks.alignment import AxisAlignment, FingerAlignment, up1, up2
from pbi.control.tasks.base import JointSpaceTask, TaskVariable
from pbi.control.tasks.collision import COLLISION_MARGIN_M, CollisionCost
from pbi.control.tasks.joints import (
    ARM_JOINT_INDICES,
    HAND_JOINT_INDICES,
    DistalPitch,
    JointVector,
)
from pbi.control.tasks.limits import LIMIT_MARGIN_RAD, JointLimitCost
from pbi.control.tasks.position import (
    AxisDistance,
    EndEffectorPosition,
    FingertipPosition,
    HeldObjectAbove,
    HeldObjectPosition,
    ObjectRelativePosition,
    PointPosition,
)
from pbi.control.tasks.tactile import TACTILE_GAIN_PER_M, Tactile

__all__ = [
    "ARM_JOINT_INDICES", "COLLISION_MARGIN_M", "HAND_JOINT_INDICES", "LIMIT_MARGIN_RAD",
    "TACTILE_GAIN_PER_M", "AxisAlignment", "AxisDistance", "CollisionCost", "DistalPitch",
    "EndEffectorPosition", "FingerAlignment", "FingertipPosition", "HeldObjectAbove",
    "HeldObjectPosition", "JointLimitCost", "JointSpaceTask", "JointVector",
    "ObjectRelativePosition", "PointPosition", "TaskVariable", "Tactile", "up1", "up2",
]
