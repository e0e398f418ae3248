"""Identification and 3-D localisation of each enrolled object from one stereo pair.

For an object o, let A be the left keypoints whose descriptors matched o's model and B the
right ones (:mod:`pbi.perception.matching`). Steps (the paper's Section IV-D, then a geometric
correction):

1. **Stereo pairs.** Each keypoint of A is matched to the right image's keypoints that lie on
   its epipolar line (|l_r . x_r| <= ``epipolar_px``, l_r = F x_l, F from the calibration) with a
   disparity in the depth range, by descriptor distance with a ratio test among those
   candidates; a keypoint without such a partner is searched by normalised cross-correlation of
   its patch along the epipolar row (the right eye often does not detect the same keypoint).
   The same from B into the left image. A pair found from both sides must agree on the model
   point (within ``pair_point_m``).
2. **Left-right homography.** RANSAC fits x_r ~ H x_l to the pairs (threshold
   ``homography_px``); only its inliers are kept. An object's visible surface is small next to
   its distance, so one homography explains its pairs; mismatches do not fit it. (The converse
   fails: a homography's consensus can join pairs of several surfaces. When it holds fewer than
   ``min_inliers`` pairs of one upright pose, step 4's hypotheses are drawn from all pairs.)
3. **Raw position.** For the rectified rig (both eyes share K and R, baseline b along x):
   depth Z = f b / mean(u_l - u_r) from the mean disparity, the keypoints' centre (u, v) in the
   left image, and the calibration give the point X = R_l^T (Z K^-1 (u, v, 1) - t_l). This is a
   point on the visible surface, not the object's centre.
4. **Known geometry.** Each inlier pair i is triangulated to X_i and carries its model point
   p_i on the cylinder surface (object frame). First an upright fit, X_i ~ R_z(psi) p_i + c:
   RANSAC over hypotheses from two pairs (inliers reproject within ``outlier_px`` in both
   eyes), then 2-D Procrustes for psi on the inliers' centred x/y coordinates,
   c = mean(X) - R_z(psi) mean(p). Then Gauss-Newton on the reprojection error of c + R p_i
   in both eyes (R = exp([w]x) R_0), first upright (w = (0, 0, w_z)), then over the 6-DoF pose;
   pairs beyond ``outlier_px`` are removed once. Objects stand upright unless the data say
   otherwise: the tilted pose replaces the upright one only when it lowers the squared
   reprojection error by more than ``tilt_chi2`` sigma^2 (a likelihood-ratio test, chi-square
   with 2 degrees of freedom; sigma = ``pixel_noise_px`` covers keypoint noise and model-point
   errors). The estimate is the cylinder's centre c and axis R e_z.
   A cylinder lying on its side is far from every upright pose, and the 6-DoF refinement does
   not get there from one. So when the upright consensus holds fewer than ``lying_check``
   of the pairs, rigid poses are drawn from three pairs each (Kabsch's rotation between their
   model points and their triangulated points, up to ``rigid_hypotheses`` triples): a pose
   whose model frame is turned by more than ``lying_min_tilt_rad`` from upright (lying, or
   standing on its head, as an object stood up from its side may) starts the refinement
   instead when it rests on the table (its lowest point within ``rest_tolerance_m`` of the
   table's height: with a dozen pairs a 6-DoF pose can gather a consensus of wrong matches in
   the air, 6 cm from the object) and its consensus holds at least ``lying_extra_inliers`` more
   pairs than the upright one, or as many while the upright pose does not rest (a few pairs on
   one patch of a lying cylinder fit an upright pose floating above the table as well). A pose
   on its head (turned by more than pi / 2, its axis within ``head_max_tilt_rad`` of the
   vertical) may stand on a pile (its lowest point at least the lowest object's height up),
   with those extra pairs: a cylinder stood up from its side by its bottom end and stacked was
   seen in no view.
5. **Decision.** The object is reported as seen when at least ``min_inliers`` pairs remain
   with an RMS reprojection error below ``max_rms_px``; its confidence is
   (1 - exp(-n / 8)) exp(-rms^2 / 2), n pairs, rms in pixels. Two estimates whose cylinders
   would overlap (x/y distance below 0.9 (r_a + r_b) and vertical overlap) cannot both be right:
   the one with fewer pairs is dropped. Objects not seen are reported as not seen.
6. **How sure.** The pose's covariance is the Gauss-Newton one at the final pose over the six
   parameters (w, c) of the tilted model, Sigma = s^2 (J^T J)^-1, with J the Jacobian of the 4n
   stereo reprojection residuals and s^2 = max(sum r^2 / (4n - 6), ``residual_floor_px``^2) (the
   residual variance, never believed below the floor). Enrolled model points carry errors of
   their own that do not average out over one object's pairs (they are the same points in every
   frame), so ``model_point_m``^2 I is added to the centre's block. The estimate carries the
   centre's 3 x 3 block and the tilt's standard deviation per direction (the rotation block's
   components across the axis). Its *presence* probability, that the identification is right,
   follows from a chance-consistency model: a wrong identity that passes the decision has odds
   ``false_identity_odds`` at ``min_inliers`` pairs, and each further pair consistent with the
   same rigid cylinder is a coincidence of probability ``chance_pair_probability``: presence = 1
   / (1 + odds q^(n - min_inliers)).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from pbi.errors import PbiError
from pbi.perception.features import Keypoints
from pbi.perception.matching import ImageMatches
from pbi.perception.models import ModelDatabase
from pbi.robot.interface import StereoCalibration
from pbi.robot.objects import axis_tilt


@dataclass(frozen=True)
class LocalisationParameters:
    epipolar_px: float = 1.5
    stereo_ratio: float = 0.9
    pair_point_m: float = 0.015
    min_depth_m: float = 0.3
    max_depth_m: float = 2.5
    homography_px: float = 2.5
    outlier_px: float = 3.0
    min_inliers: int = 4
    max_rms_px: float = 1.5
    gauss_newton_iterations: int = 5
    pixel_noise_px: float = 1.0  # keypoint noise and model-point errors
    tilt_chi2: float = 13.8  # chi-square, 2 dof, p = 0.001
    ncc_half_px: int = 5  # 0: no correlation search for keypoints without a partner
    ncc_min: float = 0.85
    ncc_margin: float = 0.05
    model_point_m: float = 0.0015  # standard deviation of an enrolled model point's error
    residual_floor_px: float = 0.3  # the smallest residual standard deviation believed
    #: odds of a wrong identity at min_inliers pairs (pbi bench vision: 0 wrong of 114)
    false_identity_odds: float = 0.02
    chance_pair_probability: float = 0.5
    #: rigid 3-pair hypotheses are tried when the upright consensus holds fewer than this
    #: fraction of the pairs
    lying_check: float = 0.8
    rigid_hypotheses: int = 400
    lying_min_tilt_rad: float = 0.5
    lying_extra_inliers: int = 3
    rest_tolerance_m: float = 0.01
    head_max_tilt_rad: float = 0.35


@dataclass(frozen=True)
class ObjectEstimate:
    """One object's estimate from a stereo pair.

    ``position`` (3,) the cylinder's centre (world, m); ``axis`` (3,) its unit axis; ``yaw``
    (rad) the texture seam's direction about the axis; ``raw_point`` (3,) the mean-disparity
    point before the geometric correction; ``left_uv``, ``right_uv`` (n, 2) the inlier pairs;
    ``rms_px`` their reprojection error; ``confidence`` in [0, 1]; ``position_cov`` (3, 3) the
    centre's covariance (m^2), ``tilt_std_rad`` the standard deviation of the axis's tilt, and
    ``presence`` the probability that the identification is right (module docstring, step 6;
    the defaults say nothing is known of the estimate's uncertainty).
    """

    id: str
    position: np.ndarray
    axis: np.ndarray
    yaw: float
    confidence: float
    n_pairs: int
    rms_px: float
    raw_point: np.ndarray
    left_uv: np.ndarray
    right_uv: np.ndarray
    position_cov: np.ndarray = field(default_factory=lambda: np.eye(3) * 1e-4)
    tilt_std_rad: float = 0.05
    presence: float = 1.0

    @property
    def tilt_rad(self) -> float:
        return float(math.acos(min(1.0, abs(float(self.axis[2])))))


def fundamental_matrix(cal: StereoCalibration) -> np.ndarray:
    """F with x_r^T F x_l = 0 for pixels (homogeneous) of the same world point."""
    l, r = cal.left, cal.right
    R = r.R @ l.R.T
    t = r.t - R @ l.t
    tx = np.array([[0, -t[2], t[1]], [t[2], 0, -t[0]], [-t[1], t[0], 0]])
    return np.linalg.inv(r.K).T @ tx @ R @ np.linalg.inv(l.K)


def is_rectified(cal: StereoCalibration, tol: float = 1e-6) -> bool:
    l, r = cal.left, cal.right
    dt = r.t - l.t
    return (np.allclose(l.K, r.K, atol=tol) and np.allclose(l.R, r.R, atol=tol)
            and abs(dt[1]) < tol and abs(dt[2]) < tol and dt[0] < 0)


def _rot(w: np.ndarray) -> np.ndarray:
    R, _ = cv2.Rodrigues(np.asarray(w, float).reshape(3, 1))
    return R


def _rz(psi: float) -> np.ndarray:
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


class StereoLocaliser:
    """Pairs, RANSAC homography, mean disparity and the cylinder fit, per object."""

    def __init__(self, db: ModelDatabase, cal: StereoCalibration,
                 params: LocalisationParameters | None = None) -> None:
        if not is_rectified(cal):
            raise PbiError("stereo calibration: pbi's localisation expects a rectified pair "
                           "(equal K and R, baseline along x); rectify the images first")
        self.db = db
        self.cal = cal
        self.params = params or LocalisationParameters()
        self.F = fundamental_matrix(cal)
        K = cal.left.K
        self.f = float(K[0, 0])
        self.Kinv = np.linalg.inv(K)
        self.baseline = float(np.linalg.norm(cal.left.position - cal.right.position))
        # world point X -> homogeneous pixel M X + m of each eye (M = K R, m = K t)
        self._pixel_maps = tuple((e.K @ e.R, e.K @ e.t) for e in (cal.left, cal.right))
        (Ml, ml), (Mr, mr) = self._pixel_maps
        # a rectified rig's eyes usually share M and the v and depth offsets: then only u differs
        self._pairs: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._triples: dict[int, np.ndarray] = {}
        self._shared_rows = bool(np.array_equal(Ml, Mr) and np.array_equal(ml[1:], mr[1:]))

    @property
    def min_pairs(self) -> int:
        """The fewest stereo pairs an object is localised from (``min_inliers``, at least 4:
        the homography's)."""
        return max(self.params.min_inliers, 4)

    # ------------------------------------------------------------------ geometry
    def triangulate(self, uv_l: np.ndarray, uv_r: np.ndarray) -> np.ndarray:
        """Rectified triangulation: (n, 2), (n, 2) pixels -> (n, 3) world points."""
        d = uv_l[:, 0] - uv_r[:, 0]
        Z = self.f * self.baseline / d
        xc = (np.column_stack((uv_l, np.ones(len(uv_l)))) @ self.Kinv.T) * Z[:, None]
        l = self.cal.left
        return (xc - l.t) @ l.R

    def raw_point(self, uv_l: np.ndarray, uv_r: np.ndarray) -> np.ndarray:
        """Mean disparity -> depth, keypoint centre -> pixel, calibration -> world (3,)."""
        d = float(np.mean(uv_l[:, 0] - uv_r[:, 0]))
        Z = self.f * self.baseline / d
        u, v = uv_l.mean(0)
        xc = self.Kinv @ np.array([u, v, 1.0]) * Z
        l = self.cal.left
        return (xc - l.t) @ l.R

    # ------------------------------------------------------------------ pairs
    def epipolar_partners(self, kp_a: Keypoints, kp_b: Keypoints, sel: np.ndarray,
                          a_is_left: bool) -> np.ndarray:
        """(len(kp_a),) index of the partner in image b of each keypoint ``sel`` of image a
        (-1: none), by descriptor distance with a ratio test among the candidates on the
        epipolar line with a disparity in the depth range."""
        p = self.params
        out = np.full(len(kp_a), -1, int)
        if len(sel) == 0 or len(kp_b) == 0:
            return out
        xa = np.c_[kp_a.uv[sel], np.ones(len(sel))]
        xb = np.c_[kp_b.uv, np.ones(len(kp_b))]
        if a_is_left:
            lines = xa @ self.F.T  # l_r = F x_l
            disp = kp_a.uv[sel, 0][:, None] - kp_b.uv[None, :, 0]
        else:
            lines = xa @ self.F  # l_l = F^T x_r
            disp = kp_b.uv[None, :, 0] - kp_a.uv[sel, 0][:, None]
        lines /= np.linalg.norm(lines[:, :2], axis=1, keepdims=True)
        dmin = self.f * self.baseline / p.max_depth_m
        dmax = self.f * self.baseline / p.min_depth_m
        cand = (np.abs(lines @ xb.T) <= p.epipolar_px) & (disp >= dmin) & (disp <= dmax)
        rows, cols = np.nonzero(cand)
        if len(rows) == 0:
            return out
        d = np.sqrt(np.maximum(2.0 - 2.0 * np.einsum("ij,ij->i", kp_a.desc[sel[rows]],
                                                      kp_b.desc[cols]), 0.0))
        order = np.lexsort((d, rows))
        rows, cols, d = rows[order], cols[order], d[order]
        start = np.r_[0, np.nonzero(np.diff(rows))[0] + 1]
        count = np.diff(np.r_[start, len(rows)])
        d1 = d[start]
        d2 = np.where(count > 1, d[np.minimum(start + 1, len(d) - 1)], np.inf)
        ok = d1 < p.stereo_ratio * d2
        out[sel[rows[start[ok]]]] = cols[start[ok]]
        return out

    def ncc_partners(self, grey_a: np.ndarray, grey_b: np.ndarray, uv: np.ndarray,
                     a_is_left: bool) -> np.ndarray:
        """(n, 2) positions in image b of the points ``uv`` (n, 2) of image a found by
        normalised cross-correlation along the epipolar row (NaN: none).

        A (2h+1)^2 patch around each point (h = ``ncc_half_px``) is correlated with image b's
        rows v - 1 .. v + 1 over the disparity range; the peak must exceed ``ncc_min`` and beat
        every peak more than 2 px away by ``ncc_margin``; a parabola through the peak and its
        neighbours gives the sub-pixel position.
        """
        p = self.params
        h = p.ncc_half_px
        out = np.full((len(uv), 2), np.nan)
        H, W = grey_a.shape
        dmin = int(math.floor(self.f * self.baseline / p.max_depth_m))
        dmax = int(math.ceil(self.f * self.baseline / p.min_depth_m))
        for i in self._textured(grey_a, uv, h):
            u, v = uv[i]
            ui, vi = int(round(u)), int(round(v))
            tpl = grey_a[vi - h:vi + h + 1, ui - h:ui + h + 1]
            if a_is_left:
                x0, x1 = ui - dmax - h, ui - dmin + h + 1
            else:
                x0, x1 = ui + dmin - h, ui + dmax + h + 1
            x0, x1 = max(x0, 0), min(x1, W)
            if x1 - x0 < 2 * h + 3:
                continue
            strip = grey_b[vi - h - 1:vi + h + 2, x0:x1]
            res = cv2.matchTemplate(strip, tpl, cv2.TM_CCOEFF_NORMED)
            py, px = divmod(int(np.argmax(res)), res.shape[1])
            best = float(res[py, px])
            if best < p.ncc_min:
                continue
            row = res.max(0)
            # the peaks more than 2 px away: columns up to px - 3 and from px + 3
            far = [part.max() for part in (row[:max(px - 2, 0)], row[px + 3:]) if len(part)]
            if far and float(max(far)) > best - p.ncc_margin:
                continue
            dx = dy = 0.0
            if 0 < px < res.shape[1] - 1:
                l, c, r = res[py, px - 1], res[py, px], res[py, px + 1]
                den = l - 2 * c + r
                dx = float(0.5 * (l - r) / den) if den < 0 else 0.0
            if 0 < py < res.shape[0] - 1:
                l, c, r = res[py - 1, px], res[py, px], res[py + 1, px]
                den = l - 2 * c + r
                dy = float(0.5 * (l - r) / den) if den < 0 else 0.0
            out[i] = (x0 + px + h + dx + (u - ui), vi - 1 + py + dy + (v - vi))
        return out

    @staticmethod
    def _textured(grey: np.ndarray, uv: np.ndarray, h: int) -> np.ndarray:
        """Indices, in order, of the points ``uv`` (n, 2) whose (2h+1)^2 patch (centred on the
        rounded point) lies inside ``grey`` with a row to spare above and below and has a grey
        standard deviation of at least 3 (the patches :meth:`ncc_partners` correlates).

        The test is exact, in integers: with N pixels, sum S1 and sum of squares S2, the
        standard deviation is below 3 when N S2 - S1^2 < 9 N^2. Equality never occurs (N is
        odd and S2 = S1 mod 2, so the left side is even and the right one odd), hence the two
        sides differ by at least 1 part in 9 N^2, far beyond the rounding of a floating-point
        ``std``, and both decide alike."""
        H, W = grey.shape
        if len(uv) == 0:
            return np.zeros(0, int)
        ui, vi = np.rint(uv[:, 0]).astype(int), np.rint(uv[:, 1]).astype(int)
        inside = np.nonzero((h <= ui) & (ui < W - h) & (h + 1 <= vi) & (vi < H - h - 1))[0]
        if len(inside) == 0:
            return inside
        off = np.arange(-h, h + 1)
        patch = grey[(vi[inside, None] + off)[:, :, None],
                     (ui[inside, None] + off)[:, None, :]].reshape(len(inside), -1)
        patch = patch.astype(np.int64)
        n = patch.shape[1]
        q = n * np.einsum("ij,ij->i", patch, patch) - patch.sum(1) ** 2
        keep = q > 9 * n * n
        return inside[keep]

    def partners(self, kp_a: Keypoints, kp_b: Keypoints, grey_a: np.ndarray,
                 grey_b: np.ndarray, sel: np.ndarray, a_is_left: bool) -> np.ndarray:
        """(len(kp_a), 2) the stereo partner in image b of each keypoint ``sel`` of image a:
        the keypoint of b chosen by :meth:`epipolar_partners`, else the correlation peak of
        :meth:`ncc_partners` (NaN: none)."""
        out = np.full((len(kp_a), 2), np.nan)
        idx = self.epipolar_partners(kp_a, kp_b, sel, a_is_left)
        has = idx >= 0
        out[has] = kp_b.uv[idx[has]]
        rest = np.asarray(sel, int)[~has[sel]]
        if len(rest) and self.params.ncc_half_px > 0:
            out[rest] = self.ncc_partners(grey_a, grey_b, kp_a.uv[rest], a_is_left)
        return out

    def stereo_pairs(self, kp_l: Keypoints, kp_r: Keypoints, m_l: ImageMatches,
                     m_r: ImageMatches, owner: int, partner_r: np.ndarray,
                     partner_l: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Left pixels (m, 2), right pixels (m, 2) and model points (m, 3) of one object's
        stereo pairs: every keypoint matched to the object in either image with its partner
        in the other (``partner_r`` (len(kp_l), 2), ``partner_l`` (len(kp_r), 2) from
        :meth:`partners`). A pair found from both sides must agree on the model point (within
        ``pair_point_m``); pairs within 1.5 px of an earlier one in both images are copies.
        """
        p = self.params
        ia, ib = m_l.of_object(owner), m_r.of_object(owner)
        kl, el = m_l.kp[ia], m_l.entry[ia]
        kr, er = m_r.kp[ib], m_r.entry[ib]
        fl, fr = np.isfinite(partner_r[kl, 0]), np.isfinite(partner_l[kr, 0])
        kl, el, kr, er = kl[fl], el[fl], kr[fr], er[fr]
        n = len(kl) + len(kr)
        if n == 0:
            return np.zeros((0, 2)), np.zeros((0, 2)), np.zeros((0, 3))
        L = np.concatenate([kp_l.uv[kl], partner_l[kr]])
        Rr = np.concatenate([partner_r[kl], kp_r.uv[kr]])
        Pt = self.db.points[np.concatenate([el, er])]
        same = ((np.abs(L[:, None] - L[None]).max(2) < 1.5)
                & (np.abs(Rr[:, None] - Rr[None]).max(2) < 1.5))
        first = np.argmax(same, axis=1)  # the earliest pair each one copies (itself if none)
        keep = first == np.arange(n)
        far = np.linalg.norm(Pt - Pt[first], axis=1) > p.pair_point_m
        keep[first[far]] = False  # copies that disagree on the model point: drop the original
        return L[keep], Rr[keep], Pt[keep]

    # ------------------------------------------------------------------ pose
    def fit_upright(self, X: np.ndarray, P: np.ndarray) -> tuple[float, np.ndarray]:
        """Least-squares yaw and centre with X ~ R_z(psi) P + c."""
        Xc, Pc = X - X.mean(0), P - P.mean(0)
        s = float(np.sum(Pc[:, 0] * Xc[:, 1] - Pc[:, 1] * Xc[:, 0]))
        c = float(np.sum(Pc[:, 0] * Xc[:, 0] + Pc[:, 1] * Xc[:, 1]))
        psi = math.atan2(s, c)
        return psi, X.mean(0) - _rz(psi) @ P.mean(0)

    def _pair_indices(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """The pairs (i < j) of n that :meth:`ransac_upright` tries: all of them, or 800 evenly
        spread ones (computed once per n)."""
        ij = self._pairs.get(n)
        if ij is None:
            i, j = np.triu_indices(n, 1)
            if len(i) > 800:
                pick = np.linspace(0, len(i) - 1, 800).astype(int)
                i, j = i[pick], j[pick]
            ij = self._pairs[n] = (i, j)
        return ij

    def ransac_upright(self, X: np.ndarray, P: np.ndarray, uv_l: np.ndarray,
                       uv_r: np.ndarray) -> np.ndarray:
        """Inlier mask (n,) of the best upright pose hypothesis from two pairs.

        Every two pairs (i, j) give psi = angle((X_j - X_i)_xy) - angle((P_j - P_i)_xy) and
        c = mean over i, j of X - R_z(psi) P; a pair is an inlier of a hypothesis when it
        reprojects within ``outlier_px`` in both eyes. All combinations are tried (n <= 40), or
        a fixed, evenly spread subset of them.
        """
        n = len(X)
        i, j = self._pair_indices(n)
        dX, dP = X[j] - X[i], P[j] - P[i]
        ok = (np.hypot(dP[:, 0], dP[:, 1]) > 1e-3) & (np.hypot(dX[:, 0], dX[:, 1]) > 1e-3)
        i, j, dX, dP = i[ok], j[ok], dX[ok], dP[ok]
        if len(i) == 0:
            return np.zeros(n, bool)
        psi = np.arctan2(dX[:, 1], dX[:, 0]) - np.arctan2(dP[:, 1], dP[:, 0])
        cs, sn = np.cos(psi)[:, None], np.sin(psi)[:, None]
        mX, mP = (X[i] + X[j]) / 2, (P[i] + P[j]) / 2
        c = mX - np.stack([cs[:, 0] * mP[:, 0] - sn[:, 0] * mP[:, 1],
                           sn[:, 0] * mP[:, 0] + cs[:, 0] * mP[:, 1], mP[:, 2]], axis=1)
        # every pair under every hypothesis, coordinate by coordinate: (H, n) each
        W = (cs * P[:, 0] - sn * P[:, 1] + c[:, :1], sn * P[:, 0] + cs * P[:, 1] + c[:, 1:2],
             P[:, 2] + c[:, 2:3])
        inl = self._consensus(W, uv_l, uv_r)
        return inl[int(np.argmax(inl.sum(1)))]

    def _consensus(self, W: tuple[np.ndarray, np.ndarray, np.ndarray], uv_l: np.ndarray,
                   uv_r: np.ndarray) -> np.ndarray:
        """(H, n) bool: whether pair k, at the world point (W[0], W[1], W[2])[h, k] under
        hypothesis h, reprojects within ``outlier_px`` of its pixels in both eyes."""
        limit = self.params.outlier_px ** 2
        if self._shared_rows:  # the same v and depth in both eyes: computed once
            (M, ml), (_, mr) = self._pixel_maps
            base = [M[k, 0] * W[0] + M[k, 1] * W[1] + M[k, 2] * W[2] for k in range(3)]
            z = np.maximum(base[2] + ml[2], 1e-9)
            v = (base[1] + ml[1]) / z
            inl = ((base[0] + ml[0]) / z - uv_l[:, 0]) ** 2 + (v - uv_l[:, 1]) ** 2 <= limit
            inl &= ((base[0] + mr[0]) / z - uv_r[:, 0]) ** 2 + (v - uv_r[:, 1]) ** 2 <= limit
            return inl
        inl = np.ones(W[0].shape, bool)
        for (M, m), uv in ((self._pixel_maps[0], uv_l), (self._pixel_maps[1], uv_r)):
            h = [M[k, 0] * W[0] + M[k, 1] * W[1] + M[k, 2] * W[2] + m[k] for k in range(3)]
            z = np.maximum(h[2], 1e-9)
            inl &= (h[0] / z - uv[:, 0]) ** 2 + (h[1] / z - uv[:, 1]) ** 2 <= limit
        return inl

    def _triple_indices(self, n: int) -> np.ndarray:
        """(k, 3) the triples of n pairs that :meth:`ransac_rigid` tries: all of them, or
        ``rigid_hypotheses`` evenly spread ones (computed once per n)."""
        key = -n  # beside the pair indices, under their own keys
        ijk = self._triples.get(key)
        if ijk is None:
            ijk = np.array(list(itertools.combinations(range(n), 3)), dtype=int).reshape(-1, 3)
            if len(ijk) > self.params.rigid_hypotheses:
                ijk = ijk[np.linspace(0, len(ijk) - 1, self.params.rigid_hypotheses).astype(int)]
            self._triples[key] = ijk
        return ijk

    def ransac_rigid(self, X: np.ndarray, P: np.ndarray, uv_l: np.ndarray, uv_r: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The best rigid pose X ~ R P + c from three pairs (Kabsch) by consensus: its inlier
        mask (n,) (pairs reprojecting within ``outlier_px`` in both eyes), R and c."""
        n = len(X)
        ijk = self._triple_indices(n)
        Ps, Xs = P[ijk], X[ijk]  # (H, 3, 3): three points each
        mP, mX = Ps.mean(1), Xs.mean(1)
        Pc, Xc = Ps - mP[:, None], Xs - mX[:, None]
        spread = np.linalg.svd(Pc, compute_uv=False)[:, 1]  # not three points on a line
        ok = spread > 5e-3
        if not ok.any():
            return np.zeros(n, bool), np.eye(3), X.mean(0)
        Pc, Xc, mP, mX = Pc[ok], Xc[ok], mP[ok], mX[ok]
        U, _, Vt = np.linalg.svd(np.einsum("hki,hkj->hij", Pc, Xc))
        d = np.sign(np.linalg.det(np.einsum("hji,hkj->hik", Vt, U)))
        D = np.ones((len(d), 3))
        D[:, 2] = d
        R = np.einsum("hji,hj,hkj->hik", Vt, D, U)  # V diag(1, 1, d) U^T
        c = mX - np.einsum("hij,hj->hi", R, mP)
        W = np.einsum("hij,nj->hni", R, P) + c[:, None, :]  # (H, n, 3)
        inl = self._consensus((W[..., 0], W[..., 1], W[..., 2]), uv_l, uv_r)
        best = int(np.argmax(inl.sum(1)))
        return inl[best], R[best], c[best]

    def lying_start(self, uv_l: np.ndarray, uv_r: np.ndarray, P: np.ndarray,
                    good: np.ndarray, owner: int
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """A start for a cylinder lying on its side (module docstring, step 4): the rigid
        consensus and its pose (mask, R, c), or None when the upright pose explains the
        pairs as well."""
        p = self.params
        n = len(P)
        if n < 3 or good.sum() >= p.lying_check * n:
            return None
        X = self.triangulate(uv_l, uv_r)
        mask, R, c = self.ransac_rigid(X, P, uv_l, uv_r)
        tilt = axis_tilt(R[:, 2])
        # the model frame's angle from upright: an object standing on its head (pi) is as far
        # from every upright hypothesis R_z(psi) as a lying one
        turned = math.acos(max(-1.0, min(1.0, float(R[2, 2]))))
        k, k_up = int(mask.sum()), int(good.sum())
        if turned < p.lying_min_tilt_rad or k < p.min_inliers or k < k_up:
            return None
        o = self.db.objects[owner]
        r, half = o.radius_m, o.height_m / 2
        lowest = float(c[2]) - half * abs(float(R[2, 2])) - r * math.sin(tilt)
        if turned > math.pi / 2 and tilt < p.head_max_tilt_rad:
            # on its head: it stands on the table or on a pile (at least the lowest object's
            # height up), when its consensus clearly beats the upright one
            lowest_pile = min(ob.height_m for ob in self.db.objects) - p.rest_tolerance_m
            if ((abs(lowest) > p.rest_tolerance_m and lowest < lowest_pile)
                    or k < k_up + p.lying_extra_inliers):
                return None
            return mask, R, c
        if abs(lowest) > p.rest_tolerance_m:  # it must rest on the table
            return None
        if k < k_up + p.lying_extra_inliers:  # as many pairs: the pose that rests wins
            if k_up >= 2:
                _, c_up = self.fit_upright(X[good], P[good])
                if abs(float(c_up[2]) - half) <= p.rest_tolerance_m:
                    return None
        return mask, R, c

    def _residuals(self, R: np.ndarray, c: np.ndarray, P: np.ndarray, uv_l: np.ndarray,
                   uv_r: np.ndarray) -> np.ndarray:
        X = P @ R.T + c
        out = np.empty((len(P), 4))
        for e, ((M, m), uv) in enumerate(zip(self._pixel_maps, (uv_l, uv_r), strict=True)):
            h = X @ M.T + m
            out[:, 2 * e:2 * e + 2] = h[:, :2] / h[:, 2:3] - uv
        return out  # (n, 4): left u, v, right u, v

    def jacobian(self, R: np.ndarray, c: np.ndarray, P: np.ndarray) -> np.ndarray:
        """(4n, 6) derivative of the raveled :meth:`_residuals` with respect to (w, c) at w = 0,
        for the pose exp([w]x) R, c + dc: with X = R p + c and h = M X + m (M = K R_eye) the
        pixel is h_xy / h_z, d pixel / dX = (M_xy - pixel M_z) / h_z, and dX / dw = -[R p]x."""
        return self._project(R, c, P, None)[1]

    def _residuals_jacobian(self, R: np.ndarray, c: np.ndarray, P: np.ndarray,
                            uv_l: np.ndarray, uv_r: np.ndarray
                            ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`_residuals` (n, 4) and :meth:`jacobian` (4n, 6) from one projection."""
        r, J = self._project(R, c, P, (uv_l, uv_r))
        assert r is not None
        return r, J

    def _project(self, R: np.ndarray, c: np.ndarray, P: np.ndarray,
                 uv: tuple[np.ndarray, np.ndarray] | None
                 ) -> tuple[np.ndarray | None, np.ndarray]:
        Rp = P @ R.T
        X = Rp + c
        skew = np.zeros((len(P), 3, 3))
        skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -Rp[:, 2], Rp[:, 1], -Rp[:, 0]
        skew[:, 1, 0], skew[:, 2, 0], skew[:, 2, 1] = Rp[:, 2], -Rp[:, 1], Rp[:, 0]
        J = np.empty((len(P), 2, 2, 6))
        r = None if uv is None else np.empty((len(P), 4))
        for e, (M, m) in enumerate(self._pixel_maps):
            h = X @ M.T + m
            pix = h[:, :2] / h[:, 2:3]
            if r is not None and uv is not None:
                r[:, 2 * e:2 * e + 2] = pix - uv[e]
            d = (M[None, :2, :] - pix[:, :, None] * M[None, 2:3, :]) / h[:, 2, None, None]
            J[:, e, :, :3] = -d @ skew
            J[:, e, :, 3:] = d
        return r, J.reshape(4 * len(P), 6)

    def uncertainty(self, R: np.ndarray, c: np.ndarray, P: np.ndarray, uv_l: np.ndarray,
                    uv_r: np.ndarray) -> tuple[np.ndarray, float, float]:
        """(the centre's covariance (3, 3), the tilt's standard deviation, presence) of a pose
        fitted to n pairs (module docstring, step 6)."""
        p = self.params
        r3, J = self._residuals_jacobian(R, c, P, uv_l, uv_r)
        r = r3.ravel()
        n = len(P)
        s2 = max(float(r @ r) / max(4 * n - 6, 1), p.residual_floor_px ** 2)
        cov = s2 * np.linalg.pinv(J.T @ J)
        pos_cov = cov[3:, 3:] + p.model_point_m ** 2 * np.eye(3)
        a = R[:, 2]
        # a x e_x or a x e_y, then a x e1 (the cross products written out)
        e1 = (np.array([0.0, a[2], -a[1]]) if abs(a[0]) < 0.9
              else np.array([-a[2], 0.0, a[0]]))
        e1 /= np.linalg.norm(e1)
        e2 = np.array([a[1] * e1[2] - a[2] * e1[1], a[2] * e1[0] - a[0] * e1[2],
                       a[0] * e1[1] - a[1] * e1[0]])
        E = np.stack([e1, e2])  # rotations about axes across the cylinder's tilt it
        tilt_var = float(np.trace(E @ cov[:3, :3] @ E.T)) / 2
        presence = 1.0 / (1.0 + p.false_identity_odds
                          * p.chance_pair_probability ** max(n - p.min_inliers, 0))
        return (pos_cov + pos_cov.T) / 2, math.sqrt(max(tilt_var, 0.0)), presence

    def refine(self, R0: np.ndarray, c0: np.ndarray, P: np.ndarray, uv_l: np.ndarray,
               uv_r: np.ndarray, upright: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Gauss-Newton on the stereo reprojection error over (w, c), R = exp([w]x) R0, with
        the analytic :meth:`jacobian`; ``upright``: only w_z varies (yaw and centre, the axis
        stays vertical)."""
        R, c = R0.copy(), c0.copy()
        dofs = [2, 3, 4, 5] if upright else list(range(6))
        damping = 1e-6 * np.eye(len(dofs))
        for _ in range(self.params.gauss_newton_iterations):
            r, J = self._residuals_jacobian(R, c, P, uv_l, uv_r)
            r0 = r.ravel()
            J = J[:, dofs]
            H = J.T @ J + damping
            step = np.zeros(6)
            step[dofs] = -np.linalg.solve(H, J.T @ r0)
            R = _rot(step[:3]) @ R
            c = c + step[3:]
            if math.sqrt(float(step @ step)) < 1e-6:
                break
        return R, c

    def fit_pose(self, R0: np.ndarray, c0: np.ndarray, P: np.ndarray, uv_l: np.ndarray,
                 uv_r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The upright or the tilted pose, by a likelihood-ratio test.

        With sums of squared reprojection errors E_u (upright, 4 parameters) and E_t (6), the
        tilt is accepted when (E_u - E_t) / sigma^2 exceeds ``tilt_chi2`` (chi-square with 2
        degrees of freedom; sigma = ``pixel_noise_px``); otherwise the object is upright.
        """
        R, c, _ = self._fit_pose(R0, c0, P, uv_l, uv_r)
        return R, c

    def _fit_pose(self, R0: np.ndarray, c0: np.ndarray, P: np.ndarray, uv_l: np.ndarray,
                  uv_r: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:meth:`fit_pose` and the (n, 4) :meth:`_residuals` of the pose it chose."""
        Ru, cu = self.refine(R0, c0, P, uv_l, uv_r, upright=True)
        Rt, ct = self.refine(Ru, cu, P, uv_l, uv_r)
        r_u = self._residuals(Ru, cu, P, uv_l, uv_r)
        r_t = self._residuals(Rt, ct, P, uv_l, uv_r)
        e_u = float(np.sum(r_u ** 2))
        e_t = float(np.sum(r_t ** 2))
        if (e_u - e_t) / self.params.pixel_noise_px ** 2 > self.params.tilt_chi2:
            return Rt, ct, r_t
        return Ru, cu, r_u

    def rigid_pairs(self, uv_l: np.ndarray, uv_r: np.ndarray,
                    P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(the homography's inliers, the upright pose's inliers), (n,) bool each, of n pairs
        (steps 2 and 4): the pose hypotheses are drawn from the homography's inliers.

        The largest consensus of one homography need not be one object's: any four pairs fit a
        homography, so it can join pairs of several surfaces (matches on other objects) and
        compromise between two partners of one keypoint, leaving out correct pairs. When its
        inliers hold fewer than ``min_inliers`` pairs of one upright pose, the hypotheses are
        drawn from all pairs, and the pose's inliers stand for the homography's too.
        """
        p = self.params
        n = len(P)
        keep = np.zeros(n, bool)
        good = np.zeros(n, bool)
        if n >= 4:
            H, mask = cv2.findHomography(uv_l, uv_r, cv2.RANSAC, p.homography_px)
            if H is not None:
                keep = mask.ravel().astype(bool)
        if keep.sum() >= p.min_inliers:
            good[keep] = self.ransac_upright(self.triangulate(uv_l[keep], uv_r[keep]), P[keep],
                                             uv_l[keep], uv_r[keep])
        if good.sum() < p.min_inliers and n >= p.min_inliers:
            good = self.ransac_upright(self.triangulate(uv_l, uv_r), P, uv_l, uv_r)
            keep = good
        return keep, good

    def localise(self, kp_l: Keypoints, kp_r: Keypoints, m_l: ImageMatches,
                 m_r: ImageMatches, owner: int, partner_r: np.ndarray,
                 partner_l: np.ndarray) -> ObjectEstimate | None:
        p = self.params
        uv_l, uv_r, P = self.stereo_pairs(kp_l, kp_r, m_l, m_r, owner, partner_r, partner_l)
        if len(P) < self.min_pairs:
            return None
        keep, good = self.rigid_pairs(uv_l, uv_r, P)
        lying = self.lying_start(uv_l, uv_r, P, good, owner)
        if lying is not None:
            keep = good = lying[0]
        if good.sum() < p.min_inliers:
            return None
        raw = self.raw_point(uv_l[keep], uv_r[keep])
        uv_l, uv_r, P = uv_l[good], uv_r[good], P[good]
        if lying is not None:
            R, c = lying[1], lying[2]
        else:
            psi, c = self.fit_upright(self.triangulate(uv_l, uv_r), P)
            R = _rz(psi)
        res: np.ndarray | None = None  # the residuals of (R, c) on the pairs kept
        for _ in range(2):
            R, c, res = self._fit_pose(R, c, P, uv_l, uv_r)
            worst = np.linalg.norm(res.reshape(-1, 2, 2), axis=2).max(1)
            good = worst <= p.outlier_px
            if good.all() or good.sum() < p.min_inliers:
                break
            uv_l, uv_r, P = uv_l[good], uv_r[good], P[good]
            res = None
        if res is None:
            res = self._residuals(R, c, P, uv_l, uv_r)
        rms = float(np.sqrt(np.mean(res ** 2)))
        n = len(P)
        if n < p.min_inliers or rms > p.max_rms_px:
            return None
        axis = R[:, 2]
        if axis[2] < 0:  # a cylinder's axis has no sign; report it pointing up
            axis = -axis
        x_dir = R[:, 0]
        yaw = math.atan2(x_dir[1], x_dir[0])
        conf = (1 - math.exp(-n / 8)) * math.exp(-rms ** 2 / 2)
        pos_cov, tilt_std, presence = self.uncertainty(R, c, P, uv_l, uv_r)
        return ObjectEstimate(self.db.objects[owner].id, c, axis, yaw, conf, n, rms, raw,
                              uv_l, uv_r, pos_cov, tilt_std, presence)


def resolve_conflicts(estimates: list[ObjectEstimate], db: ModelDatabase
                      ) -> list[ObjectEstimate]:
    """Drop the weaker of any two estimates whose cylinders would overlap."""
    spec = {o.id: o for o in db.objects}
    order = sorted(estimates, key=lambda e: (-e.n_pairs, -e.confidence, e.id))
    kept: list[ObjectEstimate] = []
    for e in order:
        a = spec[e.id]
        clash = False
        for k in kept:
            b = spec[k.id]
            dxy = float(np.linalg.norm(e.position[:2] - k.position[:2]))
            dz = abs(float(e.position[2] - k.position[2]))
            if dxy < 0.9 * (a.radius_m + b.radius_m) and dz < 0.9 * (a.height_m + b.height_m) / 2:
                clash = True
                break
        if not clash:
            kept.append(e)
    return sorted(kept, key=lambda e: db.ids.index(e.id))
