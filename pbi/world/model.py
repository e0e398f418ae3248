"""Assembling the world's MuJoCo model: table, robot, objects, stereo camera, lights.

:func:`world_mjcf` writes the MJCF (with in-memory texture assets) for a scene;
:class:`WorldModel` compiles it and resolves the indices that the simulator and the renderer
use. ``pbi world mjcf --scenario FILE`` prints the MJCF for inspection.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from xml.etree import ElementTree as ET

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from pbi.robot.description import DOF, JOINT_MAP, JOINTS, SEGMENTS, TACTILE_SHAPE
from pbi.robot.mjcf import RobotModelOptions, cell_name, workcell_mjcf
from pbi.robot.objects import ObjectSpec, cylinder_mesh, object_texture, texture_png
from pbi.robot.workcell import PanTiltUnit, StereoRig
from pbi.world.scene import Scene

TIMESTEP_S = 0.002


@dataclass(frozen=True)
class Fixture:
    """A static cylinder fixed in the world (an obstacle or a test probe), not a scene object."""

    name: str
    radius_m: float
    height_m: float
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


def _fmt(v: ArrayLike) -> str:
    return " ".join(f"{x:.9g}" for x in np.atleast_1d(v))


def add_visual_settings(root: ET.Element, rig: StereoRig) -> None:
    """Offscreen buffer, shadows, headlight and clipping shared by every rendered model."""
    vis = ET.SubElement(root, "visual")
    ET.SubElement(vis, "global", offwidth=str(max(rig.width, 640)),
                  offheight=str(max(rig.height, 480)))
    ET.SubElement(vis, "quality", shadowsize="1024", offsamples="0")
    ET.SubElement(vis, "headlight", ambient="0.35 0.35 0.35", diffuse="0.4 0.4 0.4",
                  specular="0.05 0.05 0.05")
    ET.SubElement(vis, "map", znear="0.02", zfar="20")


def add_object_assets(asset: ET.Element, assets: dict[str, bytes], spec: ObjectSpec,
                      name: str) -> None:
    """The printed texture, its material ``mat_<name>`` and the UV-mapped mesh
    ``mesh_<name>`` of an object (what the camera sees of it)."""
    fname = f"tex_{name}.png"
    assets[fname] = texture_png(object_texture(spec))
    ET.SubElement(asset, "texture", name=f"tex_{name}", type="2d", file=fname)
    ET.SubElement(asset, "material", name=f"mat_{name}", texture=f"tex_{name}",
                  specular="0.15", shininess="0.2")
    v, f, uv = cylinder_mesh(spec.radius_m, spec.height_m)
    ET.SubElement(asset, "mesh", name=f"mesh_{name}", vertex=_fmt(v.ravel()),
                  face=" ".join(str(int(i)) for i in f.ravel()), texcoord=_fmt(uv.ravel()))


def add_sun(world: ET.Element) -> None:
    ET.SubElement(world, "light", name="sun", pos="0.6 -0.3 2.5", dir="-0.1 0.1 -1",
                  directional="true", castshadow="true", diffuse="0.6 0.6 0.6",
                  specular="0.1 0.1 0.1")


def world_mjcf(scene: Scene | None, rig: StereoRig | None = None,
               options: RobotModelOptions | None = None,
               overview_camera: bool = True,
               fixtures: tuple[Fixture, ...] = (),
               ptu: PanTiltUnit | None = None) -> tuple[str, dict[str, bytes]]:
    """The MJCF text and its assets for ``scene`` (``None``: the robot and table only).

    The two eyes are cameras of the mocap body ``stereo_head``, the pan-tilt unit's head
    (frame: x forward, y left, z up; origin the mount point), at its neutral pose; the
    simulator moves the body as the unit turns."""
    rig = rig or StereoRig()
    ptu = ptu or PanTiltUnit()
    cell = workcell_mjcf(f"pbi_{scene.name if scene else 'robot'}", options)
    root, world = cell.root, cell.worldbody
    opt = ET.SubElement(root, "option", timestep=f"{TIMESTEP_S}", integrator="implicitfast",
                        cone="elliptic", impratio="10")
    ET.SubElement(opt, "flag", multiccd="enable")
    add_visual_settings(root, rig)
    obj_def = ET.SubElement(cell.default, "default", {"class": "object"})
    # condim 6: sliding, torsional and rolling friction (1 mm). With condim 4 the rolling
    # coefficient is ignored and a cylinder lying on its side, once pushed, rolls on at
    # constant speed until it leaves the table
    ET.SubElement(obj_def, "geom", condim="6", friction="1.0 0.02 0.001", solref="0.004 1",
                  solimp="0.95 0.99 0.001")
    assets: dict[str, bytes] = {}
    objects: tuple[ObjectSpec, ...] = scene.objects if scene else ()
    for o in objects:
        add_object_assets(cell.asset, assets, o, o.id)
    add_sun(world)

    poses = scene.initial_poses() if scene else {}
    for o in objects:
        p = poses[o.id]
        b = ET.SubElement(world, "body", name=f"obj_{o.id}", pos=_fmt(p.pos),
                          euler=f"0 0 {p.yaw:.6g}")
        ET.SubElement(b, "freejoint", name=f"obj_{o.id}_free")
        col = ET.SubElement(b, "geom", name=f"obj_{o.id}_col", type="cylinder",
                            size=_fmt([o.radius_m, o.height_m / 2]), mass=f"{o.mass_kg:.6g}",
                            group="3", rgba="1 1 1 0.3")
        col.set("class", "object")  # `class` is a Python keyword: set after the others
        ET.SubElement(b, "geom", name=f"obj_{o.id}_vis", type="mesh", mesh=f"mesh_{o.id}",
                      material=f"mat_{o.id}", contype="0", conaffinity="0", group="2",
                      density="0")

    for fx in fixtures:
        b = ET.SubElement(world, "body", name=f"fixture_{fx.name}", pos=_fmt(fx.pos),
                          quat=_fmt(fx.quat))
        geom = ET.SubElement(b, "geom", name=f"fixture_{fx.name}", type="cylinder",
                             size=_fmt([fx.radius_m, fx.height_m / 2]), rgba="0.6 0.6 0.65 1",
                             group="0")
        geom.set("class", "object")

    origin, rot = ptu.head_frame(rig, (0.0, 0.0))
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, rot.ravel())
    head = ET.SubElement(world, "body", name="stereo_head", mocap="true", pos=_fmt(origin),
                         quat=_fmt(quat))
    df, du = ptu.centre_offset_m
    for name, side in (("stereo_left", 1.0), ("stereo_right", -1.0)):
        ET.SubElement(head, "camera", name=name, pos=_fmt([df, side * rig.baseline_m / 2, du]),
                      xyaxes="0 -1 0 0 0 1", fovy=f"{rig.fovy_deg:.6g}")
    if overview_camera:
        ov = StereoRig(centre=(1.55, -1.05, 0.95), target=(0.45, 0.0, 0.12), baseline_m=0.0,
                       fovy_deg=45.0)
        r2, u2, _ = ov.axes()
        ET.SubElement(world, "camera", name="overview", pos=_fmt(ov.centre),
                      xyaxes=_fmt(np.concatenate([r2, u2])), fovy="45")
    ET.indent(root)
    return ET.tostring(root, encoding="unicode"), assets


class WorldModel:
    """A compiled world model with the indices of robot joints, actuators, sensors, objects."""
    def __init__(self, scene: Scene | None, rig: StereoRig | None = None,
                 options: RobotModelOptions | None = None,
                 fixtures: tuple[Fixture, ...] = (), ptu: PanTiltUnit | None = None) -> None:
        self.scene = scene
        self.rig = rig or StereoRig()
        self.ptu = ptu or PanTiltUnit()
        self.options = options or RobotModelOptions()
        xml, assets = world_mjcf(scene, self.rig, self.options, fixtures=fixtures, ptu=self.ptu)
        self.xml = xml
        self.model = mujoco.MjModel.from_xml_string(xml, assets)
        m = self.model
        jid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)  # noqa: E731
        #: (14,) lists of the qpos/qvel addresses that make up each robot joint
        self.joint_qpos = [[int(m.jnt_qposadr[jid(j)]) for j in JOINT_MAP[n]]
                           for n in JOINTS]
        self.joint_dof = [[int(m.jnt_dofadr[jid(j)]) for j in JOINT_MAP[n]]
                          for n in JOINTS]
        self._qpos_means = _means_of(self.joint_qpos)
        self._qvel_means = _means_of(self.joint_dof)
        #: (14, nq) matrix E with qpos_robot = E q for the robot's joints (knuckle duplicated)
        self.expand = np.zeros((m.nv, DOF))
        for k, dofs in enumerate(self.joint_dof):
            for d in dofs:
                self.expand[d, k] = 1.0
        self.limits = self.options.params.limits()
        if self.options.actuators:
            aid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n)  # noqa: E731
            self.actuators = [[aid(f"act_{j}") for j in JOINT_MAP[n]] for n in JOINTS]
        if self.options.tactile_sites:
            adr = []
            for seg in SEGMENTS:
                for i in range(TACTILE_SHAPE[0]):
                    for j in range(TACTILE_SHAPE[1]):
                        s = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR,
                                              cell_name(seg, i, j))
                        adr.append(int(m.sensor_adr[s]))
            #: (6, 6, 14) sensordata addresses of the tactile cells
            self.tactile_adr = np.array(adr).reshape((len(SEGMENTS),) + TACTILE_SHAPE)
        self.object_ids = tuple(o.id for o in scene.objects) if scene else ()
        self.object_body = {o: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"obj_{o}")
                            for o in self.object_ids}
        self.object_qpos = {o: int(m.jnt_qposadr[jid(f"obj_{o}_free")]) for o in self.object_ids}
        self.camera_ids = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, n)
                           for n in ("stereo_left", "stereo_right", "overview")}
        #: the mocap index of the pan-tilt unit's head
        self.head_mocap = int(m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY,
                                                               "stereo_head")])

    def require_scene(self) -> Scene:
        """The scene the world was built from (a ValueError for a world built without one)."""
        if self.scene is None:
            raise ValueError("the world was built without a scene")
        return self.scene

    def set_head(self, data: mujoco.MjData, angles: Sequence[float] | np.ndarray) -> None:
        """Turn the pan-tilt unit's head to ``angles`` (pan, tilt) rad in ``data``."""
        origin, rot = self.ptu.head_frame(self.rig, angles)
        quat = np.empty(4)
        mujoco.mju_mat2Quat(quat, rot.ravel())
        data.mocap_pos[self.head_mocap] = origin
        data.mocap_quat[self.head_mocap] = quat

    def set_robot_q(self, data: mujoco.MjData, q: np.ndarray) -> None:
        """Write the robot joint vector q (14,) into ``data.qpos``."""
        for k, adrs in enumerate(self.joint_qpos):
            for a in adrs:
                data.qpos[a] = q[k]

    def robot_q(self, data: mujoco.MjData) -> np.ndarray:
        """The robot joint vector q (14,) from ``data.qpos`` (the knuckle: mean of its hinges)."""
        return _joint_means(data.qpos, *self._qpos_means)

    def robot_qdot(self, data: mujoco.MjData) -> np.ndarray:
        return _joint_means(data.qvel, *self._qvel_means)


def _means_of(addresses: list[list[int]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For :func:`_joint_means`: the addresses flattened, where each joint's start, and how
    many it has."""
    flat = np.array([a for adrs in addresses for a in adrs], int)
    counts = np.array([len(adrs) for adrs in addresses], int)
    return flat, np.r_[0, np.cumsum(counts)[:-1]], counts.astype(float)


def _joint_means(values: np.ndarray, flat: np.ndarray, starts: np.ndarray,
                 counts: np.ndarray) -> np.ndarray:
    """Per joint, the mean of ``values`` at its addresses (as np.mean of each joint's)."""
    return np.add.reduceat(values[flat], starts) / counts


def yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
