"""Assembling the world's MuJoCo model: table, robot, objects, stereo camera, lights.

:func:`world_mjcf` writes the MJCF (with in-memory texture assets) for a scene;
:class:`WorldModel` compiles it and resolves the indices that the simulator and the renderer
use. ``pbi world mjcf --scenario FILE`` prints the MJCF for inspection.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from xml.etree import ElementTree as ET

import mujoco
import numpy as np

from pbi.world import robot_model as rm
from pbi.world.objects import ObjectSpec, cylinder_mesh, object_texture, texture_png
from pbi.world.scene import TABLE_EXTENT, Scene

TIMESTEP_S = 0.002
TABLE_HEIGHT_M = 0.75  # the floor lies this far below the table top (z = 0)


@dataclass(frozen=True)
class StereoRig:
    """Placement and optics of the stereo camera (the paper's Bumblebee, downscaled by 2)."""

    centre: tuple[float, float, float] = (0.18, 0.56, 0.66)
    target: tuple[float, float, float] = (0.56, -0.02, 0.05)
    baseline_m: float = 0.12
    width: int = 512
    height: int = 384
    fovy_deg: float = 42.0

    def axes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Unit vectors (right, up, forward) of the rig in world coordinates."""
        f = np.asarray(self.target, float) - np.asarray(self.centre, float)
        f /= np.linalg.norm(f)
        x = np.cross(f, [0.0, 0.0, 1.0])
        x /= np.linalg.norm(x)
        y = np.cross(x, f)
        return x, y, f

    def eye_positions(self) -> tuple[np.ndarray, np.ndarray]:
        x, _, _ = self.axes()
        c = np.asarray(self.centre, float)
        return c - x * self.baseline_m / 2, c + x * self.baseline_m / 2


@dataclass(frozen=True)
class Fixture:
    """A static cylinder fixed in the world (an obstacle or a test probe), not a scene object."""

    name: str
    radius_m: float
    height_m: float
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


def _fmt(v) -> str:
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


def add_table_material(asset: ET.Element) -> None:
    ET.SubElement(asset, "texture", name="table_tex", type="2d", builtin="flat",
                  rgb1="0.78 0.72 0.62", rgb2="0.74 0.68 0.58", mark="random", random="0.02",
                  markrgb="0.70 0.64 0.55", width="512", height="512")
    ET.SubElement(asset, "material", name="table_mat", texture="table_tex", texrepeat="2 2",
                  specular="0.1")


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
               options: rm.RobotModelOptions | None = None,
               overview_camera: bool = True,
               fixtures: tuple[Fixture, ...] = ()) -> tuple[str, dict[str, bytes]]:
    """The MJCF text and its assets for ``scene`` (``None``: the robot and table only)."""
    rig = rig or StereoRig()
    options = options or rm.RobotModelOptions()
    root = ET.Element("mujoco", model=f"pbi_{scene.name if scene else 'robot'}")
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    opt = ET.SubElement(root, "option", timestep=f"{TIMESTEP_S}", integrator="implicitfast",
                        cone="elliptic", impratio="10")
    ET.SubElement(opt, "flag", multiccd="enable")
    add_visual_settings(root, rig)
    default = ET.SubElement(root, "default")
    rm.robot_defaults(default)
    obj_def = ET.SubElement(default, "default", **{"class": "object"})
    ET.SubElement(obj_def, "geom", condim="4", friction="1.0 0.02 0.001", solref="0.004 1",
                  solimp="0.95 0.99 0.001")

    assets: dict[str, bytes] = {}
    asset = ET.SubElement(root, "asset")
    ET.SubElement(asset, "texture", name="floor_tex", type="2d", builtin="checker",
                  rgb1="0.32 0.33 0.36", rgb2="0.28 0.29 0.32", width="256", height="256")
    ET.SubElement(asset, "material", name="floor_mat", texture="floor_tex", texrepeat="6 6")
    add_table_material(asset)
    objects: tuple[ObjectSpec, ...] = scene.objects if scene else ()
    for o in objects:
        add_object_assets(asset, assets, o, o.id)

    world = ET.SubElement(root, "worldbody")
    add_sun(world)
    ET.SubElement(world, "geom", name="floor", type="plane", size="3 3 0.1",
                  pos=f"0 0 {-TABLE_HEIGHT_M}", material="floor_mat", contype="1",
                  conaffinity="1", group="0")
    (tx0, tx1), (ty0, ty1) = TABLE_EXTENT
    ET.SubElement(world, "geom", name="table", type="box",
                  size=_fmt([(tx1 - tx0) / 2, (ty1 - ty0) / 2, 0.02]),
                  pos=_fmt([(tx0 + tx1) / 2, (ty0 + ty1) / 2, -0.02]), material="table_mat",
                  contype="1", conaffinity="1", group="0", friction="0.8 0.01 0.001")
    for k, (lx, ly) in enumerate([(tx0 + 0.05, ty0 + 0.05), (tx0 + 0.05, ty1 - 0.05),
                                  (tx1 - 0.05, ty0 + 0.05), (tx1 - 0.05, ty1 - 0.05)]):
        ET.SubElement(world, "geom", name=f"table_leg_{k}", type="box",
                      size=_fmt([0.03, 0.03, (TABLE_HEIGHT_M - 0.04) / 2]),
                      pos=_fmt([lx, ly, -0.04 - (TABLE_HEIGHT_M - 0.04) / 2]),
                      rgba="0.45 0.4 0.35 1", contype="0", conaffinity="0", group="0")
    ET.SubElement(world, "geom", name="pedestal", type="box", size="0.12 0.12 0.375",
                  pos=f"0 0 {-TABLE_HEIGHT_M / 2}", rgba="0.3 0.3 0.33 1", contype="1",
                  conaffinity="1", group="0")
    rm.build_robot(root, world, options)

    poses = scene.initial_poses() if scene else {}
    for o in objects:
        p = poses[o.id]
        b = ET.SubElement(world, "body", name=f"obj_{o.id}", pos=_fmt(p.pos),
                          euler=f"0 0 {p.yaw:.6g}")
        ET.SubElement(b, "freejoint", name=f"obj_{o.id}_free")
        ET.SubElement(b, "geom", name=f"obj_{o.id}_col", type="cylinder",
                      size=_fmt([o.radius_m, o.height_m / 2]), mass=f"{o.mass_kg:.6g}",
                      group="3", rgba="1 1 1 0.3", **{"class": "object"})
        ET.SubElement(b, "geom", name=f"obj_{o.id}_vis", type="mesh", mesh=f"mesh_{o.id}",
                      material=f"mat_{o.id}", contype="0", conaffinity="0", group="2",
                      density="0")

    for fx in fixtures:
        b = ET.SubElement(world, "body", name=f"fixture_{fx.name}", pos=_fmt(fx.pos),
                          quat=_fmt(fx.quat))
        ET.SubElement(b, "geom", name=f"fixture_{fx.name}", type="cylinder",
                      size=_fmt([fx.radius_m, fx.height_m / 2]), rgba="0.6 0.6 0.65 1",
                      group="0", **{"class": "object"})

    right, up, fwd = rig.axes()
    for name, pos in zip(("stereo_left", "stereo_right"), rig.eye_positions(), strict=True):
        ET.SubElement(world, "camera", name=name, pos=_fmt(pos),
                      xyaxes=_fmt(np.concatenate([right, up])), fovy=f"{rig.fovy_deg:.6g}")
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
                 options: rm.RobotModelOptions | None = None,
                 fixtures: tuple[Fixture, ...] = ()):
        self.scene = scene
        self.rig = rig or StereoRig()
        self.options = options or rm.RobotModelOptions()
        xml, assets = world_mjcf(scene, self.rig, self.options, fixtures=fixtures)
        self.xml = xml
        self.model = mujoco.MjModel.from_xml_string(xml, assets)
        m = self.model
        jid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n)  # noqa: E731
        #: (14,) lists of the qpos/qvel addresses that make up each robot joint
        self.joint_qpos = [[int(m.jnt_qposadr[jid(j)]) for j in rm.JOINT_MAP[n]]
                           for n in rm.JOINTS]
        self.joint_dof = [[int(m.jnt_dofadr[jid(j)]) for j in rm.JOINT_MAP[n]]
                          for n in rm.JOINTS]
        #: (14, nq) matrix E with qpos_robot = E q for the robot's joints (knuckle duplicated)
        self.expand = np.zeros((m.nv, rm.DOF))
        for k, dofs in enumerate(self.joint_dof):
            for d in dofs:
                self.expand[d, k] = 1.0
        self.limits = self.options.params.limits()
        if self.options.actuators:
            aid = lambda n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, n)  # noqa: E731
            self.actuators = [[aid(f"act_{j}") for j in rm.JOINT_MAP[n]] for n in rm.JOINTS]
        if self.options.tactile_sites:
            adr = []
            for seg in rm.SEGMENTS:
                for i in range(rm.TACTILE_SHAPE[0]):
                    for j in range(rm.TACTILE_SHAPE[1]):
                        s = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR,
                                              rm.cell_name(seg, i, j))
                        adr.append(int(m.sensor_adr[s]))
            #: (6, 6, 14) sensordata addresses of the tactile cells
            self.tactile_adr = np.array(adr).reshape((len(rm.SEGMENTS),) + rm.TACTILE_SHAPE)
        self.object_ids = tuple(o.id for o in scene.objects) if scene else ()
        self.object_body = {o: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"obj_{o}")
                            for o in self.object_ids}
        self.object_qpos = {o: int(m.jnt_qposadr[jid(f"obj_{o}_free")]) for o in self.object_ids}
        self.camera_ids = {n: mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, n)
                           for n in ("stereo_left", "stereo_right", "overview")}

    def set_robot_q(self, data: mujoco.MjData, q: np.ndarray) -> None:
        """Write the robot joint vector q (14,) into ``data.qpos``."""
        for k, adrs in enumerate(self.joint_qpos):
            for a in adrs:
                data.qpos[a] = q[k]

    def robot_q(self, data: mujoco.MjData) -> np.ndarray:
        """The robot joint vector q (14,) from ``data.qpos`` (the knuckle: mean of its hinges)."""
        return np.array([np.mean(data.qpos[a]) for a in self.joint_qpos])

    def robot_qdot(self, data: mujoco.MjData) -> np.ndarray:
        return np.array([np.mean(data.qvel[a]) for a in self.joint_dof])


def yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
