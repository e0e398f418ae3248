"""Cholesky factorisations and solves of symmetric positive-definite systems (LAPACK, BLAS).

Eq. 8 (:mod:`pbi.control.eq8`) and AICO's message updates (:mod:`pbi.motion.aico`) solve
M x = b with M = L L^T, M symmetric positive definite (2n x 2n, n = 14): ``potrf`` factors M,
``potrs`` solves L L^T x = b, ``trsm`` solves L Y = B (half a solve: Y^T Y = B^T M^-1 B). No
inverse is formed in a loop. A matrix that is not positive definite raises
``numpy.linalg.LinAlgError``. :func:`compiled_solve` is the same solve as one compiled loop, for
the controller's single 2n x 2n system per step, where the LAPACK wrappers' argument handling
costs more than the factorisation.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from scipy.linalg import blas, lapack


def cholesky_factor(M: np.ndarray, scratch: bool = False) -> tuple[np.ndarray, int]:
    """A Cholesky factor of symmetric M from its lower triangle, and which triangle of the
    returned array holds it (1: lower, L; 0: upper, L^T). A C-contiguous ``scratch`` M is
    factored in place: its transpose is the same matrix in Fortran order, whose upper triangle
    is M's lower one (no copy)."""
    if scratch and M.flags.c_contiguous:
        c, info = lapack.dpotrf(M.T, lower=0, clean=0, overwrite_a=1)
        lower = 0
    else:
        c, info = lapack.dpotrf(M, lower=1, clean=0)
        lower = 1
    if info != 0:
        raise np.linalg.LinAlgError(f"matrix is not positive definite (potrf info {info})")
    return c, lower


def cholesky_solve(M: np.ndarray, b: np.ndarray, scratch: bool = False) -> np.ndarray:
    """x = M^-1 b (M is not modified unless it is ``scratch``)."""
    c, lower = cholesky_factor(M, scratch)
    x, _ = lapack.dpotrs(c, b, lower=lower)
    return x


def compiled_solve(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x = M^-1 b by a compiled Cholesky factorisation and two triangular solves (M is left
    unmodified)."""
    x = np.empty(len(b))
    if not _cholesky_solve_loop(np.asarray(M, float), np.asarray(b, float), x):
        raise np.linalg.LinAlgError("matrix is not positive definite (compiled Cholesky)")
    return x


@njit(cache=True)
def cholesky_in_place(K: np.ndarray) -> bool:
    """The lower Cholesky factor of symmetric K (n, n) into K's lower triangle, from it (the
    upper one is left as it was); compiled, for the loops that call it (the controller's solve,
    AICO's backward step). False, K partly overwritten, if K is not positive definite."""
    n = K.shape[0]
    for j in range(n):
        s = K[j, j]
        for k in range(j):
            s -= K[j, k] * K[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        K[j, j] = d
        for i in range(j + 1, n):
            s = K[i, j]
            for k in range(j):
                s -= K[i, k] * K[j, k]
            K[i, j] = s / d
    return True


@njit(cache=True)
def _cholesky_solve_loop(M: np.ndarray, b: np.ndarray, x: np.ndarray) -> bool:
    """x = M^-1 b from M's lower triangle; False if M is not positive definite."""
    n = M.shape[0]
    L = M.copy()
    if not cholesky_in_place(L):
        return False
    for i in range(n):  # L y = b
        s = b[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):  # L^T x = y
        s = x[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s / L[i, i]
    return True


def cholesky_half_solve(M: np.ndarray, B: np.ndarray) -> np.ndarray:
    """L^-1 B for the Cholesky factor M = L L^T (one triangular solve); M is scratch."""
    c, lower = cholesky_factor(M, True)
    # BLAS trsm: LAPACK's trtrs wakes OpenBLAS's thread pool, which costs more than the solve
    if lower:
        return blas.dtrsm(1.0, c, B, lower=1)
    return blas.dtrsm(1.0, c, B, lower=0, trans_a=1)  # c = L^T: L^-1 B = (L^T)^-T B


def cholesky_inverse(M: np.ndarray) -> np.ndarray:
    """M^-1 via its Cholesky factor, symmetrised (set-up only)."""
    c, lower = cholesky_factor(M)
    # solved against the identity: OpenBLAS's potri on a loaded machine wakes its thread pool
    # (far costlier than the work at this size), the triangular solves stay single-threaded
    inv, _ = lapack.dpotrs(c, np.eye(M.shape[0]), lower=lower)
    return 0.5 * (inv + inv.T)
