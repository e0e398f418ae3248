"""The robot's prior belief about the objects: the internal model built from a scene file.

Until perception reports object positions, the scene file's *nominal* poses (each pile's
position, objects stacked bottom to top, :meth:`pbi.world.scene.Scene.initial_poses`) are what
the robot believes: its prior knowledge of the table. Nothing here reads the simulator's state;
if the simulated world perturbs the poses (a scene's ``pose_noise``), the belief does not know.
"""

from __future__ import annotations

from pbi.belief.internal_model import InternalModel, ObjectShape
from pbi.world.scene import Scene


def internal_model_from_scene(scene: Scene | None) -> InternalModel:
    """An internal model holding the scene's objects at their nominal (noise-free) poses."""
    if scene is None:
        return InternalModel([])
    im = InternalModel([ObjectShape(o.id, o.radius_m, o.height_m) for o in scene.objects])
    for pile in scene.piles:
        z = 0.0
        for oid in pile.objects:
            h = scene.object(oid).height_m
            im.set_object_pose(oid, (pile.xy[0], pile.xy[1], z + h / 2))
            z += h
    return im
