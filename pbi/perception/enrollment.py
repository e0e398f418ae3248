"""Enrollment: sample views of each object, their SIFT descriptors and 3-D surface points.

This is prior knowledge, like photographing every object beforehand: a :class:`Studio` (in
simulation :class:`pbi.world.studio.PhotoStudio`) shows one object standing on a table through a
camera with the stereo rig's intrinsics. The object turns about its axis in ``yaw_steps`` steps
and the camera looks at it from each elevation and distance, from the rig's side of the table
(:func:`view_poses`), and, from ``upside_down_elevations_deg`` and ``upside_down_distances_m``,
of the object standing on its head (an object stood up from its side may end so: its texture
then shows upside down and seen as from the other elevation, and SIFT matched a third of the
pairs an upright view gives).

For a keypoint at pixel (u, v) of a view with calibration (K, R, t), the viewing ray is
x(s) = c + s d with c = -R^T t and d = R^T K^-1 (u, v, 1). In the object's frame (yaw psi,
centre o: p = R_z(-psi)(x - o)) the ray meets the side x^2 + y^2 = r^2 (|z| <= h/2) or the top
cap z = h/2 (x^2 + y^2 <= r^2); the nearest hit is the keypoint's model point. Keypoints whose
ray misses the cylinder (table, shadow) or grazes it (|cos| of the incidence below
``min_incidence``) are dropped: their descriptors would depend on the background.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Protocol

import numpy as np

from pbi.perception.features import FeatureDetector, Keypoints, SiftParameters
from pbi.perception.models import ModelDatabase, texture_digest
from pbi.robot.interface import CameraCalibration
from pbi.robot.objects import ObjectSpec

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class EnrollmentSettings:
    """Which sample views are rendered per object."""

    yaw_steps: int = 12
    elevations_deg: tuple[float, ...] = (30.0, 45.0, 60.0)
    distances_m: tuple[float, ...] = (0.7, 1.0)
    #: direction (azimuth, deg) from the objects toward the camera; the rig's side of the table
    azimuth_deg: float = 123.0
    min_incidence: float = 0.3
    #: also the views of the object standing on its head, from these elevations and
    #: distances (none: no such views)
    upside_down_elevations_deg: tuple[float, ...] = (45.0,)
    upside_down_distances_m: tuple[float, ...] = (1.0,)
    sift: SiftParameters = SiftParameters()

    def to_json(self) -> dict:
        d = asdict(self)
        d["elevations_deg"] = list(self.elevations_deg)
        d["distances_m"] = list(self.distances_m)
        d["upside_down_elevations_deg"] = list(self.upside_down_elevations_deg)
        d["upside_down_distances_m"] = list(self.upside_down_distances_m)
        return d


def ray_cylinder(origin: np.ndarray, direction: np.ndarray, radius: float,
                 height: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest hits of rays with a closed cylinder centred at 0 with axis z.

    ``origin`` (N, 3), ``direction`` (N, 3) in the cylinder's frame. Returns ``hit`` (N,) bool,
    ``point`` (N, 3) and the unit outward ``normal`` (N, 3) at the hit.
    """
    o, d = np.asarray(origin, float), np.asarray(direction, float)
    d = d / np.linalg.norm(d, axis=1, keepdims=True)
    hz = height / 2
    n = len(o)
    best = np.full(n, np.inf)
    normal = np.zeros((n, 3))
    a = d[:, 0] ** 2 + d[:, 1] ** 2
    b = 2 * (o[:, 0] * d[:, 0] + o[:, 1] * d[:, 1])
    c = o[:, 0] ** 2 + o[:, 1] ** 2 - radius ** 2
    disc = b * b - 4 * a * c
    ok = (disc >= 0) & (a > 1e-12)
    s_side = np.full(n, np.inf)
    s_side[ok] = (-b[ok] - np.sqrt(disc[ok])) / (2 * a[ok])
    z_side = o[:, 2] + s_side * d[:, 2]
    side = ok & (s_side > 0) & (np.abs(z_side) <= hz)
    best[side] = s_side[side]
    for z_cap, sign in ((hz, 1.0), (-hz, -1.0)):
        with np.errstate(divide="ignore", invalid="ignore"):
            s_cap = (z_cap - o[:, 2]) / d[:, 2]
            p = o + s_cap[:, None] * d
        cap = (s_cap > 0) & (p[:, 0] ** 2 + p[:, 1] ** 2 <= radius ** 2) & (s_cap < best)
        best[cap] = s_cap[cap]
        normal[cap] = (0.0, 0.0, sign)
    hit = np.isfinite(best)
    point = o + np.where(hit, best, 0.0)[:, None] * d
    side_hit = hit & (normal[:, 2] == 0)
    normal[side_hit, :2] = point[side_hit, :2] / radius
    return hit, point, normal


#: a sample view: (yaw_rad, camera_position (3,), target (3,), upside_down)
ViewPose = tuple[float, np.ndarray, np.ndarray, bool]

#: the object frame of a view of the object standing on its head: turned by pi about x
UPSIDE_DOWN = np.diag([1.0, -1.0, -1.0])


class Studio(Protocol):
    """What takes the sample views: for each ``(yaw_rad, camera_position (3,), target (3,),
    upside_down)``, the object turned by ``yaw_rad`` about its axis (standing on the origin),
    then, if ``upside_down``, by pi about its x axis, a camera at ``camera_position`` looking
    at ``target``; yields the image (H, W, 3) uint8 and the camera's calibration.
    :class:`pbi.world.studio.PhotoStudio` renders them."""

    def views(self, spec: ObjectSpec, poses: Sequence[ViewPose]
              ) -> Iterable[tuple[np.ndarray, CameraCalibration]]: ...


def view_poses(spec: ObjectSpec, settings: EnrollmentSettings) -> list[ViewPose]:
    """The sample views of ``settings``: every yaw step, from each elevation and distance,
    from the rig's side of the table, looking at the object's centre; then, from the
    upside-down elevations and distances, the object standing on its head."""
    centre = np.array([0.0, 0.0, spec.height_m / 2])
    return (_around(centre, settings, settings.elevations_deg, settings.distances_m, False)
            + _around(centre, settings, settings.upside_down_elevations_deg,
                      settings.upside_down_distances_m, True))


def _around(centre: np.ndarray, settings: EnrollmentSettings, elevations_deg: Sequence[float],
            distances_m: Sequence[float], upside_down: bool) -> list[ViewPose]:
    az = math.radians(settings.azimuth_deg)
    poses = []
    for k in range(settings.yaw_steps):
        yaw = 2 * math.pi * k / settings.yaw_steps
        for elev in elevations_deg:
            el = math.radians(elev)
            for dist in distances_m:
                pos = centre + dist * np.array([math.cos(el) * math.cos(az),
                                                math.cos(el) * math.sin(az), math.sin(el)])
                poses.append((yaw, pos, centre, upside_down))
    return poses


def enroll_object(spec: ObjectSpec, studio: Studio, settings: EnrollmentSettings | None = None,
                  detector: FeatureDetector | None = None
                  ) -> tuple[Keypoints, np.ndarray, np.ndarray, list[np.ndarray]]:
    """Sample views of one object: (keypoints, model points (N, 3), view index (N,), images)."""
    settings = settings or EnrollmentSettings()
    detector = detector or FeatureDetector(settings.sift)
    poses = view_poses(spec, settings)
    uvs, descs, scales, points, views, images = [], [], [], [], [], []
    for view, ((yaw, _, centre, upside_down), (img, cal)) in enumerate(
            zip(poses, studio.views(spec, poses), strict=True)):
        # the object's rotation in the studio; x @ rz maps studio directions into its frame
        rz = np.array([[math.cos(yaw), -math.sin(yaw), 0.0],
                       [math.sin(yaw), math.cos(yaw), 0.0], [0.0, 0.0, 1.0]])
        if upside_down:
            rz = rz @ UPSIDE_DOWN
        roi = _silhouette(cal, spec, centre)
        kp = detector.detect(img, roi)
        if len(kp):
            ray = np.c_[kp.uv, np.ones(len(kp))] @ np.linalg.inv(cal.K).T @ cal.R
            org = np.repeat(((cal.position - centre) @ rz)[None], len(kp), 0)
            hit, pt, nrm = ray_cylinder(org, ray @ rz, spec.radius_m, spec.height_m)
            dn = ray @ rz
            dn /= np.linalg.norm(dn, axis=1, keepdims=True)
            incidence = -(nrm * dn).sum(1)
            keep = hit & (incidence >= settings.min_incidence)
            uvs.append(kp.uv[keep])
            descs.append(kp.desc[keep])
            scales.append(kp.scale[keep])
            points.append(pt[keep])
            views.append(np.full(int(keep.sum()), view))
        images.append(img)
    kp_all = Keypoints(np.concatenate(uvs), np.concatenate(descs), np.concatenate(scales))
    return kp_all, np.concatenate(points), np.concatenate(views), images


def _silhouette(cal: CameraCalibration, spec: ObjectSpec, centre: np.ndarray) -> np.ndarray:
    """(H, W) bool: the object's projected bounding box, grown by 12 px."""
    a = np.linspace(0, 2 * math.pi, 24, endpoint=False)
    ring = np.c_[spec.radius_m * np.cos(a), spec.radius_m * np.sin(a), np.zeros_like(a)]
    pts = np.concatenate([ring + centre + (0, 0, -spec.height_m / 2),
                          ring + centre + (0, 0, spec.height_m / 2)])
    uv = cal.project(pts)
    mask = np.zeros((cal.height, cal.width), bool)
    x0, y0 = np.floor(uv.min(0) - 12).astype(int)
    x1, y1 = np.ceil(uv.max(0) + 12).astype(int)
    mask[max(y0, 0):min(y1, cal.height), max(x0, 0):min(x1, cal.width)] = True
    return mask


def enroll(objects: Iterable[ObjectSpec], studio: Studio,
           settings: EnrollmentSettings | None = None, cache: dict | None = None
           ) -> ModelDatabase:
    """Enroll every object spec in ``objects`` into one database, from the sample views that
    ``studio`` takes.

    ``cache``: optional dict reused across calls; an object's views depend only on its
    appearance (size, colour, texture seed, radius, height), not on its id.
    """
    settings = settings or EnrollmentSettings()
    detector = FeatureDetector(settings.sift)
    descs, owners, points, views = [], [], [], []
    specs = tuple(objects)
    for k, spec in enumerate(specs):
        key = (spec.size, spec.colour, spec.texture_seed, spec.radius_m, spec.height_m,
               repr(settings), repr(studio))
        if cache is not None and key in cache:
            kp, pts, view = cache[key]
        else:
            kp, pts, view, _ = enroll_object(spec, studio, settings, detector)
            if cache is not None:
                cache[key] = (kp, pts, view)
        log.info("enrolled %s: %d descriptors", spec.id, len(kp))
        descs.append(kp.desc)
        owners.append(np.full(len(kp), k))
        points.append(pts)
        views.append(view)
    meta = settings.to_json()
    meta["texture_sha1"] = {s.id: texture_digest(s) for s in specs}
    return ModelDatabase(specs, np.concatenate(descs).astype(np.float32),
                         np.concatenate(owners), np.concatenate(points), np.concatenate(views),
                         meta)
