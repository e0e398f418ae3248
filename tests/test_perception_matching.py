"""The ratio test against the database: copies of one feature do not compete, other objects do."""

import numpy as np

from pbi.perception.features import Keypoints
from pbi.perception.matching import DescriptorIndex, MatchParameters
from pbi.perception.models import ModelDatabase
from pbi.robot.objects import ObjectSpec

A = ObjectSpec("a", "big", "red", 1, 0.034, 0.1)
B = ObjectSpec("b", "big", "red", 2, 0.034, 0.1)


def unit(v):
    v = np.asarray(v, np.float32)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def make_db(rng, extra_b=None):
    base = unit(rng.random((20, 128)))
    desc = [base, unit(base + 0.02 * rng.random((20, 128)))]  # a second view of a's features
    owner = [np.zeros(20, int), np.zeros(20, int)]
    pts = rng.uniform(-0.03, 0.03, (20, 3))
    points = [pts, pts + 0.001]  # the same surface points (within 8 mm)
    if extra_b is not None:
        desc.append(unit(extra_b))
        owner.append(np.ones(len(extra_b), int))
        points.append(np.zeros((len(extra_b), 3)))
    desc = np.concatenate(desc).astype(np.float32)
    return ModelDatabase((A, B), desc, np.concatenate(owner), np.concatenate(points),
                         np.zeros(len(desc), int), {}), base


def keypoints(desc):
    return Keypoints(np.zeros((len(desc), 2)), unit(desc), np.ones(len(desc)))


def test_copies_of_the_same_feature_do_not_block_a_match():
    rng = np.random.default_rng(0)
    db, base = make_db(rng, extra_b=rng.random((20, 128)))
    m = DescriptorIndex(db, MatchParameters(checks=256)).match(keypoints(base[:5]))
    assert sorted(m.kp.tolist()) == [0, 1, 2, 3, 4]
    assert np.all(m.owner == 0)


def test_near_identical_feature_of_another_object_blocks_the_match():
    rng = np.random.default_rng(1)
    _, base = make_db(np.random.default_rng(1))
    twin = base[:1] + 0.005 * np.random.default_rng(9).random((1, 128))  # b's copy of a's 0
    others = np.random.default_rng(7).random((19, 128))
    db, base = make_db(rng, extra_b=np.concatenate([twin, others]))
    query = base[:3].copy()
    query[0] += 0.05 * np.random.default_rng(5).random(128)  # as far from a's 0 as from b's
    m = DescriptorIndex(db, MatchParameters(checks=256)).match(keypoints(query))
    assert 0 not in m.kp.tolist()  # ambiguous between a and b: rejected
    assert {1, 2} <= set(m.kp.tolist())


def test_empty_image_gives_no_matches():
    db, _ = make_db(np.random.default_rng(2))
    m = DescriptorIndex(db).match(Keypoints.empty())
    assert len(m.kp) == 0


def _reference_matches(db, kp, p):
    """The ratio test by exhaustive nearest neighbours, for comparison with FLANN's."""
    d = np.linalg.norm(kp.desc[:, None, :] - db.desc[None], axis=2)
    order = np.argsort(d, axis=1, kind="stable")[:, :p.k]
    out = []
    for i, row in enumerate(order):
        best = row[0]
        d2 = d[i, row[-1]]
        for j in row[1:]:
            if (db.owner[j] != db.owner[best]
                    or np.linalg.norm(db.points[j] - db.points[best]) > p.same_point_m):
                d2 = d[i, j]
                break
        if d[i, best] < p.ratio * d2:
            out.append((i, best, db.owner[best], d[i, best]))
    return out


def test_one_query_for_both_images_equals_each_image_alone_and_exhaustive_search():
    rng = np.random.default_rng(3)
    db, base = make_db(rng, extra_b=rng.random((30, 128)))
    p = MatchParameters(checks=1000)  # more checks than descriptors: FLANN searches them all
    index = DescriptorIndex(db, p)
    left = keypoints(np.concatenate([base[:6] + 0.01 * rng.random((6, 128)),
                                     rng.random((4, 128))]))
    right = keypoints(base[3:12] + 0.01 * rng.random((9, 128)))
    both = index.match_many([left, right, Keypoints.empty()])
    assert len(both[2].kp) == 0
    for kp, m in zip((left, right), both[:2], strict=True):
        alone = index.match(kp)
        for field in ("kp", "entry", "owner", "distance"):
            np.testing.assert_array_equal(getattr(m, field), getattr(alone, field))
        ref = _reference_matches(db, kp, p)
        assert len(ref) > 3
        assert m.kp.tolist() == [r[0] for r in ref]
        assert m.owner.tolist() == [r[2] for r in ref]
        np.testing.assert_allclose(m.distance, [r[3] for r in ref], rtol=1e-5)
