"""The Cholesky solves shared by Eq. 8 and AICO against NumPy's dense linear algebra."""

from __future__ import annotations

import numpy as np
import pytest

from pbi.control.cholesky import (
    cholesky_half_solve,
    cholesky_inverse,
    cholesky_solve,
    compiled_solve,
)


def _spd(rng: np.random.Generator, n: int = 28) -> np.ndarray:
    G = rng.normal(size=(n, n))
    return G @ G.T + n * np.eye(n)


@pytest.mark.parametrize("scratch", [False, True])
def test_solve_equals_the_dense_solution(scratch):
    rng = np.random.default_rng(0)
    M, b = _spd(rng), rng.normal(size=28)
    kept = M.copy()
    x = cholesky_solve(M, b, scratch=scratch)
    np.testing.assert_allclose(x, np.linalg.solve(kept, b), rtol=1e-10, atol=1e-12)
    if not scratch:
        np.testing.assert_array_equal(M, kept)  # not modified


def test_compiled_solve_equals_the_dense_solution_and_leaves_the_matrix():
    rng = np.random.default_rng(4)
    M, b = _spd(rng), rng.normal(size=28)
    kept = M.copy()
    np.testing.assert_allclose(compiled_solve(M, b), np.linalg.solve(kept, b), rtol=1e-10,
                               atol=1e-12)
    np.testing.assert_array_equal(M, kept)


def test_half_solve_gives_the_quadratic_form():
    """Y = L^-1 B with M = L L^T: Y^T Y = B^T M^-1 B."""
    rng = np.random.default_rng(1)
    M, B = _spd(rng), rng.normal(size=(28, 29))
    expected = B.T @ np.linalg.solve(M, B)
    Y = cholesky_half_solve(M.copy(), B)
    np.testing.assert_allclose(Y.T @ Y, expected, rtol=1e-9, atol=1e-9)


def test_inverse_is_symmetric_and_inverts():
    M = _spd(np.random.default_rng(2))
    inv = cholesky_inverse(M)
    np.testing.assert_array_equal(inv, inv.T)
    np.testing.assert_allclose(inv @ M, np.eye(28), atol=1e-10)


def test_a_matrix_that_is_not_positive_definite_is_an_error():
    M = _spd(np.random.default_rng(3))
    M[5, 5] = -1e3
    with pytest.raises(np.linalg.LinAlgError, match="not positive definite"):
        cholesky_solve(M, np.ones(28))
    with pytest.raises(np.linalg.LinAlgError, match="not positive definite"):
        compiled_solve(M, np.ones(28))
