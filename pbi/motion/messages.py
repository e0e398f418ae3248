"""AICO's message recursions over the time slices, compiled (numba).

The profile of a plan showed each backward step as about ten small numpy and LAPACK calls on
28 x 29 arrays, most of its time the calls' overhead; compiled, a step is one loop nest and a
matrix product. The formulas are those of :mod:`pbi.motion.aico`, for the pseudo-dynamics
A = [[I, tau I], [0, I]] (:class:`pbi.control.eq8.PhaseSpace`):

- :func:`backward_step` (slice t from t+1), with P = V_{t+1}^-1 + R_{t+1},
  p = V_{t+1}^-1 v_{t+1} + r_{t+1}, K = W^-1 + P = L L^T (Cholesky) and [Y y] = L^-1 [P p]:

      [V_t^-1  V_t^-1 v_t] = A^T [P - Y^T Y  p - Y^T y] (A on the first block only),

  keeping L, the factor of K_{t+1} = W^-1 + V_{t+1}^-1 + R_{t+1}, for the unroll.
- :func:`unroll`: b_t = K_t^-1 (h_t + W^-1 A b_{t-1}) = L_t^-T L_t^-1 (...), t = 1..T, with
  h_t = V_t^-1 v_t + r_t.

Messages are (T+1, 2n, 2n+1) arrays [P p] as in :class:`pbi.motion.aico.AicoSolver`. The first call
in a fresh installation compiles the functions (about a second) and caches the result beside
this file.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from pbi.control.cholesky import cholesky_in_place


# C901 kept, docs/architecture.md (Code checks): a compiled loop nest on AICO's hot path
@njit(cache=True)
def backward_step(Va: np.ndarray, Ra: np.ndarray, W_inv: np.ndarray, tau: float,  # noqa: C901
                  L: np.ndarray, t: int, P: np.ndarray, Y: np.ndarray) -> bool:
    """Va[t] from Va[t+1] and Ra[t+1]; L[t+1] = the lower Cholesky factor of W^-1 + P.
    ``P`` and ``Y`` (2n, 2n+1) are scratch. Returns False (Va[t] untouched) if K is not
    positive definite."""
    n2 = Va.shape[1]
    n = n2 // 2
    for i in range(n2):
        for j in range(n2 + 1):
            P[i, j] = Va[t + 1, i, j] + Ra[t + 1, i, j]
    K = L[t + 1]
    for i in range(n2):
        for j in range(i + 1):
            K[i, j] = W_inv[i, j] + P[i, j]
    if not cholesky_in_place(K):  # the lower triangle (the upper one is left as it was)
        return False
    # [Y y] = L^-1 [P p], row by row (forward substitution on all 2n+1 columns at once)
    for i in range(n2):
        for c in range(n2 + 1):
            Y[i, c] = P[i, c]
        for k in range(i):
            lik = K[i, k]
            for c in range(n2 + 1):
                Y[i, c] -= lik * Y[k, c]
        inv = 1.0 / K[i, i]
        for c in range(n2 + 1):
            Y[i, c] *= inv
    G = np.dot(Y.T, Y)  # (2n+1, 2n+1); its first 2n rows are [P K^-1 P  P K^-1 p]
    out = Va[t]
    for i in range(n2):
        for c in range(n2 + 1):
            out[i, c] = P[i, c] - G[i, c]
    # A^T [M m] with M A: M A adds tau times the first n columns to the last n, A^T adds tau
    # times the first n rows to the last n (the mean column included)
    for i in range(n2):
        for j in range(n):
            out[i, n + j] += tau * out[i, j]
    for i in range(n):
        for c in range(n2 + 1):
            out[n + i, c] += tau * out[i, c]
    return True


@njit(cache=True)
def backward_pass(Va: np.ndarray, Ra: np.ndarray, W_inv: np.ndarray, tau: float,
                  L: np.ndarray) -> int:
    """:func:`backward_step` for t = T-1..0. Returns -1, or the slice t+1 whose K is not
    positive definite."""
    n2 = Va.shape[1]
    P = np.empty((n2, n2 + 1))
    Y = np.empty((n2, n2 + 1))
    for t in range(Va.shape[0] - 2, -1, -1):
        if not backward_step(Va, Ra, W_inv, tau, L, t, P, Y):
            return t + 1
    return -1


@njit(cache=True)
def unroll(L: np.ndarray, h: np.ndarray, W_inv_A: np.ndarray, b: np.ndarray) -> None:
    """b[t] = K_t^-1 (h[t] + W^-1 A b[t-1]) for t = 1..T from b[0], K_t = L[t] L[t]^T."""
    n2 = b.shape[1]
    c = np.empty(n2)
    for t in range(1, b.shape[0]):
        for i in range(n2):
            s = h[t, i]
            for j in range(n2):
                s += W_inv_A[i, j] * b[t - 1, j]
            c[i] = s
        K = L[t]
        for i in range(n2):  # L c' = c
            s = c[i]
            for k in range(i):
                s -= K[i, k] * c[k]
            c[i] = s / K[i, i]
        for i in range(n2 - 1, -1, -1):  # L^T b = c'
            s = c[i]
            for k in range(i + 1, n2):
                s -= K[k, i] * c[k]
            c[i] = s / K[i, i]
        for i in range(n2):
            b[t, i] = c[i]
