"""The objects on the table: textured cylinders of two sizes and two label colours.

Each object has its own printed texture, generated from its ``texture_seed``: a label colour
field covered with many random shapes of varied shade, which gives the stereo perception plenty
of distinctive keypoints. In the physics model an object is a primitive cylinder (collision);
what the camera sees is a generated cylinder mesh with texture coordinates (visual only).
"""

from __future__ import annotations

import io
import math
from dataclasses import dataclass

import cv2
import numpy as np

#: size classes: name -> (size id in the relational state, radius m, height m)
SIZES = {"small": (1, 0.026, 0.085), "big": (2, 0.034, 0.10)}
#: label colours: name -> (colour id in the relational state, RGB 0..255)
COLOURS = {"red": (1, (200, 30, 30)), "green": (2, (30, 160, 50))}
OBJECT_MASS_KG = {"small": 0.06, "big": 0.12}

TEXTURE_WIDTH = 512
TEXTURE_HEIGHT = 512
#: fraction of the texture's height used by the side (the rest is the top cap)
SIDE_FRACTION = 0.72


@dataclass(frozen=True)
class ObjectSpec:
    """One object of a scene: its identity and geometry (not its pose)."""

    id: str
    size: str  # "big" or "small"
    colour: str  # "red" or "green"
    texture_seed: int
    radius_m: float
    height_m: float

    @property
    def size_id(self) -> int:
        return SIZES[self.size][0]

    @property
    def colour_id(self) -> int:
        return COLOURS[self.colour][0]

    @property
    def mass_kg(self) -> float:
        nominal = SIZES[self.size]
        scale = (self.radius_m / nominal[1]) ** 2 * (self.height_m / nominal[2])
        return OBJECT_MASS_KG[self.size] * scale


def axis_tilt(axis: np.ndarray | tuple[float, float, float]) -> float:
    """The angle between a cylinder's axis (any length, either sign) and the vertical, rad
    (0..pi/2)."""
    a = np.asarray(axis, float)
    return float(math.acos(min(1.0, abs(float(a[2])) / float(np.linalg.norm(a)))))


def object_texture(spec: ObjectSpec) -> np.ndarray:
    """The object's texture, (H, W, 3) uint8 RGB, deterministic in ``texture_seed``.

    The upper ``SIDE_FRACTION`` of the image wraps around the side (u = angle / 2pi, v = height);
    the remaining band holds the top cap, a disc inscribed in a square at its left.
    """
    rng = np.random.default_rng(spec.texture_seed)
    h, w = TEXTURE_HEIGHT, TEXTURE_WIDTH
    base = np.array(COLOURS[spec.colour][1], dtype=float)
    img = np.empty((h, w, 3), dtype=np.uint8)
    img[:] = np.clip(base + rng.normal(0, 8, 3), 0, 255).astype(np.uint8)[::-1]  # BGR

    def shade() -> tuple[int, ...]:
        kind = rng.random()
        if kind < 0.3:  # darker or lighter label colour
            return tuple(int(c) for c in np.clip(base * rng.choice([0.1, 0.3, 1.8]), 0, 255))
        if kind < 0.75:  # black, white and greys
            g = int(rng.choice([0, 20, 235, 255, 128]))
            return (g, g, g)
        return tuple(int(c) for c in rng.integers(0, 256, 3))

    # dense, bold, high-contrast shapes at scales the camera resolves: an object spans ~40 px
    # of the image, about 1/6 of the texture's scale, so shapes of 24..70 texture pixels give
    # corners and blobs of 4..12 image pixels, the scales SIFT keypoints live at
    for _ in range(int(rng.integers(110, 140))):
        colour = shade()[::-1]  # OpenCV draws in BGR
        x, y = int(rng.integers(0, w)), int(rng.integers(0, h))
        s = int(rng.integers(24, 70))
        kind = rng.random()
        if kind < 0.3:
            cv2.circle(img, (x, y), s // 2, colour, -1 if rng.random() < 0.7 else 8)
        elif kind < 0.6:
            cv2.rectangle(img, (x, y), (x + s, y + int(rng.integers(20, 60))), colour, -1)
        else:
            pts = np.stack([rng.integers(x - s, x + s, 4), rng.integers(y - s, y + s, 4)], 1)
            cv2.fillPoly(img, [pts.astype(np.int32)], colour)
    for _ in range(3):  # a few characters, as on a printed label
        text = "".join(chr(int(c)) for c in rng.integers(65, 91, 2))
        cv2.putText(img, text, (int(rng.integers(0, w - 120)), int(rng.integers(60, h))),
                    cv2.FONT_HERSHEY_SIMPLEX, float(rng.uniform(2.0, 3.0)), shade()[::-1], 8)
    return img[:, :, ::-1].copy()  # BGR drawing -> RGB


def texture_png(image: np.ndarray) -> bytes:
    """PNG bytes of an RGB image (for MuJoCo's in-memory assets)."""
    ok, buf = cv2.imencode(".png", image[:, :, ::-1])
    if not ok:  # pragma: no cover - OpenCV always encodes uint8 RGB
        raise RuntimeError("PNG encoding failed")
    return io.BytesIO(buf.tobytes()).getvalue()


def cylinder_mesh(radius: float, height: float,
                  segments: int = 48) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A closed cylinder mesh centred at the origin with texture coordinates.

    Returns ``(vertices (V, 3), faces (F, 3), texcoords (V, 2))`` laid out for
    :func:`object_texture`: the side maps onto v in [0, SIDE_FRACTION] (MuJoCo's v runs down
    the image from its top), the top cap onto a disc in the band below.
    """
    verts, uvs, faces = [], [], []
    hz = height / 2
    for k in range(segments + 1):  # the seam column is duplicated for its own u
        a = 2 * math.pi * k / segments
        u = k / segments
        verts += [(radius * math.cos(a), radius * math.sin(a), -hz),
                  (radius * math.cos(a), radius * math.sin(a), hz)]
        uvs += [(u, SIDE_FRACTION), (u, 0.0)]
    for k in range(segments):
        b = 2 * k
        faces += [(b, b + 2, b + 1), (b + 1, b + 2, b + 3)]
    band = 1.0 - SIDE_FRACTION
    cu, cv, rr = band / 2 * TEXTURE_HEIGHT / TEXTURE_WIDTH, SIDE_FRACTION + band / 2, band / 2
    ru = rr * TEXTURE_HEIGHT / TEXTURE_WIDTH
    for z, sign in ((hz, 1), (-hz, -1)):
        centre = len(verts)
        verts.append((0.0, 0.0, z))
        uvs.append((cu, cv))
        ring = len(verts)
        for k in range(segments):
            a = 2 * math.pi * k / segments
            verts.append((radius * math.cos(a), radius * math.sin(a), z))
            uvs.append((cu + 0.98 * ru * math.cos(a), cv - 0.98 * rr * math.sin(a)))
        for k in range(segments):
            i, j = ring + k, ring + (k + 1) % segments
            faces.append((centre, i, j) if sign > 0 else (centre, j, i))
    return np.array(verts), np.array(faces, dtype=int), np.array(uvs)
