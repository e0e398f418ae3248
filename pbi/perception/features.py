"""Keypoints and descriptors of one image: SIFT (Lowe 2004) on the grey image.

Each image of a stereo pair is processed once; every object is then matched against the same
keypoints. ``Keypoints`` carries pixel positions ``uv`` (N, 2) (OpenCV convention: (0, 0) is
the centre of the top-left pixel) and L2-normalised SIFT descriptors (N, 128) float32.

An optional region of interest restricts detection to the pixels where objects can appear
(e.g. the table's projection): SIFT's cost is dominated by the scale-space pyramid of the
pixels it sees, so cropping to the bounding box of the region saves time as well.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

DESCRIPTOR_SIZE = 128


@dataclass(frozen=True)
class SiftParameters:
    """OpenCV SIFT settings; the defaults suit 512 x 384 renders of ~40 px wide objects."""

    n_features: int = 0  # 0: keep all
    n_octave_layers: int = 3
    contrast_threshold: float = 0.02
    edge_threshold: float = 10.0
    sigma: float = 1.6


@dataclass(frozen=True)
class Keypoints:
    """Keypoints of one image: ``uv`` (N, 2) pixels, ``desc`` (N, 128) float32 (unit norm),
    ``scale`` (N,) keypoint diameter in pixels."""

    uv: np.ndarray
    desc: np.ndarray
    scale: np.ndarray

    def __len__(self) -> int:
        return len(self.uv)

    @staticmethod
    def empty() -> Keypoints:
        return Keypoints(np.zeros((0, 2)), np.zeros((0, DESCRIPTOR_SIZE), np.float32),
                         np.zeros(0))

    def subset(self, index: np.ndarray) -> Keypoints:
        return Keypoints(self.uv[index], self.desc[index], self.scale[index])


class FeatureDetector:
    """SIFT detection and description; one instance is reused for every image."""

    def __init__(self, params: SiftParameters | None = None) -> None:
        self.params = params or SiftParameters()
        p = self.params
        self._sift = cv2.SIFT.create(nfeatures=p.n_features, nOctaveLayers=p.n_octave_layers,
                                     contrastThreshold=p.contrast_threshold,
                                     edgeThreshold=p.edge_threshold, sigma=p.sigma)

    def detect(self, image: np.ndarray, roi: np.ndarray | None = None) -> Keypoints:
        """Keypoints of an RGB (H, W, 3) or grey (H, W) uint8 image.

        ``roi``: optional (H, W) bool mask; keypoints are detected only inside it. Each
        connected region is processed on its own crop (its bounding box grown by
        ``CROP_MARGIN_PX`` so that descriptors near the region's edge are unchanged; crops that
        would overlap are merged), which saves the pyramid of the pixels outside.
        """
        grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
        if roi is None:
            return self._detect_crop(grey, None, 0, 0)
        parts = []
        for x0, y0, x1, y1 in roi_boxes(roi, CROP_MARGIN_PX):
            mask = roi[y0:y1, x0:x1].astype(np.uint8) * 255
            parts.append(self._detect_crop(grey[y0:y1, x0:x1], mask, x0, y0))
        if not parts:
            return Keypoints.empty()
        return Keypoints(np.concatenate([k.uv for k in parts]),
                         np.concatenate([k.desc for k in parts]),
                         np.concatenate([k.scale for k in parts]))

    def _detect_crop(self, grey: np.ndarray, mask: np.ndarray | None, x0: int,
                     y0: int) -> Keypoints:
        kps, desc = self._sift.detectAndCompute(grey, mask)
        if desc is None or not kps:
            return Keypoints.empty()
        uv = np.asarray(cv2.KeyPoint.convert(kps), float).reshape(-1, 2) + (x0, y0)
        scale = np.array([k.size for k in kps], float)
        unit: np.ndarray = desc.astype(np.float32)
        unit /= np.maximum(np.linalg.norm(unit, axis=1, keepdims=True), 1e-9)
        return Keypoints(uv, unit, scale)


CROP_MARGIN_PX = 16


def roi_boxes(roi: np.ndarray, margin: int) -> list[tuple[int, int, int, int]]:
    """Bounding boxes (x0, y0, x1, y1) of the connected regions of ``roi``, grown by
    ``margin`` and clipped to the image; overlapping boxes are merged."""
    h, w = roi.shape
    u8 = roi.astype(np.uint8)
    # the regions lie inside the box of the nonzero pixels: label only that crop
    cx, cy, cw, ch = (int(t) for t in cv2.boundingRect(u8))
    if cw == 0 or ch == 0:
        return []
    n, _, stats, _ = cv2.connectedComponentsWithStats(u8[cy:cy + ch, cx:cx + cw],
                                                      connectivity=8)
    boxes = [[max(int(x) + cx - margin, 0), max(int(y) + cy - margin, 0),
              min(int(x + bw) + cx + margin, w), min(int(y + bh) + cy + margin, h)]
             for x, y, bw, bh, _ in stats[1:n]]
    return merge_overlapping(boxes)


def merge_overlapping(boxes: list[list[int]]) -> list[tuple[int, int, int, int]]:
    """Boxes [x0, y0, x1, y1] with every overlapping pair merged into their union, until none
    overlap; sorted."""
    boxes = [list(b) for b in boxes]
    merged = True
    while merged:
        merged = False
        for i in range(len(boxes)):
            for j in range(i + 1, len(boxes)):
                a, b = boxes[i], boxes[j]
                if a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]:
                    boxes[i] = [min(a[0], b[0]), min(a[1], b[1]), max(a[2], b[2]),
                                max(a[3], b[3])]
                    del boxes[j]
                    merged = True
                    break
            if merged:
                break
    return [(b[0], b[1], b[2], b[3]) for b in sorted(boxes)]


@dataclass(frozen=True)
class ColourRoi:
    """Where objects can be: pixels of a label hue (red or green) and enough saturation,
    grown by ``grow_px`` so that the texture's non-label shapes are inside too.

    Hues on OpenCV's 0..180 scale: red below ``red_hue_max`` or above ``180 - red_hue_max``,
    green in ``green_hue``; saturation and value on 0..255.
    """

    red_hue_max: int = 10
    green_hue: tuple[int, int] = (35, 90)
    min_saturation: int = 90
    min_value: int = 35
    grow_px: int = 10
    min_area_px: int = 12

    def mask(self, image: np.ndarray) -> np.ndarray:
        """(H, W) bool region of interest of an RGB image."""
        hsv = cv2.cvtColor(image, cv2.COLOR_RGB2HSV)
        s, v = self.min_saturation, self.min_value
        # inclusive bounds: red hue <= red_hue_max or >= 180 - red_hue_max, or a green hue
        m: np.ndarray = cv2.inRange(hsv, (0, s, v), (self.red_hue_max, 255, 255))
        m |= cv2.inRange(hsv, (180 - self.red_hue_max, s, v), (255, 255, 255))
        m |= cv2.inRange(hsv, (self.green_hue[0], s, v), (self.green_hue[1], 255, 255))
        out = np.zeros(m.shape, bool)
        # every step below only reaches grow_px + 1 pixels beyond the label pixels: it is done
        # on the crop of their bounding box grown by that much (outside it all stays zero)
        x, y, bw, bh = cv2.boundingRect(m)
        if bw == 0 or bh == 0:
            return out
        g = self.grow_px + 1
        x0, y0 = max(x - g, 0), max(y - g, 0)
        x1, y1 = min(x + bw + g, m.shape[1]), min(y + bh + g, m.shape[0])
        crop = cv2.morphologyEx(np.ascontiguousarray(m[y0:y1, x0:x1]), cv2.MORPH_OPEN,
                                np.ones((3, 3), np.uint8))
        n, lab, stats, _ = cv2.connectedComponentsWithStats(crop, connectivity=8)
        keep = stats[:, cv2.CC_STAT_AREA] >= self.min_area_px
        keep[0] = False  # the background
        if keep[1:n].all():
            crop = (crop != 0).astype(np.uint8)
        else:
            crop = keep.astype(np.uint8)[np.asarray(lab)]
        k = 2 * self.grow_px + 1
        crop = cv2.dilate(crop, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (k, k)))
        out[y0:y1, x0:x1] = crop != 0
        return out
