"""Stereo geometry of the localisation: rays, epipolar constraint, triangulation, pose fits."""

import math

import cv2
import numpy as np
import pytest

from pbi.perception.enrollment import ray_cylinder
from pbi.perception.localisation import (
    StereoLocaliser,
    _rz,
    fundamental_matrix,
    is_rectified,
)
from pbi.perception.models import ModelDatabase
from pbi.robot.interface import CameraCalibration, StereoCalibration
from pbi.robot.objects import ObjectSpec

SPEC = ObjectSpec("a", "big", "red", 1, 0.034, 0.10)


def rig(baseline=0.12):
    """A rectified rig looking down at the table from (0.2, 0.6, 0.6) (OpenCV conventions)."""
    K = np.array([[500.0, 0, 255.5], [0, 500.0, 191.5], [0, 0, 1]])
    c = np.array([0.2, 0.6, 0.6])
    f = np.array([0.55, 0.0, 0.05]) - c
    f /= np.linalg.norm(f)
    x = np.cross(f, [0, 0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(f, x)  # image y points down
    R = np.stack([x, y, f])
    cl, cr = c - x * baseline / 2, c + x * baseline / 2
    left = CameraCalibration(512, 384, K, R, -R @ cl)
    right = CameraCalibration(512, 384, K, R, -R @ cr)
    return StereoCalibration(left, right, baseline)


def localiser(cal=None):
    db = ModelDatabase((SPEC,), np.zeros((0, 128), np.float32), np.zeros(0, int),
                       np.zeros((0, 3)), np.zeros(0, int), {})
    return StereoLocaliser(db, cal or rig())


def surface_points(n, seed=0):
    """Points on the side and top of SPEC (object frame)."""
    rng = np.random.default_rng(seed)
    a = rng.uniform(-1.2, 1.2, n) + 2.6  # the side facing the rig
    z = rng.uniform(-0.045, 0.045, n)
    return np.c_[SPEC.radius_m * np.cos(a), SPEC.radius_m * np.sin(a), z]


def test_ray_cylinder_hand_computed_hits():
    o = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.2], [0.5, 0.5, 0.5]])
    d = np.array([[-1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    hit, p, n = ray_cylinder(o, d, 0.1, 0.2)
    assert hit.tolist() == [True, True, False, False]
    assert np.allclose(p[0], [0.1, 0, 0]) and np.allclose(n[0], [1, 0, 0])
    assert np.allclose(p[1], [0, 0, 0.1]) and np.allclose(n[1], [0, 0, 1])


def test_ray_cylinder_oblique_side_hit():
    # from (1, 0.05, 0) toward -x: meets x^2 + y^2 = 0.01 at x = sqrt(0.01 - 0.0025)
    hit, p, _ = ray_cylinder(np.array([[1.0, 0.05, 0.0]]), np.array([[-1.0, 0, 0]]), 0.1, 0.2)
    assert hit[0] and p[0, 0] == pytest.approx(math.sqrt(0.0075))


def test_epipolar_constraint_and_rectification():
    cal = rig()
    assert is_rectified(cal)
    F = fundamental_matrix(cal)
    X = np.array([[0.5, 0.0, 0.05], [0.7, -0.3, 0.2], [0.4, 0.2, 0.0]])
    xl = np.c_[cal.left.project(X), np.ones(3)]
    xr = np.c_[cal.right.project(X), np.ones(3)]
    assert np.allclose(np.einsum("ij,jk,ik->i", xr, F, xl), 0, atol=1e-9)
    assert np.allclose(xl[:, 1], xr[:, 1])  # rectified: same rows
    assert np.all(xl[:, 0] > xr[:, 0])  # positive disparity


def test_rectified_triangulation_and_raw_point():
    cal = rig()
    loc = localiser(cal)
    X = np.array([[0.5, 0.0, 0.05], [0.7, -0.3, 0.2]])
    uvl, uvr = cal.left.project(X), cal.right.project(X)
    assert np.allclose(loc.triangulate(uvl, uvr), X, atol=1e-9)
    # one point: the mean-disparity point is the point itself
    assert np.allclose(loc.raw_point(uvl[:1], uvr[:1]), X[0], atol=1e-9)


def test_upright_fit_recovers_yaw_and_centre():
    loc = localiser()
    P = surface_points(12)
    c, psi = np.array([0.55, -0.1, 0.05]), 0.7
    X = P @ _rz(psi).T + c
    psi_hat, c_hat = loc.fit_upright(X, P)
    assert psi_hat == pytest.approx(psi, abs=1e-9)
    assert np.allclose(c_hat, c, atol=1e-9)


def test_ransac_rejects_outliers_and_refine_reaches_true_pose():
    cal = rig()
    loc = localiser(cal)
    P = surface_points(15, seed=1)
    tilt = np.array([[1, 0, 0], [0, math.cos(0.08), -math.sin(0.08)],
                     [0, math.sin(0.08), math.cos(0.08)]])
    R, c = _rz(-0.4) @ tilt, np.array([0.6, 0.1, 0.12])
    X = P @ R.T + c
    uvl, uvr = cal.left.project(X), cal.right.project(X)
    uvl[[2, 7]] += [[9.0, 4.0], [-12.0, 0.0]]  # two wrong matches
    Xt = loc.triangulate(uvl, uvr)
    good = loc.ransac_upright(Xt, P, uvl, uvr)
    assert not good[2] and not good[7] and good.sum() >= 11
    psi, c0 = loc.fit_upright(Xt[good], P[good])
    R_hat, c_hat = loc.fit_pose(_rz(psi), c0, P[good], uvl[good], uvr[good])
    assert np.allclose(c_hat, c, atol=1e-6)
    assert np.allclose(R_hat, R, atol=1e-6)  # a clear tilt is recovered: the axis is R e_z


def test_small_noisy_tilt_evidence_keeps_the_object_upright():
    cal = rig()
    loc = localiser(cal)
    P = surface_points(10, seed=3)
    c = np.array([0.6, 0.1, 0.05])
    X = P @ _rz(0.3).T + c
    rng = np.random.default_rng(4)
    uvl = cal.left.project(X) + rng.normal(0, 0.3, (10, 2))
    uvr = cal.right.project(X) + rng.normal(0, 0.3, (10, 2))
    uvr[:, 1] = uvl[:, 1]
    psi, c0 = loc.fit_upright(loc.triangulate(uvl, uvr), P)
    R_free, _ = loc.refine(_rz(psi), c0, P, uvl, uvr)
    R_hat, c_hat = loc.fit_pose(_rz(psi), c0, P, uvl, uvr)
    assert R_free[2, 2] < 1 - 1e-6  # the free fit tilts a little to fit the noise
    assert R_hat[2, 2] == pytest.approx(1.0)
    assert np.linalg.norm(c_hat - c) < 0.004


def test_analytic_jacobian_equals_finite_differences():
    cal = rig()
    loc = localiser(cal)
    P = surface_points(6, seed=5)
    R = _rz(0.7) @ np.array([[1, 0, 0], [0, math.cos(0.2), -math.sin(0.2)],
                             [0, math.sin(0.2), math.cos(0.2)]])
    c = np.array([0.55, 0.05, 0.1])
    uvl, uvr = np.zeros((6, 2)), np.zeros((6, 2))
    J = loc.jacobian(R, c, P)
    r0 = loc._residuals(R, c, P, uvl, uvr).ravel()
    eps = 1e-7
    for j in range(6):
        dw, dc = np.zeros(3), np.zeros(3)
        (dw if j < 3 else dc)[j % 3] = eps
        Rd, _ = cv2.Rodrigues(dw.reshape(3, 1))
        fd = (loc._residuals(Rd @ R, c + dc, P, uvl, uvr).ravel() - r0) / eps
        np.testing.assert_allclose(J[:, j], fd, rtol=1e-4, atol=1e-3)


def test_ransac_inliers_are_those_reprojecting_within_the_threshold_under_the_best_pair():
    """The vectorised hypotheses against a direct count: each pair (i, j) gives an upright
    pose, and the inlier set returned is that of a pose with the most pairs reprojecting
    within ``outlier_px`` in both eyes."""
    cal = rig()
    loc = localiser(cal)
    P = surface_points(12, seed=6)
    c = np.array([0.6, 0.05, 0.05])
    X = P @ _rz(-0.2).T + c
    uvl, uvr = cal.left.project(X), cal.right.project(X)
    rng = np.random.default_rng(8)
    uvl[[1, 5, 9]] += rng.normal(0, 6.0, (3, 2))
    Xt = loc.triangulate(uvl, uvr)
    got = loc.ransac_upright(Xt, P, uvl, uvr)
    best = 0
    for i in range(12):
        for j in range(i + 1, 12):
            dX, dP = Xt[j] - Xt[i], P[j] - P[i]
            psi = math.atan2(dX[1], dX[0]) - math.atan2(dP[1], dP[0])
            cc = (Xt[i] + Xt[j]) / 2 - _rz(psi) @ (P[i] + P[j]) / 2
            W = P @ _rz(psi).T + cc
            err = np.maximum(np.linalg.norm(cal.left.project(W) - uvl, axis=1),
                             np.linalg.norm(cal.right.project(W) - uvr, axis=1))
            best = max(best, int((err <= loc.params.outlier_px).sum()))
    assert got.sum() == best and not got[[1, 5, 9]].any()


def test_a_keypoints_partner_does_not_depend_on_which_others_are_searched():
    """What lets perception skip the keypoints of objects with too few matches: the partner of
    each keypoint is the same whether the others are searched too or not."""
    from pbi.perception.features import Keypoints

    cal = rig()
    loc = localiser(cal)
    rng = np.random.default_rng(11)
    grey_l = rng.integers(0, 255, (384, 512), dtype=np.uint8)
    shift = 40  # the right image: the left one moved 40 px (a disparity in the depth range)
    grey_r = np.roll(grey_l, -shift, axis=1)
    uv_l = np.c_[rng.uniform(80, 500, 30), rng.uniform(20, 360, 30)]
    desc = rng.random((30, 128)).astype(np.float32)
    desc /= np.linalg.norm(desc, axis=1, keepdims=True)
    kp_l = Keypoints(uv_l, desc, np.ones(30))
    keep = np.arange(0, 30, 2)
    kp_r = Keypoints(uv_l[keep] - [shift, 0.0], desc[keep], np.ones(len(keep)))
    everyone = loc.partners(kp_l, kp_r, grey_l, grey_r, np.arange(30), True)
    some = np.array([1, 2, 5, 8, 13, 20])
    part = loc.partners(kp_l, kp_r, grey_l, grey_r, some, True)
    np.testing.assert_array_equal(part[some], everyone[some])
    assert np.isnan(np.delete(part, some, axis=0)).all()
    assert np.isfinite(everyone[some]).all()  # found: by descriptor (even) or correlation (odd)


def test_textured_patches_are_those_inside_with_a_grey_std_of_at_least_3():
    """The correlation search's screen of its patches, against its definition point by point:
    inside the image with a row to spare, and ``float(patch.std()) >= 3``."""
    from pbi.perception.localisation import StereoLocaliser

    rng = np.random.default_rng(12)
    grey = np.full((60, 80), 100, np.uint8)
    for y in range(0, 60, 10):  # patches of low contrast: standard deviations around 3
        for x in range(0, 80, 10):
            grey[y:y + 10, x:x + 10] = 100 + rng.integers(0, int(rng.integers(1, 13)), (10, 10))
    uv = np.c_[rng.uniform(-3, 83, 400), rng.uniform(-3, 63, 400)]
    uv[:8] = [[4.5, 6.5], [5.5, 6.0], [74.49, 53.5], [74.5, 53.5], [5.0, 5.5], [5.0, 6.5],
              [30.2, 53.5], [30.2, 54.5]]  # at the borders, rounding half to even
    for h in (1, 2, 5):
        expected = []
        for i, (u, v) in enumerate(uv):
            ui, vi = int(round(u)), int(round(v))
            if not (h <= ui < 80 - h and h + 1 <= vi < 60 - h - 1):
                continue
            if float(grey[vi - h:vi + h + 1, ui - h:ui + h + 1].std()) >= 3.0:
                expected.append(i)
        got = StereoLocaliser._textured(grey, uv, h)
        assert got.tolist() == expected
        assert 0 < len(expected) < 400
    assert len(StereoLocaliser._textured(grey, np.zeros((0, 2)), 5)) == 0


def test_ransac_with_the_eyes_rows_shared_equals_the_per_eye_computation():
    """A rig whose eyes differ only in the u offset (t_r = t_l - (b, 0, 0)) takes the shortcut
    that computes v and depth once; its inliers equal those of the per-eye computation."""
    base = rig()
    l = base.left
    right = CameraCalibration(512, 384, l.K, l.R, l.t - np.array([0.12, 0.0, 0.0]))
    cal = StereoCalibration(l, right, 0.12)
    loc = localiser(cal)
    rng = np.random.default_rng(21)
    for seed in range(5):
        P = surface_points(25, seed=seed)
        X = P @ _rz(0.3 * seed).T + np.array([0.6, 0.05, 0.05])
        uvl, uvr = cal.left.project(X), cal.right.project(X)
        uvl[rng.choice(25, 6, replace=False)] += rng.normal(0, 4.0, (6, 2))
        Xt = loc.triangulate(uvl, uvr)
        assert loc._shared_rows
        fast = loc.ransac_upright(Xt, P, uvl, uvr)
        loc._shared_rows = False
        slow = loc.ransac_upright(Xt, P, uvl, uvr)
        loc._shared_rows = True
        np.testing.assert_array_equal(fast, slow)
        assert 0 < fast.sum() < 25


def test_pose_hypotheses_come_from_all_pairs_when_the_homographys_consensus_holds_no_pose():
    """Pairs of another surface (a plane) outnumber the object's: the left-right homography's
    consensus is theirs, holds no rigid pose, and the object's pairs are found among all."""
    cal = rig()
    loc = localiser(cal)
    P = surface_points(5, seed=12)
    c = np.array([0.6, 0.1, 0.05])
    X = P @ _rz(0.5).T + c
    rng = np.random.default_rng(13)
    # nine wrong matches on a wall (x = 0.9) behind the object, with model points of it
    Y = np.c_[np.full(9, 0.9), rng.uniform(-0.3, 0.0, 9), rng.uniform(0.1, 0.3, 9)]
    uvl = np.r_[cal.left.project(X), cal.left.project(Y)]
    uvr = np.r_[cal.right.project(X), cal.right.project(Y)]
    Pt = np.r_[P, surface_points(9, seed=14)]
    keep, good = loc.rigid_pairs(uvl, uvr, Pt)
    assert good[:5].all() and not good[5:].any()
    assert np.array_equal(keep, good)
    psi, c0 = loc.fit_upright(loc.triangulate(uvl[good], uvr[good]), Pt[good])
    _, c_hat = loc.fit_pose(_rz(psi), c0, Pt[good], uvl[good], uvr[good])
    assert np.allclose(c_hat, c, atol=1e-6)
    # without the other surface the pose's inliers are drawn from the homography's
    keep, good = loc.rigid_pairs(uvl[:5], uvr[:5], P)
    assert good.sum() >= loc.params.min_inliers and not (good & ~keep).any()


def test_a_lying_cylinder_is_found_by_the_rigid_hypotheses_and_refined_to_its_pose():
    """SPEC lying on the table, its axis at yaw 1.1: pairs on its side fit no upright pose;
    Kabsch's rotation from three pairs finds the lying pose with two wrong matches left out,
    lying_start takes it, and the refinement reaches the true pose."""
    cal = rig()
    loc = localiser(cal)
    rng = np.random.default_rng(3)
    a = rng.uniform(-1.3, 1.3, 18) + math.pi / 2  # the side facing up and toward the rig
    P = np.c_[SPEC.radius_m * np.cos(a), SPEC.radius_m * np.sin(a), rng.uniform(-0.045, 0.045, 18)]
    side = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # object z -> world x
    R, c = _rz(1.1) @ side, np.array([0.55, 0.05, SPEC.radius_m])
    X = P @ R.T + c
    uvl, uvr = cal.left.project(X), cal.right.project(X)
    uvl[[4, 11]] += [[10.0, 3.0], [-8.0, 0.0]]  # two wrong matches
    mask, R0, c0 = loc.ransac_rigid(loc.triangulate(uvl, uvr), P, uvl, uvr)
    assert not mask[4] and not mask[11] and mask.sum() == 16
    assert abs(float(R0[:, 2] @ R[:, 2])) > 0.999
    upright = loc.ransac_upright(loc.triangulate(uvl, uvr), P, uvl, uvr)
    start = loc.lying_start(uvl, uvr, P, upright, 0)
    assert start is not None and start[0].tolist() == mask.tolist()
    R_hat, c_hat = loc.fit_pose(start[1], start[2], P[mask], uvl[mask], uvr[mask])
    assert np.allclose(c_hat, c, atol=1e-6) and np.allclose(R_hat, R, atol=1e-6)
    # an upright object's pairs: the upright pose explains them, no rigid start is sought
    Ru, cu = _rz(0.3), np.array([0.55, 0.05, 0.05])
    Xu = surface_points(15, seed=2) @ Ru.T + cu
    uvl, uvr = cal.left.project(Xu), cal.right.project(Xu)
    Pu = surface_points(15, seed=2)
    good = loc.ransac_upright(loc.triangulate(uvl, uvr), Pu, uvl, uvr)
    assert good.all() and loc.lying_start(uvl, uvr, Pu, good, 0) is None
