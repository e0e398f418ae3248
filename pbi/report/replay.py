"""The 3-D replay of a simulated run: the world's geometry once, its bodies' poses over time.

What happened in the simulated world, like the video — not something the agent uses. Recorded
by a step callback of :class:`~pbi.world.sim_robot.SimRobot` at ``fps`` frames per simulated
second (25 by default, the video's rate), drawn by the report page with three.js.

Geometry (:func:`world_geometry`) is read off the compiled MuJoCo model that pbi's MJCF builds:
every primitive geom of the visible groups (0: table, floor and pedestal; 1: the robot's
capsules, cylinders and boxes) and, for each scene object, its collision cylinder in the object's
label colour (the textured mesh the camera sees is left out). A geom is given in its body's
frame: type, MuJoCo ``size`` (radius and half-length for capsules and cylinders, half extents for
boxes and planes), local position and quaternion (w, x, y, z), and an RGBA colour (the geom's,
its material's, or the mean colour of its material's texture).

The trajectory (:class:`TrajectoryRecorder`) holds, for every body that carries such a geom and
can move, the world position and quaternion at each frame: the pose of a geom at frame k is
``body_k ∘ local``. Static bodies' poses are stored once in the geometry.
"""

from __future__ import annotations

import io
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import mujoco
import numpy as np

from pbi.files import write_bytes_atomic, write_json_atomic
from pbi.robot.objects import COLOURS

GEOMETRY_FILE = "geometry.json"
TRAJECTORY_FILE = "trajectory.npz"
#: MuJoCo geom types the replay draws, by the name the page uses
_TYPES = {int(mujoco.mjtGeom.mjGEOM_PLANE): "plane", int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere",
          int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
          int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid",
          int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder", int(mujoco.mjtGeom.mjGEOM_BOX): "box"}
VISIBLE_GROUPS = (0, 1)


def _name(model: mujoco.MjModel, kind: mujoco.mjtObj, i: int) -> str:
    return mujoco.mj_id2name(model, kind, i) or ""


def _geom_rgba(model: mujoco.MjModel, g: int) -> list[float]:
    mat = int(model.geom_matid[g])
    if mat < 0:
        return [round(float(v), 4) for v in model.geom_rgba[g]]
    rgba = np.array(model.mat_rgba[mat], float)
    tex = int(model.mat_texid[mat, int(mujoco.mjtTextureRole.mjTEXROLE_RGB)])
    if tex >= 0:
        adr, n = int(model.tex_adr[tex]), int(model.tex_nchannel[tex])
        size = int(model.tex_width[tex] * model.tex_height[tex]) * n
        pixels = np.asarray(model.tex_data[adr:adr + size], float).reshape(-1, n)
        rgba[:3] *= pixels[:, :3].mean(axis=0) / 255.0
    return [round(float(v), 4) for v in rgba]


def world_geometry(model: mujoco.MjModel, data: mujoco.MjData,
                   object_colours: dict[str, str]) -> dict:
    """The replay's geometry of a simulated world (module docstring). ``object_colours``:
    object id -> label colour name (``"red"``, ``"green"``)."""
    geoms, bodies = [], set()
    for g in range(model.ngeom):
        kind = _TYPES.get(int(model.geom_type[g]))
        name = _name(model, mujoco.mjtObj.mjOBJ_GEOM, g)
        obj = name[4:-4] if name.startswith("obj_") and name.endswith("_col") else None
        if kind is None or (obj is None and int(model.geom_group[g]) not in VISIBLE_GROUPS):
            continue
        if obj is not None:
            rgb = COLOURS[object_colours.get(obj, "red")][1]
            rgba = [round(c / 255.0, 4) for c in rgb] + [1.0]
        else:
            rgba = _geom_rgba(model, g)
        if rgba[3] <= 0.0:
            continue
        b = int(model.geom_bodyid[g])
        bodies.add(b)
        geoms.append({"name": name, "object": obj, "type": kind, "body": b,
                      "size": [round(float(v), 6) for v in model.geom_size[g]],
                      "pos": [round(float(v), 6) for v in model.geom_pos[g]],
                      "quat": [round(float(v), 6) for v in model.geom_quat[g]],
                      "rgba": rgba})
    moving = sorted(b for b in bodies if int(model.body_weldid[b]) != 0)
    static = {str(b): {"pos": data.xpos[b].round(6).tolist(),
                       "quat": data.xquat[b].round(6).tolist()}
              for b in sorted(bodies) if b not in moving}
    return {"format": "pbi-replay/1", "geoms": geoms, "moving_bodies": moving,
            "static_bodies": static,
            "body_names": {str(b): _name(model, mujoco.mjtObj.mjOBJ_BODY, b) for b in bodies}}


class SimulatedRobot(Protocol):
    """What the run's recorders read of the simulated robot (a
    :class:`~pbi.world.sim_robot.SimRobot`; pbi.report does not import the simulator): its
    MuJoCo model and data, its clock and the callbacks it calls after every control period."""

    model: mujoco.MjModel
    data: mujoco.MjData
    step_callbacks: list[Callable[[Any], None]]

    def time_s(self) -> float: ...


class TrajectoryRecorder:
    """A step callback (``robot.step_callbacks.append(recorder)``) keeping the moving bodies'
    world poses ``fps`` times per simulated second."""

    def __init__(self, robot: SimulatedRobot, object_colours: dict[str, str],
                 fps: float = 25.0) -> None:
        self.fps = float(fps)
        self.geometry = world_geometry(robot.model, robot.data, object_colours)
        self.bodies = np.array(self.geometry["moving_bodies"], int)
        self.time_s: list[float] = []
        self.pos: list[np.ndarray] = []
        self.quat: list[np.ndarray] = []
        self._next_t = 0.0
        self(robot)

    def __call__(self, robot: SimulatedRobot) -> None:
        t = robot.time_s()
        if t + 1e-9 < self._next_t:
            return
        d = robot.data
        self.time_s.append(t)
        self.pos.append(d.xpos[self.bodies].astype(np.float32))
        self.quat.append(d.xquat[self.bodies].astype(np.float32))
        self._next_t = t + 1.0 / self.fps

    def save(self, folder: str | os.PathLike) -> Path:
        """Write ``geometry.json`` and ``trajectory.npz`` into ``folder`` (atomically)."""
        folder = Path(folder)
        write_json_atomic(folder / GEOMETRY_FILE, self.geometry, indent=None)
        n, b = len(self.time_s), len(self.bodies)
        buf = io.BytesIO()
        np.savez_compressed(buf, time_s=np.array(self.time_s, np.float64), bodies=self.bodies,
                            pos=np.array(self.pos, np.float32).reshape(n, b, 3),
                            quat=np.array(self.quat, np.float32).reshape(n, b, 4))
        write_bytes_atomic(folder / TRAJECTORY_FILE, buf.getvalue())
        return folder
