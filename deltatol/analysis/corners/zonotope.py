"""Worst corner of a tolerance box under a linear map: the vertices of a zonotope.

Under first-order propagation the tool-point error of parameter deviations ``x`` in the box
``c +- w`` is ``e = g0 + Z s`` with ``g0 = G c``, ``Z = G diag(w)`` and ``s`` in ``[-1, 1]^k``:
a zonotope. The largest ``|e|`` is at a vertex, and a vertex of a 3-D zonotope is
``sign(Z^T n)`` for a direction ``n`` inside a cell of the arrangement of the planes
``z_i . n = 0``. Every cell touches a point ``n = z_i x z_j``; around it the signs of
``z_i`` and ``z_j`` take all four values: ``8 C(k, 2)`` candidates instead of ``2^k``
corners (840 instead of 32,768 for k = 15). A final ascent ``s <- sign(Z^T e(s))`` (each
step can only grow ``|e|``; ``support.ascend_from``) settles ties of degenerate, coplanar
generators. Vectorised over poses.
"""

from __future__ import annotations

import itertools

import numpy as np

from deltatol.analysis.corners.support import ascent_signs
from deltatol.arrays import all_corners as all_corners  # re-exported: the corners of a box

BRUTE_FORCE_MAX_PARAMETERS = 10  # up to 2^10 = 1,024 corners: enumerate them all


def candidate_signs(z: np.ndarray) -> np.ndarray:
    """(N, M, k) sign vectors containing every vertex of the zonotopes ``z`` (N, 3, k)."""
    n_poses, dim, k = z.shape
    if k <= BRUTE_FORCE_MAX_PARAMETERS or dim != 3:
        return np.broadcast_to(all_corners(k), (n_poses, 2**k, k))
    pairs = np.array(list(itertools.combinations(range(k), 2)))  # (P, 2)
    normals = np.cross(z[:, :, pairs[:, 0]].transpose(0, 2, 1), z[:, :, pairs[:, 1]].transpose(0, 2, 1))
    normals = np.concatenate([normals, -normals], axis=1)  # (N, 2P, 3)
    pair_of = np.concatenate([pairs, pairs])
    signs = np.sign(np.einsum("npd,ndk->npk", normals, z))
    signs[signs == 0] = 1.0
    out = np.repeat(signs[:, :, None, :], 4, axis=2)  # (N, 2P, 4, k)
    rows = np.arange(len(pair_of))
    for c, (si, sj) in enumerate(itertools.product((-1.0, 1.0), repeat=2)):
        out[:, rows, c, pair_of[:, 0]] = si
        out[:, rows, c, pair_of[:, 1]] = sj
    return out.reshape(n_poses, -1, k)


def worst_corner(
    g: np.ndarray, centre: np.ndarray, half_width: np.ndarray, top: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    """Corners of the box with the largest linearised error, per pose.

    Args:
        g: (N, 3, k) parameter Jacobians [m per parameter unit].
        centre: (k,) box centre minus nominal (0 for symmetric tolerances).
        half_width: (k,) box half-widths.
        top: how many best corners to return (for exact re-solves of runners-up).

    Returns:
        signs (N, top, k) of the best corners, best first, and their linear errors (N, top) [m].
    """
    z = g * half_width[None, None, :]
    g0 = g @ centre
    cands = candidate_signs(z)
    errors = g0[:, None, :] + np.einsum("ndk,nmk->nmd", z, cands)
    norms = np.linalg.norm(errors, axis=2)
    order = np.argsort(-norms, axis=1)[:, :top]
    best = np.take_along_axis(cands, order[:, :, None], axis=1)
    if z.shape[1] == 3:  # the ascent from each best corner's error: a corner maximising <e, .> is at least as far
        e = g0[:, None, :] + np.einsum("ndk,ntk->ntd", z, best)
        best = ascent_signs(z, g0, best, e, iterations=2 * z.shape[2] + 1)
    e = g0[:, None, :] + np.einsum("ndk,ntk->ntd", z, best)
    return best, np.linalg.norm(e, axis=2)


def near_corners(scaled: np.ndarray, margin: float, limit: int = 4096) -> tuple[np.ndarray, bool]:
    """Corners ``s`` of a linear functional ``sum_i scaled_i s_i`` within ``margin`` of its
    maximum (``s* = sign(scaled)``): the flips whose swings ``2 |scaled_i|`` add up to at most
    ``margin``. Returns (C, k) signs, the best first, and whether every such corner is listed."""
    best = np.where(scaled >= 0, 1.0, -1.0)
    swing = 2 * np.abs(scaled)
    order = [int(i) for i in np.argsort(swing) if swing[i] <= margin]
    found = [best]
    complete = True
    stack: list[tuple[int, float, tuple[int, ...]]] = [(0, 0.0, ())]
    while stack:
        start, used, flipped = stack.pop()
        for j in range(start, len(order)):
            i = order[j]
            total = used + swing[i]
            if total > margin:
                break  # sorted: the later ones swing more
            s = best.copy()
            s[list((*flipped, i))] *= -1
            found.append(s)
            if len(found) >= limit:
                return np.array(found), False
            stack.append((j + 1, total, (*flipped, i)))
    return np.array(found), complete
