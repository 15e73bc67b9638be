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
    # a random sample of corners never beats the bound, and the found corner is a real corner
    sample = rng.choice([-1.0, 1.0], size=(20000, k))
    norms = np.linalg.norm(np.einsum("ndk,mk->nmd", z, sample), axis=2)
    assert np.all(norms.max(axis=1) <= found.upper_bound)
    lin = np.linalg.norm(np.einsum("ndk,nk->nd", z, found.signs[:, 0]), axis=1)
    assert np.allclose(lin, found.linear[:, 0]) and np.all(lin >= norms.max(axis=1) * 0.999)
