"""Fusion of the frames of one view."""

import numpy as np
import pytest

from pbi.perception.features import Keypoints
from pbi.perception.fusion import fuse
from pbi.perception.localisation import ObjectEstimate
from pbi.perception.matching import ImageMatches
from pbi.perception.perceiver import Percept


def est(oid, pos, conf, axis=(0, 0, 1), std=0.002, presence=0.99):
    z = np.zeros((0, 2))
    return ObjectEstimate(oid, np.array(pos, float), np.array(axis, float), 0.0, conf, 8, 0.3,
                          np.array(pos, float), z, z, np.eye(3) * std ** 2, 0.01, presence)


def percept(t, estimates):
    e = np.zeros(0, int)
    m = ImageMatches(e, e, e, np.zeros(0))
    return Percept(t, tuple(estimates), (), Keypoints.empty(), Keypoints.empty(), m, m, 0.0)


def test_fuse_weights_by_confidence_and_combines_confidences():
    f = fuse([percept(0.0, [est("a", [0, 0, 0], 0.6), est("b", [1, 1, 1], 0.5)]),
              percept(0.33, [est("a", [0.01, 0, 0], 0.2, axis=(0, 0, -1))])])
    a, b = f
    assert (a.id, b.id) == ("a", "b")
    assert a.position[0] == pytest.approx(0.01 * 0.2 / 0.8)
    assert a.confidence == pytest.approx(1 - 0.4 * 0.8)
    assert a.frames == 2 and a.last_seen_s == pytest.approx(0.33)
    assert np.allclose(a.axis, [0, 0, 1])  # axes have no sign
    assert b.frames == 1 and b.last_seen_s == 0.0


def test_frames_of_one_view_do_not_shrink_the_covariance():
    f = fuse([percept(0.0, [est("a", [0, 0, 0], 0.6, std=0.003, presence=0.9)]),
              percept(0.33, [est("a", [0, 0, 0], 0.6, std=0.002, presence=0.99)])])
    assert f[0].position_cov[0, 0] == pytest.approx(0.002 ** 2)  # the better frame's
    assert f[0].presence == pytest.approx(0.99)
