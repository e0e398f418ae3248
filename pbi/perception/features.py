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

    def __init__(self, params: SiftParameters | None = None):
        self.params = params or SiftParameters()
        p = self.params
        self._sift = cv2.SIFT_create(nfeatures=p.n_features, nOctaveLayers=p.n_octave_layers,
                                     contrastThreshold=p.contrast_threshold,
                                     edgeThreshold=p.edge_threshold, sigma=p.sigma)

    def detect(self, image: np.ndarray, roi: np.ndarray | None = None) -> Keypoints:
        """Keypoints of an RGB (H, W, 3) or grey (H, W) uint8 image.

        ``roi``: optional (H, W) bool mask; keypoints are detected only inside it, on the crop
        to its bounding box (with a margin so that descriptors near the edge are unchanged).
        """
        grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)
        x0 = y0 = 0
        mask = None
        if roi is not None:
            ys, xs = np.nonzero(roi)
            if len(xs) == 0:
                return Keypoints.empty()
            margin = 16
            h, w = grey.shape
            x0, x1 = max(int(xs.min()) - margin, 0), min(int(xs.max()) + margin + 1, w)
            y0, y1 = max(int(ys.min()) - margin, 0), min(int(ys.max()) + margin + 1, h)
            grey = grey[y0:y1, x0:x1]
            mask = roi[y0:y1, x0:x1].astype(np.uint8) * 255
        kps, desc = self._sift.detectAndCompute(grey, mask)
        if desc is None or not kps:
            return Keypoints.empty()
        uv = np.array([k.pt for k in kps], float) + (x0, y0)
        scale = np.array([k.size for k in kps], float)
        desc = desc.astype(np.float32)
        desc /= np.maximum(np.linalg.norm(desc, axis=1, keepdims=True), 1e-9)
        return Keypoints(uv, desc, scale)
