"""Which views show a place: a cylinder's silhouette in the images of a stereo pair.

The silhouette of a cylinder (centre c, rotation R with its axis R e_z, radius r, height h) in
a pinhole image is the convex hull of the projections of its two rim circles,
u = K (R_cam (c + R p) + t_cam), p = (r cos a, r sin a, -+h/2). The fraction of that hull
inside the image rectangle (pixel centres 0 .. W-1, 0 .. H-1, so the border is at -0.5 and
W - 0.5) is what the camera can see of the object at best (other objects may hide more of it).
A point behind the eye makes the fraction 0. Stereo localisation needs an object in both eyes,
so a view *shows* a place when the smaller of the two fractions reaches ``min_fraction``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import cv2
import numpy as np
from numpy.typing import ArrayLike

from pbi.robot.interface import CameraCalibration, StereoCalibration

_ANGLES = np.linspace(0, 2 * math.pi, 48, endpoint=False)


def rim_points(radius_m: float, height_m: float, pos: ArrayLike,
               rot: ArrayLike | None = None) -> np.ndarray:
    """(96, 3) world points on the two rims of a cylinder at ``pos`` (3,) turned by ``rot``
    (3, 3; default upright)."""
    ring = np.c_[radius_m * np.cos(_ANGLES), radius_m * np.sin(_ANGLES), np.zeros(len(_ANGLES))]
    pts = np.concatenate([ring - (0, 0, height_m / 2), ring + (0, 0, height_m / 2)])
    R = np.eye(3) if rot is None else np.asarray(rot, float)
    return pts @ R.T + np.asarray(pos, float)


def silhouette_fraction(cal: CameraCalibration, radius_m: float, height_m: float, pos: ArrayLike,
                        rot: ArrayLike | None = None) -> float:
    """The fraction of the cylinder's silhouette inside the image of one eye (module
    docstring)."""
    pts = rim_points(radius_m, height_m, pos, rot)
    pc = pts @ cal.R.T + cal.t
    if np.any(pc[:, 2] <= 1e-6):
        return 0.0
    uv = (pc @ cal.K.T)[:, :2] / pc[:, 2:3]
    hull = cv2.convexHull(uv.astype(np.float32))
    total = float(cv2.contourArea(hull))
    box = np.array([[-0.5, -0.5], [cal.width - 0.5, -0.5], [cal.width - 0.5, cal.height - 0.5],
                    [-0.5, cal.height - 0.5]], np.float32)
    inside, _ = cv2.intersectConvexConvex(hull, box)
    return float(inside) / total if total > 0 else 0.0


def stereo_fraction(cal: StereoCalibration, radius_m: float, height_m: float, pos: ArrayLike,
                    rot: ArrayLike | None = None) -> float:
    """The smaller of the two eyes' :func:`silhouette_fraction`."""
    return min(silhouette_fraction(cal.left, radius_m, height_m, pos, rot),
               silhouette_fraction(cal.right, radius_m, height_m, pos, rot))


def views_showing(views: Mapping[str, StereoCalibration], radius_m: float, height_m: float,
                  pos: ArrayLike, rot: ArrayLike | None = None,
                  min_fraction: float = 0.98) -> tuple[str, ...]:
    """The names of the views (name -> calibration) that show the cylinder in both eyes, best
    first (by the smaller eye's fraction; ties in the order given)."""
    frac = {name: stereo_fraction(cal, radius_m, height_m, pos, rot)
            for name, cal in views.items()}
    good = [n for n in views if frac[n] >= min_fraction]
    return tuple(sorted(good, key=lambda n: -frac[n]))
