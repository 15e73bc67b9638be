"""The corner search against brute force over every corner."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from deltatol.analysis.corners import search as corner_search
from deltatol.analysis.corners.support import support_bound


def _all_corners(k: int) -> np.ndarray:
    return np.array(list(itertools.product((-1.0, 1.0), repeat=k)))


def _brute_norms(z: np.ndarray, g0: np.ndarray) -> np.ndarray:
    """(N, 2^k) linear error norms of every corner, in chunks of corners."""
    corners = _all_corners(z.shape[2])
    out = np.empty((z.shape[0], len(corners)))
    for lo in range(0, len(corners), 1 << 15):
        part = corners[lo : lo + (1 << 15)]
        out[:, lo : lo + len(part)] = np.linalg.norm(g0[:, None, :] + np.einsum("ndk,mk->nmd", z, part), axis=2)
    return out


def _check_against_brute_force(z: np.ndarray, g0: np.ndarray, margin: float, method: str) -> None:
    found = corner_search.search(z, g0, margin, method=method)
    corners = _all_corners(z.shape[2])
    norms = _brute_norms(z, g0)
    for p in range(len(z)):
        top = norms[p].max()
        within = {tuple(c) for c in corners[norms[p] >= top - margin]}
        got = {tuple(s) for s in found.signs[p, : found.count[p]]}
        if found.complete[p]:
            assert got == within
        else:
            assert got <= within and len(got) == found.count[p]
        assert found.linear[p, 0] == pytest.approx(top, rel=1e-12)
        assert found.upper_bound[p] >= top - 1e-12


@pytest.mark.parametrize("method", ["gray", "branch"])
@pytest.mark.parametrize(("k", "symmetric"), [(3, True), (6, False), (9, True), (12, False), (12, True)])
def test_candidates_are_every_corner_within_the_margin(k: int, symmetric: bool, method: str) -> None:
    rng = np.random.default_rng(k)
    n = 40
    z = rng.normal(size=(n, 3, k)) * rng.uniform(0.1, 2.0, size=(1, 1, k))
    g0 = np.zeros((n, 3)) if symmetric else rng.normal(size=(n, 3)) * 0.5
    _check_against_brute_force(z, g0, 0.05, method)
    found = corner_search.search(z, g0, 0.05, method=method)
    assert found.complete.all()  # these small cases are all resolved


def test_degenerate_generators_are_handled() -> None:
    """Parallel, zero and tiny generators: ties the search must list, not lose."""
    rng = np.random.default_rng(3)
    z = rng.normal(size=(10, 3, 8))
    z[:, :, 1] = z[:, :, 0] * 0.5  # parallel
    z[:, :, 2] = 0.0  # no effect: both signs tie
    z[:, :, 3] *= 1e-9
    for method in ("gray", "branch"):
        _check_against_brute_force(z, np.zeros((10, 3)), 1e-6, method)


def test_beyond_brute_force_the_worst_corner_is_proven() -> None:
    """18 parameters (the branch and bound), checked against all 2^18 corners."""
    rng = np.random.default_rng(1)
    k = corner_search.BRUTE_FORCE_MAX_PARAMETERS + 2
    z = rng.normal(size=(4, 3, k)) * rng.uniform(0.1, 2.0, size=(1, 1, k))
    g0 = rng.normal(size=(4, 3)) * 0.3
    _check_against_brute_force(z, g0, 0.02, "auto")
    assert corner_search.search(z, g0, 0.02).complete.all()


def test_fifty_parameters_bounded_by_the_support_function_and_random_corners() -> None:
    rng = np.random.default_rng(5)
    k = 50
    z = rng.normal(size=(6, 3, k)) * rng.uniform(0.01, 1.0, size=(1, 1, k))
    found = corner_search.search(z, np.zeros((6, 3)), 1e-3)
    assert found.complete.all()
    assert np.all(support_bound(z, np.zeros((6, 3))) >= found.upper_bound - 1e-12)
    signs = rng.choice((-1.0, 1.0), size=(20_000, k))
    sampled = np.linalg.norm(np.einsum("ndk,mk->nmd", z, signs), axis=2).max(axis=1)
    assert np.all(found.linear[:, 0] >= sampled)
    # local optimality: no single flip of the reported corner improves it
    best = found.signs[:, 0]
    base = np.linalg.norm(np.einsum("ndk,nk->nd", z, best), axis=1)
    for i in range(k):
        flipped = best.copy()
        flipped[:, i] *= -1
        assert np.all(np.linalg.norm(np.einsum("ndk,nk->nd", z, flipped), axis=1) <= base + 1e-12)
