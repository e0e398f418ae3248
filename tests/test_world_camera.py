"""Stereo camera: calibration and triangulation of a rendered point."""

import mujoco
import numpy as np
import pytest

from pbi.world.camera import StereoRenderer, stereo_calibration
from pbi.world.model import WorldModel

pytestmark = pytest.mark.render


@pytest.fixture(scope="module")
def rig():
    wm = WorldModel(None)
    data = mujoco.MjData(wm.model)
    mujoco.mj_forward(wm.model, data)
    cal = stereo_calibration(wm.model, data, wm.rig.width, wm.rig.height)
    r = StereoRenderer(wm.model, wm.rig.width, wm.rig.height)
    yield wm, data, cal, r
    r.close()


def _blob_centre(img: np.ndarray) -> np.ndarray:
    b = img.astype(float)
    w = np.clip(b[:, :, 2] - np.maximum(b[:, :, 0], b[:, :, 1]), 0, None)
    w[w < 100] = 0
    assert (w > 0).sum() > 5, "marker not visible"
    ys, xs = np.mgrid[: img.shape[0], : img.shape[1]]
    return np.array([(xs * w).sum() / w.sum(), (ys * w).sum() / w.sum()])


def test_calibration_geometry(rig):
    wm, _, cal, _ = rig
    assert cal.baseline_m == pytest.approx(0.12, abs=1e-6)
    assert cal.left.K[0, 0] == pytest.approx(cal.left.K[1, 1])
    assert (cal.left.width, cal.left.height) == (512, 384)
    # the rig looks at the middle of the table
    target = np.array(wm.rig.target)
    uv = cal.left.project(target[None])[0]
    assert 100 < uv[0] < 412 and 80 < uv[1] < 304


@pytest.mark.parametrize("point", [(0.5, 0.0, 0.05), (0.62, -0.2, 0.12), (0.42, 0.25, 0.02),
                                   (0.7, 0.1, 0.25)])
def test_rendered_point_triangulates_within_2mm(rig, point):
    _, data, cal, r = rig
    p = np.array(point)
    left, right = r.render_pair(data, markers=[(p, 0.015, (0, 0, 1, 1))])
    ul, ur = _blob_centre(left), _blob_centre(right)
    assert np.allclose(ul, cal.left.project(p[None])[0], atol=0.7)
    X = cal.triangulate(ul, ur)[0]
    assert np.linalg.norm(X - p) < 0.002
