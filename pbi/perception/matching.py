"""Matching image keypoints to the enrolled models: approximate nearest neighbours, ratio test.

The database's descriptors are indexed once in a FLANN forest of randomised k-d trees
(approximate nearest neighbours, Muja & Lowe 2009). Each keypoint of an image queries its k
nearest database descriptors; the keypoints of several images (a stereo pair's two) query the
index in one call (:meth:`DescriptorIndex.match_many`), each keypoint on its own. The best
one, d_1 (object o, model point p), is accepted when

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

    def __init__(self, db: ModelDatabase, params: MatchParameters | None = None) -> None:
        self.db = db
        self.params = params or MatchParameters()
        p = self.params
        cv2.setRNGSeed(p.seed)  # FLANN draws its random trees from this generator
        self._flann = (cv2.flann.Index(np.ascontiguousarray(db.desc, np.float32),
                                       {"algorithm": 1, "trees": p.trees})
                       if len(db.desc) else None)

    def match(self, kp: Keypoints) -> ImageMatches:
        """The accepted matches of one image's keypoints."""
        return self.match_many([kp])[0]

    def match_many(self, images: list[Keypoints]) -> list[ImageMatches]:
        """The accepted matches of each image's keypoints, from one query of the index."""
        p, db = self.params, self.db
        k = min(p.k, len(db.desc))
        sizes = [len(kp) for kp in images]
        n = sum(sizes)
        if n == 0 or k < 2:
            z = np.zeros(0, int)
            return [ImageMatches(z, z, z, np.zeros(0)) for _ in images]
        assert self._flann is not None  # an empty database has k = 0, returned above
        desc = np.ascontiguousarray(np.concatenate([kp.desc for kp in images]), np.float32)
        idx, sq = self._flann.knnSearch(desc, k, params={"checks": p.checks})
        idx = np.asarray(idx, int).reshape(n, k)
        dist = np.sqrt(np.maximum(np.asarray(sq, float).reshape(n, k), 0.0))  # FLANN: L2^2
        dist[idx < 0] = np.inf
        valid = idx[:, 0] >= 0
        safe = np.where(idx >= 0, idx, 0)
        best = safe[:, 0]
        own = db.owner[safe]
        pts = db.points[safe]
        other = (own != own[:, :1]) | (np.linalg.norm(pts - pts[:, :1], axis=2) > p.same_point_m)
        other &= idx >= 0
        other[:, 0] = False
        has = other.any(1)
        first = np.argmax(other, axis=1)
        d2 = np.where(has, dist[np.arange(n), first], dist[:, -1])
        ok = valid & (dist[:, 0] < p.ratio * d2)
        out, start = [], 0
        for size in sizes:
            kps = np.nonzero(ok[start:start + size])[0]
            rows = kps + start
            out.append(ImageMatches(kps, best[rows], db.owner[best[rows]], dist[rows, 0]))
            start += size
        return out
