"""Zonotope vertex search against brute force over every corner."""

from __future__ import annotations

import numpy as np
import pytest

from deltatol.analysis.corners import zonotope as worst_case


def brute(g: np.ndarray, centre: np.ndarray, w: np.ndarray) -> np.ndarray:
    corners = worst_case.all_corners(g.shape[2])
    e = (g @ centre)[:, None, :] + np.einsum("ndk,mk->nmd", g * w, corners)
    return np.linalg.norm(e, axis=2).max(axis=1)


@pytest.mark.parametrize("k", [12, 14])
def test_matches_brute_force_on_random_maps(k: int) -> None:
    rng = np.random.default_rng(k)
    g = rng.normal(size=(40, 3, k))
    centre = rng.normal(scale=0.1, size=k)
    w = rng.uniform(0.5, 2.0, size=k)
    _, best = worst_case.worst_corner(g, centre, w)
    assert np.allclose(best[:, 0], brute(g, centre, w), rtol=1e-12)


def test_degenerate_coplanar_and_repeated_generators() -> None:
    """Symmetric robots give coplanar and repeated columns; ties must not hide the maximum."""
    rng = np.random.default_rng(1)
    base = rng.normal(size=(20, 3, 4))
    planar = np.concatenate([rng.normal(size=(20, 2, 5)), np.zeros((20, 1, 5))], axis=1)
    g = np.concatenate([base, base[:, :, :2], planar], axis=2)  # k = 11, with duplicates
    w = np.ones(11)
    _, best = worst_case.worst_corner(g, np.zeros(11), w)
    assert np.allclose(best[:, 0], brute(g, np.zeros(11), w), rtol=1e-12)


def test_candidates_are_far_fewer_than_corners() -> None:
    z = np.random.default_rng(0).normal(size=(2, 3, 15))
    assert worst_case.candidate_signs(z).shape[1] == 8 * 105 < 2**15
