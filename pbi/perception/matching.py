"""Matching image keypoints to the enrolled models: approximate nearest neighbours, ratio test.

The database's descriptors are indexed once in a FLANN forest of randomised k-d trees
(approximate nearest neighbours, Muja & Lowe 2009). Each keypoint of an image queries its k
nearest database descriptors. The best one, d_1 (object o, model point p), is accepted when

    d_1 < ratio * d_2,

Lowe's ratio test, where d_2 is the distance of the nearest neighbour that is *not the same
physical feature*: one from another object, or from the same object but more than
``same_point_m`` away from p on its surface. (The sample views overlap, so each surface feature
is enrolled several times; those near-copies must not count as competitors, but every other
object's features must, which is what keeps two objects of one colour apart.) When all k
neighbours are copies of the best feature, d_2 is taken as the k-th distance.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from pbi.perception.features import Keypoints
from pbi.perception.models import ModelDatabase


@dataclass(frozen=True)
class MatchParameters:
    ratio: float = 0.85
    k: int = 8
    same_point_m: float = 0.008
    trees: int = 4
    checks: int = 32
    seed: int = 0


@dataclass(frozen=True)
class ImageMatches:
    """Accepted matches of one image: ``kp`` keypoint indices (M,), ``entry`` database rows
    (M,), ``owner`` object indices (M,), ``distance`` descriptor distances (M,)."""

    kp: np.ndarray
    entry: np.ndarray
    owner: np.ndarray
    distance: np.ndarray

    def of_object(self, owner: int) -> np.ndarray:
        """Positions (into these arrays) of the matches to one object."""
        return np.nonzero(self.owner == owner)[0]


class DescriptorIndex:
    """A FLANN index over a database's descriptors, built once and queried per image."""

    def __init__(self, db: ModelDatabase, params: MatchParameters | None = None):
        self.db = db
        self.params = params or MatchParameters()
        p = self.params
        self._flann = cv2.FlannBasedMatcher({"algorithm": 1, "trees": p.trees},
                                            {"checks": p.checks})
        cv2.setRNGSeed(self.params.seed)  # FLANN draws its random trees from this generator
        self._flann.add([db.desc])
        self._flann.train()

    def match(self, kp: Keypoints) -> ImageMatches:
        p, db = self.params, self.db
        n = len(kp)
        k = min(p.k, len(db.desc))
        if n == 0 or k < 2:
            z = np.zeros(0, int)
            return ImageMatches(z, z, z, np.zeros(0))
        raw = self._flann.knnMatch(kp.desc, k=k)
        idx = np.full((n, k), -1, int)
        dist = np.full((n, k), np.inf)
        for i, row in enumerate(raw):
            for j, m in enumerate(row):
                idx[i, j] = m.trainIdx
                dist[i, j] = m.distance
        valid = idx[:, 0] >= 0
        best = np.where(valid, idx[:, 0], 0)
        own = db.owner[np.where(idx >= 0, idx, 0)]
        pts = db.points[np.where(idx >= 0, idx, 0)]
        other = (own != own[:, :1]) | (np.linalg.norm(pts - pts[:, :1], axis=2) > p.same_point_m)
        other &= idx >= 0
        other[:, 0] = False
        has = other.any(1)
        first = np.argmax(other, axis=1)
        d2 = np.where(has, dist[np.arange(n), first], dist[:, -1])
        ok = valid & (dist[:, 0] < p.ratio * d2)
        kps = np.nonzero(ok)[0]
        return ImageMatches(kps, best[kps], db.owner[best[kps]], dist[kps, 0])
