"""The overlay picture (like the paper's Fig. 2): left and right images side by side, every
object's inlier keypoint pairs joined by lines, and its label at the keypoints' centre.

All keypoints are drawn small and grey; an identified object's pairs in its own colour (the
label colour, lighter for the second object of a colour, and so on), with ``id`` and the
confidence written next to them. Objects of the database not seen are listed at the bottom.
"""

from __future__ import annotations

import os

import cv2
import numpy as np

from pbi.files import write_bytes_atomic
from pbi.perception.perceiver import Percept
from pbi.robot.objects import ObjectSpec

_PALETTE = {"red": [(255, 60, 60), (255, 150, 40), (255, 90, 200), (200, 0, 90)],
            "green": [(60, 230, 60), (0, 200, 200), (170, 255, 60), (0, 140, 90)]}


def overlay_image(left: np.ndarray, right: np.ndarray, percept: Percept,
                  specs: dict[str, ObjectSpec]) -> np.ndarray:
    """(H, 2W, 3) uint8 RGB picture of a percept on its stereo pair."""
    h, w = left.shape[:2]
    img = np.concatenate([left, right], axis=1).copy()
    for kp, dx in ((percept.left_keypoints, 0), (percept.right_keypoints, w)):
        for u, v in kp.uv:
            cv2.circle(img, (int(round(u)) + dx, int(round(v))), 1, (160, 160, 160), -1)
    used: dict[str, int] = {}
    for e in percept.estimates:
        colour_name = specs[e.id].colour if e.id in specs else "red"
        k = used.get(colour_name, 0)
        used[colour_name] = k + 1
        col = _PALETTE[colour_name][k % len(_PALETTE[colour_name])]
        for (ul, vl), (ur, vr) in zip(e.left_uv, e.right_uv, strict=True):
            pl = (int(round(ul)), int(round(vl)))
            pr = (int(round(ur)) + w, int(round(vr)))
            cv2.line(img, pl, pr, col, 1, cv2.LINE_AA)
            cv2.circle(img, pl, 3, col, 1, cv2.LINE_AA)
            cv2.circle(img, pr, 3, col, 1, cv2.LINE_AA)
        for uv, dx in ((e.left_uv, 0), (e.right_uv, w)):
            cu, cv = uv.mean(0)
            text = f"{e.id} {e.confidence:.2f}"
            org = (int(cu) + dx - 20, int(uv[:, 1].min()) - 6)
            cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 3,
                        cv2.LINE_AA)
            cv2.putText(img, text, org, cv2.FONT_HERSHEY_SIMPLEX, 0.45, col, 1, cv2.LINE_AA)
    if percept.not_seen:
        text = "not seen: " + ", ".join(percept.not_seen)
        cv2.putText(img, text, (8, h - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 3,
                    cv2.LINE_AA)
        cv2.putText(img, text, (8, h - 10), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1,
                    cv2.LINE_AA)
    return img


def encode_png(image: np.ndarray) -> bytes:
    """An RGB (or grey) uint8 image as PNG bytes."""
    img = np.ascontiguousarray(image[:, :, ::-1] if image.ndim == 3 else image)
    ok, buf = cv2.imencode(".png", img)
    if not ok:  # pragma: no cover - OpenCV always encodes uint8 images
        raise RuntimeError("PNG encoding failed")
    return buf.tobytes()


def save_png(image: np.ndarray, path: str | os.PathLike) -> None:
    """Write an RGB image as PNG, atomically."""
    write_bytes_atomic(path, encode_png(image))
