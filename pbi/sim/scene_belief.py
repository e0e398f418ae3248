"""The robot's prior belief about the objects, from a scene file.

Until perception reports object positions, the scene file's *nominal* poses (each pile's
position, objects stacked bottom to top, :meth:`pbi.world.scene.Scene.initial_poses`) are what
the robot believes: its prior knowledge of the table. Nothing here reads the simulator's state;
if the simulated world perturbs the poses (a scene's ``pose_noise``), the belief does not know.
The kinematic model that goes with the belief is ``KinematicModel(belief.objects)``.
"""

from __future__ import annotations

from pbi.belief.belief import Belief, ObjectShape
from pbi.world.scene import Scene


def belief_from_scene(scene: Scene | None) -> Belief:
    """A belief holding the scene's objects at their nominal (noise-free) poses."""
    if scene is None:
        return Belief([])
    belief = Belief([ObjectShape(o.id, o.radius_m, o.height_m) for o in scene.objects])
    for pile in scene.piles:
        z = 0.0
        for oid in pile.objects:
            h = scene.object(oid).height_m
            belief.set_object_pose(oid, (pile.xy[0], pile.xy[1], z + h / 2))
            z += h
    return belief
