"""The corner search against brute force over every corner."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from deltatol import corner_search


def _all_corners(k: int) -> np.ndarray:
    return np.array(list(itertools.product((-1.0, 1.0), repeat=k)))


@pytest.mark.parametrize(("k", "symmetric"), [(3, True), (6, False), (9, True), (12, False), (12, True)])
def test_candidates_are_every_corner_within_the_margin(k: int, symmetric: bool) -> None:
    rng = np.random.default_rng(k)
    n = 40
    z = rng.normal(size=(n, 3, k)) * rng.uniform(0.1, 2.0, size=(1, 1, k))
    g0 = np.zeros((n, 3)) if symmetric else rng.normal(size=(n, 3)) * 0.5
    margin = 0.05
    found = corner_search.search(z, g0, margin)
    corners = _all_corners(k)
    norms = np.linalg.norm(g0[:, None, :] + np.einsum("ndk,mk->nmd", z, corners), axis=2)
    for p in range(n):
        top = norms[p].max()
        within = {tuple(c) for c in corners[norms[p] >= top - margin]}
        got = {tuple(s) for s in found.signs[p, : found.count[p]]}
        if found.complete[p]:
            assert got == within
        else:
            assert got <= within and len(got) == found.count[p]
        assert found.linear[p, 0] == pytest.approx(top, rel=1e-12)
        assert found.upper_bound[p] >= top - 1e-12


def test_beyond_brute_force_the_result_is_labelled_and_bounded() -> None:
    rng = np.random.default_rng(1)
    k = corner_search.BRUTE_FORCE_MAX_PARAMETERS + 2
    z = rng.normal(size=(5, 3, k))
    found = corner_search.search(z, np.zeros((5, 3)), 0.0)
    assert not found.complete.any()
    # the largest linear error is exact: no corner beats it (brute force over all 2^k)
    corners = _all_corners(k)
    for p in range(5):
        assert np.linalg.norm(z[p] @ corners.T, axis=0).max() == pytest.approx(found.upper_bound[p], rel=1e-12)
    lin = np.linalg.norm(np.einsum("ndk,nk->nd", z, found.signs[:, 0]), axis=1)
    assert np.allclose(lin, found.linear[:, 0])
    # the support-function bound holds too
    assert np.all(corner_search.support_bound(z, np.zeros((5, 3))) >= found.upper_bound - 1e-12)
