"""The largest linear corner error and its bound against brute force over every corner."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from deltatol.analysis.corners import largest as largest_corner
from deltatol.analysis.corners import search as corner_search
from deltatol.errors import InvalidParameterError


def _brute(z: np.ndarray, g0: np.ndarray) -> np.ndarray:
    k = z.shape[2]
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=k)))
    return np.linalg.norm(g0[:, None, :] + np.einsum("ndk,mk->nmd", z, corners), axis=2).max(axis=1)


def _cases(rng: np.random.Generator, n: int, k: int) -> tuple[np.ndarray, np.ndarray]:
    z = rng.normal(size=(n, 3, k)) * rng.uniform(0.01, 1.0, size=(n, 1, k))
    if k >= 3:
        z[:, :, 0] *= 0.0  # a parameter that does not move the tool
        z[:, :, 2] = z[:, :, 1] * -0.5  # parallel generators
    z[: n // 2, 2, :] *= 1e-3  # nearly flat zonotopes
    g0 = rng.normal(size=(n, 3)) * rng.choice([0.0, 0.3], size=(n, 1))
    return z, g0


@pytest.mark.parametrize("k", [1, 2, 3, 9, 12])
def test_bound_and_corner_against_every_corner(k: int) -> None:
    z, g0 = _cases(np.random.default_rng(k), 300, k)
    truth = _brute(z, g0)
    tol = 1e-3 * truth
    found = largest_corner.largest_corner(z, g0, tol)
    assert np.all(found.upper_bound >= truth * (1 - 1e-12))  # a bound
    assert np.all(found.linear <= truth * (1 + 1e-12))  # a real corner
    assert np.all(found.upper_bound - found.linear <= tol * (1 + 1e-9) + 1e-14)
    linear = np.linalg.norm(g0 + np.einsum("ndk,nk->nd", z, found.signs), axis=1)
    np.testing.assert_allclose(found.linear, linear, rtol=1e-14, atol=1e-300)
    assert set(np.unique(found.signs)) <= {-1, 1}


def test_zero_tolerance_finds_the_largest_corner() -> None:
    z, g0 = _cases(np.random.default_rng(5), 200, 10)
    found = largest_corner.largest_corner(z, g0, 0.0)
    np.testing.assert_allclose(found.linear, _brute(z, g0), rtol=1e-9)


def test_many_parameters_bound_is_tight_and_agrees_with_the_proving_search() -> None:
    """40 parameters: no brute force, but the proving branch and bound's maximum is a corner
    (a lower bound) and must lie under this bound, and this corner under its upper bound."""
    rng = np.random.default_rng(7)
    z = rng.normal(size=(40, 3, 40)) * rng.uniform(0.05, 1.0, size=(40, 1, 40))
    g0 = np.zeros((40, 3))
    found = largest_corner.largest_corner(z, g0, 1e-6)
    proving = corner_search.search(z, g0, 0.0, method="branch")
    assert np.all(proving.linear[:, 0] <= found.upper_bound * (1 + 1e-12))
    assert np.all(found.linear <= proving.upper_bound * (1 + 1e-12))
    assert np.all(found.upper_bound - found.linear <= 1e-6 + 1e-12)


def test_bad_tolerance_is_refused() -> None:
    z = np.ones((2, 3, 4))
    with pytest.raises(InvalidParameterError, match="tolerance"):
        largest_corner.largest_corner(z, np.zeros((2, 3)), -1.0)
    with pytest.raises(InvalidParameterError, match="z"):
        largest_corner.largest_corner(np.ones((2, 2, 4)), np.zeros((2, 3)), 0.0)


def test_subset_count_against_brute_force() -> None:
    rng = np.random.default_rng(3)
    for _ in range(30):
        costs = np.sort(rng.uniform(0.0, 1.0, size=8))
        budget = float(rng.uniform(0.0, 3.0))
        brute = sum(1 for r in range(9) for c in itertools.combinations(range(8), r) if costs[list(c)].sum() <= budget)
        assert largest_corner._count_subsets(costs, budget, 10**6) == brute
        assert largest_corner._count_subsets(costs, budget, 5) == min(brute, 5)


def test_near_counts_the_corners_within_the_margin_where_flips_are_orthogonal() -> None:
    """Small generators orthogonal to the worst error and to each other: their flips cost
    ~1e-6 each (the lone y one nothing: its sign leaves |e| as it is), the big one's 10 (g0 =
    5 along it), so 8 corners lie within 1e-4, as brute force counts."""
    z = np.zeros((1, 3, 4))
    z[0, 2, 0] = 5.0  # the big one along z
    z[0, 0, 1], z[0, 1, 2], z[0, 0, 3] = 1e-3, 2e-3, 3e-3
    g0 = np.array([[0.0, 0.0, 5.0]])
    truth = _brute(z, g0)[0]
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=4)))
    within = (np.linalg.norm(g0 + corners @ z[0].T, axis=1) >= truth - 1e-4).sum()
    found = largest_corner.largest_corner(z, g0, 0.0, margin=1e-4, cap=100)
    assert found.near[0] == within == 8
    # at margin 0 four corners tie (both x flips together, either y sign); the flips' costs do
    # not add (two x flips cost nothing together, each alone does): the estimate sees two
    found = largest_corner.largest_corner(z, g0, 0.0, margin=0.0, cap=100)
    assert (np.linalg.norm(g0 + corners @ z[0].T, axis=1) >= truth).sum() == 4
    assert found.near[0] == 2
