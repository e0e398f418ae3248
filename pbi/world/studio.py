"""The photo studio: sample views of one object, for enrollment.

The paper photographed every object beforehand. Here a separate offscreen MuJoCo model holds
just one object standing on a table, lit like the scene, and a camera with the stereo rig's
intrinsics that can be put anywhere. :meth:`PhotoStudio.views` turns the object about its axis
and places the camera as asked, and gives each image with its calibration; what views to take
and what to learn from them is perception's business
(:func:`pbi.perception.enrollment.enroll`).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from xml.etree import ElementTree as ET

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from pbi.robot.interface import CameraCalibration
from pbi.robot.mjcf import add_table_material
from pbi.robot.objects import ObjectSpec
from pbi.robot.workcell import StereoRig
from pbi.world.camera import camera_calibration
from pbi.world.model import add_object_assets, add_sun, add_visual_settings


def _fmt(v: ArrayLike) -> str:
    return " ".join(f"{x:.9g}" for x in np.atleast_1d(v))


def studio_mjcf(spec: ObjectSpec, rig: StereoRig) -> tuple[str, dict[str, bytes]]:
    """MJCF of one object standing on a table at the origin, the scene's light and a movable
    camera ``studio`` with the rig's field of view."""
    root = ET.Element("mujoco", model=f"studio_{spec.id}")
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    add_visual_settings(root, rig)
    asset = ET.SubElement(root, "asset")
    add_table_material(asset)
    assets: dict[str, bytes] = {}
    add_object_assets(asset, assets, spec, "obj")
    world = ET.SubElement(root, "worldbody")
    add_sun(world)
    ET.SubElement(world, "geom", name="table", type="box", size="3 3 0.02",
                  pos="0 0 -0.02", material="table_mat")
    b = ET.SubElement(world, "body", name="obj", mocap="true", pos=_fmt([0, 0, spec.height_m / 2]))
    ET.SubElement(b, "geom", name="obj_vis", type="mesh", mesh="mesh_obj", material="mat_obj",
                  contype="0", conaffinity="0")
    ET.SubElement(world, "camera", name="studio", pos="0 -1 1", xyaxes="1 0 0 0 1 1",
                  fovy=f"{rig.fovy_deg:.6g}")
    ET.indent(root)
    return ET.tostring(root, encoding="unicode"), assets


def _look_at_quat(pos: np.ndarray, target: np.ndarray) -> np.ndarray:
    f = target - pos
    f /= np.linalg.norm(f)
    x = np.cross(f, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(x, f)
    mat = np.stack([x, y, -f], axis=1)
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, mat.ravel())
    return q


@dataclass(frozen=True)
class PhotoStudio:
    """Renders sample views of an object with the optics of ``rig``."""

    rig: StereoRig = field(default_factory=StereoRig)

    def views(self, spec: ObjectSpec,
              poses: Sequence[tuple[float, np.ndarray, np.ndarray, bool]]
              ) -> Iterator[tuple[np.ndarray, CameraCalibration]]:
        """For each ``(yaw_rad, camera_position (3,), target (3,), upside_down)`` of ``poses``:
        the object turned by ``yaw_rad`` about its axis (which stands on the origin), and then,
        if ``upside_down``, by pi about its x axis (standing on its head), the camera at
        ``camera_position`` looking at ``target`` (m, the object's base frame); yields the
        (H, W, 3) uint8 image and the camera's calibration."""
        rig = self.rig
        xml, assets = studio_mjcf(spec, rig)
        model = mujoco.MjModel.from_xml_string(xml, assets)
        data = mujoco.MjData(model)
        cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "studio")
        renderer = mujoco.Renderer(model, rig.height, rig.width)
        try:
            for yaw, pos, target, upside_down in poses:
                turn = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
                if upside_down:
                    mujoco.mju_mulQuat(turn, turn.copy(), np.array([0.0, 1.0, 0.0, 0.0]))
                data.mocap_quat[0] = turn
                model.cam_pos[cam] = pos
                model.cam_quat[cam] = _look_at_quat(np.asarray(pos, float),
                                                    np.asarray(target, float))
                mujoco.mj_forward(model, data)
                renderer.update_scene(data, camera="studio")
                img = renderer.render().copy()
                yield img, camera_calibration(model, data, "studio", rig.width, rig.height)
        finally:
            renderer.close()
