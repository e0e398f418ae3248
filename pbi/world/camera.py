"""The simulated stereo camera: calibration from the model, headless rendering with EGL.

MuJoCo's camera looks along its local -z with y up; OpenCV's along +z with y down. The
calibration is given in OpenCV conventions: x_cam = R x_world + t, pixel = K x_cam / z_cam,
with pixel (0, 0) the centre of the top-left pixel, so c_x = (W - 1) / 2, c_y = (H - 1) / 2 and
f_x = f_y = (H / 2) / tan(fovy / 2).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from pbi.robot.interface import CameraCalibration, StereoCalibration


def camera_calibration(model: mujoco.MjModel, data: mujoco.MjData, camera: str,
                       width: int, height: int) -> CameraCalibration:
    cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    if cid < 0:
        raise KeyError(f"no camera {camera!r} in the model")
    fovy = math.radians(float(model.cam_fovy[cid]))
    f = (height / 2) / math.tan(fovy / 2)
    K = np.array([[f, 0.0, (width - 1) / 2], [0.0, f, (height - 1) / 2], [0.0, 0.0, 1.0]])
    xmat = data.cam_xmat[cid].reshape(3, 3)  # columns: camera axes in world
    R = np.stack([xmat[:, 0], -xmat[:, 1], -xmat[:, 2]])
    t = -R @ data.cam_xpos[cid]
    return CameraCalibration(width, height, K, R, t)


def stereo_calibration(model: mujoco.MjModel, data: mujoco.MjData, width: int,
                       height: int) -> StereoCalibration:
    left = camera_calibration(model, data, "stereo_left", width, height)
    right = camera_calibration(model, data, "stereo_right", width, height)
    return StereoCalibration(left, right, float(np.linalg.norm(left.position - right.position)))


#: a sphere drawn into a rendered image: (position (3,), radius_m, rgba (4,))
Marker = tuple[ArrayLike, float, ArrayLike]


class StereoRenderer:
    """Renders the left and right eyes (and the overview camera) of a model offscreen."""

    def __init__(self, model: mujoco.MjModel, width: int, height: int) -> None:
        self.model = model
        self.width, self.height = width, height
        self._renderer = mujoco.Renderer(model, height, width)

    def render(self, data: mujoco.MjData, camera: str,
               markers: Iterable[Marker] = ()) -> np.ndarray:
        """(H, W, 3) uint8 RGB image from a named camera.

        ``markers``: spheres drawn into the image, each ``(position (3,), radius_m, rgba)``;
        for figures and tests (perception never draws into what it sees).
        """
        self._renderer.update_scene(data, camera=camera)
        scn = self._renderer.scene
        for pos, radius, rgba in markers:
            if scn.ngeom >= scn.maxgeom:
                break
            g = scn.geoms[scn.ngeom]
            mujoco.mjv_initGeom(g, mujoco.mjtGeom.mjGEOM_SPHERE, np.array([radius, 0, 0]),
                                np.asarray(pos, float), np.eye(3).ravel(),
                                np.asarray(rgba, np.float32))
            g.emission = 1.0
            scn.ngeom += 1
        return self._renderer.render().copy()

    def render_pair(self, data: mujoco.MjData,
                    markers: Sequence[Marker] = ()) -> tuple[np.ndarray, np.ndarray]:
        return (self.render(data, "stereo_left", markers),
                self.render(data, "stereo_right", markers))

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def __del__(self) -> None:  # the EGL context must go before the interpreter tears down
        try:
            self.close()
        except Exception:  # noqa: BLE001 - nothing useful to do at interpreter exit
            pass
