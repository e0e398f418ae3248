"""One stereo pair in, identified objects with 3-D poses out.

``StereoPerception.perceive(frame)`` detects SIFT keypoints once in each image, matches all of
them against every enrolled object at once (:mod:`pbi.perception.matching`), localises each
object that has at least as many matches as it needs stereo pairs
(:mod:`pbi.perception.localisation`) and resolves conflicting
estimates. Objects of the database without an estimate are listed as not seen: nothing is ever
invented for them.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import cv2
import numpy as np

from pbi.errors import InputError
from pbi.perception.features import ColourRoi, FeatureDetector, Keypoints, SiftParameters
from pbi.perception.localisation import (
    LocalisationParameters,
    ObjectEstimate,
    StereoLocaliser,
    resolve_conflicts,
)
from pbi.perception.matching import DescriptorIndex, ImageMatches, MatchParameters
from pbi.perception.models import ModelDatabase
from pbi.robot.interface import StereoCalibration, StereoFrame

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PerceptionParameters:
    sift: SiftParameters = field(default_factory=SiftParameters)
    matching: MatchParameters = field(default_factory=MatchParameters)
    localisation: LocalisationParameters = field(default_factory=LocalisationParameters)
    threads: int = 2  # OpenCV worker threads
    roi: ColourRoi | None = field(default_factory=ColourRoi)  # None: the whole image


@dataclass(frozen=True)
class Percept:
    """What one stereo pair showed: ``estimates`` of the seen objects (database order),
    ``not_seen`` the other enrolled ids, and the keypoints and matches (for overlays)."""

    time_s: float
    estimates: tuple[ObjectEstimate, ...]
    not_seen: tuple[str, ...]
    left_keypoints: Keypoints
    right_keypoints: Keypoints
    left_matches: ImageMatches
    right_matches: ImageMatches
    seconds: float

    def estimate(self, object_id: str) -> ObjectEstimate | None:
        for e in self.estimates:
            if e.id == object_id:
                return e
        return None

    @property
    def seen(self) -> tuple[str, ...]:
        return tuple(e.id for e in self.estimates)


class StereoPerception:
    """Identification and localisation of the enrolled objects in stereo frames."""

    def __init__(self, db: ModelDatabase, params: PerceptionParameters | None = None) -> None:
        self.db = db
        self.params = params or PerceptionParameters()
        cv2.setNumThreads(self.params.threads)
        sift = db.settings.get("sift")
        try:  # images are described exactly as the database's sample views were
            sp = SiftParameters(**sift) if isinstance(sift, dict) else self.params.sift
        except TypeError as exc:
            raise InputError("vision database: meta.settings.sift",
                             f"unknown SIFT settings: {exc}") from None
        self.detector = FeatureDetector(sp)
        self.index = DescriptorIndex(db, self.params.matching)
        self._localisers: dict[bytes, StereoLocaliser] = {}

    def _localiser(self, cal: StereoCalibration) -> StereoLocaliser:
        key = np.concatenate([cal.left.P.ravel(), cal.right.P.ravel()]).tobytes()
        loc = self._localisers.get(key)
        if loc is None:
            loc = StereoLocaliser(self.db, cal, self.params.localisation)
            self._localisers[key] = loc
        return loc

    def perceive(self, frame: StereoFrame) -> Percept:
        t0 = time.perf_counter()
        loc = self._localiser(frame.calibration)
        roi = self.params.roi
        grey_l = cv2.cvtColor(frame.left, cv2.COLOR_RGB2GRAY)
        grey_r = cv2.cvtColor(frame.right, cv2.COLOR_RGB2GRAY)
        kp_l = self.detector.detect(grey_l, roi.mask(frame.left) if roi else None)
        kp_r = self.detector.detect(grey_r, roi.mask(frame.right) if roi else None)
        m_l, m_r = self.index.match_many([kp_l, kp_r])
        # every stereo pair of an object starts from one of its matches: an object with fewer
        # matches in both images together than localisation needs pairs cannot be seen, and
        # its keypoints need no partners (each keypoint's partner is found on its own)
        n = len(self.db.objects)
        matches = np.bincount(m_l.owner, minlength=n) + np.bincount(m_r.owner, minlength=n)
        viable = matches >= loc.min_pairs
        partner_r = loc.partners(kp_l, kp_r, grey_l, grey_r,
                                 np.unique(m_l.kp[viable[m_l.owner]]), True)
        partner_l = loc.partners(kp_r, kp_l, grey_r, grey_l,
                                 np.unique(m_r.kp[viable[m_r.owner]]), False)
        candidates = np.nonzero(viable)[0]
        estimates = []
        for owner in candidates:
            e = loc.localise(kp_l, kp_r, m_l, m_r, int(owner), partner_r, partner_l)
            if e is not None:
                estimates.append(e)
        estimates = resolve_conflicts(estimates, self.db)
        seen = {e.id for e in estimates}
        not_seen = tuple(i for i in self.db.ids if i not in seen)
        dt = time.perf_counter() - t0
        log.debug("perceived %d objects (%d/%d keypoints) in %.1f ms", len(estimates),
                  len(kp_l), len(kp_r), dt * 1e3)
        return Percept(frame.time_s, tuple(estimates), not_seen, kp_l, kp_r, m_l, m_r, dt)
