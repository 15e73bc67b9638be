"""The worst corners of a tolerance box under a linear map, with a proof.

Under first-order propagation a pose's error at the corner ``s`` in ``{-1, 1}^k`` of the box
``c +- w`` is ``e(s) = g0 + Z s`` (``g0 = G c``, ``Z = G diag(w)``). The exact error differs
from it by a remainder ``|r(s)| <= rho`` (a second-order bound). Every corner whose linear
error comes within ``2 rho`` of the largest linear error is a candidate: a corner below that
cannot be the exact worst one (its exact error is below ``L* - rho``, and the linear worst
corner's is above). Re-solving the candidates exactly proves the worst corner.

A fixed-point ascent (``s <- sign(Z^T u)``, ``u <- e(s) / |e(s)|``) first finds a corner near
the maximum; its error less the margin is the threshold ``T`` every candidate must reach.

- Up to ``BRUTE_FORCE_MAX_PARAMETERS`` parameters, every corner is visited in Gray-code order
  (compiled with numba, parallel over poses): the smallest generators' ``2^INNER`` sums are
  tabulated, and a walk over the others skips a whole table when a bound of its largest
  error, ``|o|^2 + 2 sum |o . z_i| + max |t|^2``, stays under ``T^2``. With ``g0 = 0``
  (symmetric bounds) half the corners suffice.
- Beyond, a branch and bound over directions ``u`` on the sphere: the largest linear error is
  ``max_u (u . g0 + sum_i |u . z_i|)``. Each spherical triangle of a subdivided octahedron
  is bounded from above over its circumscribed cap (generators whose sign is fixed over the
  cap summed first, the others bounded one by one) and by the support function's
  interpolation from the triangle's vertices (``largest_corner``, the tighter where few
  corners' cells meet the triangle); triangles under ``T`` are dropped; a
  generator whose flip would cost more than the triangle's slack keeps its sign, and once
  at most ``ENUMERATE_MAX`` remain free their combinations are listed. Every corner within
  the margin lies in some triangle that is not dropped, so the list is complete unless a
  triangle reaches ``MAX_DEPTH`` unresolved (then the result is labelled unproven, with the
  triangle's bound as the upper bound).
- Parameters with no first-order effect at any pose (``NEGLIGIBLE``) are left out of the
  search and every sign combination of theirs is listed with each candidate (their exact
  effect may not be nil).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from deltatol.analysis.corners import zonotope as worst_case
from deltatol.analysis.corners.branch import branch_search
from deltatol.analysis.corners.gray import gray_search
from deltatol.analysis.corners.support import ascent
from deltatol.errors import InvalidParameterError

#: largest number of parameters whose 2^k corners are all visited (2^15 steps per pose with
#: symmetric bounds); beyond, the branch and bound over directions
BRUTE_FORCE_MAX_PARAMETERS = 16
#: most parameters the branch and bound takes (corners are 64-bit codes)
BRANCH_MAX_PARAMETERS = 62
#: corners kept per pose (candidates within the margin of the linear maximum); poses with
#: more are searched again keeping more, up to the last figure. A pose with more than the last
#: figure within the margin (a tie over many corners: parameters that barely move the tool,
#: or none that does) keeps only its largest linear corner, unproven with its bound: listing
#: and solving thousands of corners per pose cost minutes and gigabytes (15 origin lengths of
#: a UR5, whose rotation none of them moves: 2^14 corners per pose), and the exact solves stay
#: at most ``2 KEEP[-1]`` per pose whatever the parameters
KEEP = (32, 256)
#: a generator under this fraction of a pose's total at every pose is null (no first-order
#: effect): its signs are listed, not searched
NEGLIGIBLE = 1e-12


@dataclass(frozen=True)
class CornerSearch:
    """Candidates for the worst corner at each pose.

    Attributes:
        signs: (N, C, k) candidate corners (+-1, int8), best linear error first; padded with
            the best (C is the largest count over the poses).
        linear: (N, C) their linear error norms [m or rad]; NaN where padded.
        count: (N,) how many candidates are real (within the margin of the linear maximum).
        complete: (N,) True where the candidates are every corner within the margin (the
            worst corner is proven once they are re-solved exactly); False where more corners
            lie within the margin than were kept, or where the corners were not all visited.
        upper_bound: (N,) an upper bound of the largest linear error [m or rad].
    """

    signs: np.ndarray
    linear: np.ndarray
    count: np.ndarray
    complete: np.ndarray
    upper_bound: np.ndarray


def search(z: np.ndarray, g0: np.ndarray, margin: np.ndarray | float, method: str = "auto") -> CornerSearch:
    """Corners whose linear error ``|g0 + z s|`` is within ``margin`` of the maximum, per pose.

    Args:
        z: (N, d, k) scaled parameter Jacobians ``G diag(w)``.
        g0: (N, d) error at the box centre, ``G c``.
        margin: (N,) or scalar allowance [same unit], typically twice the remainder bound.
        method: ``"gray"`` (every corner), ``"branch"`` (branch and bound over directions) or
            ``"auto"``: the Gray walk up to ``BRUTE_FORCE_MAX_PARAMETERS`` parameters.
    """
    if method not in ("auto", "gray", "branch"):
        raise InvalidParameterError("method", method, "auto, gray or branch")
    z = np.ascontiguousarray(z, dtype=float)
    n, d, k = z.shape
    g0 = np.ascontiguousarray(np.broadcast_to(g0, (n, d)), dtype=float)
    margins = np.ascontiguousarray(np.broadcast_to(np.asarray(margin, dtype=float), (n,)))
    if k < 1:
        raise InvalidParameterError("parameters", k, "name at least one toleranced parameter")
    if d != 3:
        raise InvalidParameterError("z", z.shape, "3-D errors (a position or a rotation): shape (N, 3, k)")
    if not np.isfinite(z).all() or not np.isfinite(g0).all():
        raise InvalidParameterError("z", "non-finite entries", "finite Jacobians (solve the poses first)")
    # parameters with no first-order effect at any pose (rounding aside): searched as one
    # corner each, their sign combinations listed, the margin wider by what they could move
    norms = np.linalg.norm(z, axis=1)
    null = np.all(norms <= NEGLIGIBLE * norms.sum(axis=1, keepdims=True), axis=0)
    if null.any() and not null.all():
        moved = norms[:, null].sum(axis=1)
        return _with_null(search(z[:, :, ~null], g0, margins + 2.0 * moved, method), null, moved)
    if k > BRANCH_MAX_PARAMETERS:
        return _vertex_search(z, g0)
    # the smallest generators first: they are the Gray walk's table and the bound's tail
    order = np.argsort(norms, axis=1, kind="stable")
    zs = np.ascontiguousarray(np.take_along_axis(z, order[:, None, :], axis=2))
    lower = ascent(zs, g0)
    threshold = np.maximum(lower * (1.0 - 1e-12) - margins, 0.0)  # rounding: the ascent's corner stays in
    gray = method == "gray" or (method == "auto" and k <= BRUTE_FORCE_MAX_PARAMETERS)
    symmetric = bool(np.all(g0 == 0.0)) and gray
    codes = np.zeros((n, 1), dtype=np.int64)
    sq = np.full((n, 1), -1.0)
    count = np.zeros(n, dtype=np.int64)
    complete = np.zeros(n, dtype=bool)
    upper = np.zeros(n)
    # a pose whose generators together span less than the margin has every corner within it: a
    # tie over all 2^k (2^(k-1) mirrored) corners, more than KEEP lists; its estimate up front,
    # without walking them
    tied = (2.0 * norms.sum(axis=1) <= margins) & ((1 << (k - 1)) > KEEP[-1])
    if tied.any():
        codes[tied, 0], sq[tied, 0], upper[tied] = _tied_corner(zs[tied], g0[tied])
        count[tied] = 1
    rows = np.flatnonzero(~tied)
    for keep in KEEP:  # poses with more candidates than kept are searched again, keeping more
        if not rows.size:
            break
        if gray:
            part = gray_search(zs[rows], g0[rows], threshold[rows], margins[rows], keep, symmetric)
        else:
            part = branch_search(zs[rows], g0[rows], threshold[rows], margins[rows], keep)
        width = max(1, int(part[2].max()))  # only the candidates within the margin are kept
        if width > codes.shape[1]:
            codes = np.pad(codes, ((0, 0), (0, width - codes.shape[1])), mode="edge")
            sq = np.pad(sq, ((0, 0), (0, width - sq.shape[1])), mode="edge")
        part_codes, part_sq = part[0][:, : codes.shape[1]], part[1][:, : codes.shape[1]]
        if part_codes.shape[1] < codes.shape[1]:
            fill = codes.shape[1] - part_codes.shape[1]
            part_codes = np.pad(part_codes, ((0, 0), (0, fill)), mode="edge")
            part_sq = np.pad(part_sq, ((0, 0), (0, fill)), mode="edge")
        codes[rows], sq[rows], count[rows], complete[rows], upper[rows] = part_codes, part_sq, *part[2:5]
        rows = rows[~part[3] & ~part[5]]  # keeping more helps where the list overflowed, not where unresolved
    # too many ties to list (see KEEP): the largest linear corner alone, an estimate
    count[~complete & (count >= KEEP[-1])] = 1
    width = max(1, int(count.max()))
    codes, sq = codes[:, :width], sq[:, :width]
    # with symmetric bounds each kept corner stands for its mirror too (same linear error, an
    # exact one of its own)
    signs, linear = _decode(codes, sq, order, count, symmetric)
    if symmetric:
        count = 2 * count
    return CornerSearch(signs, linear, count, complete, np.maximum(upper, linear[:, 0]))


@numba.njit(parallel=True, cache=True)
def _decode(
    codes: np.ndarray, sq: np.ndarray, order: np.ndarray, count: np.ndarray, symmetric: bool
) -> tuple[np.ndarray, np.ndarray]:  # pragma: no cover - compiled
    """Corner codes (bit i: generator ``order[:, i]`` at +1) as signs (N, C, k) int8, each
    followed by its mirror where ``symmetric``, and their linear errors (N, C), NaN beyond
    the real ones."""
    n, width = codes.shape
    k = order.shape[1]
    copies = 2 if symmetric else 1
    signs = np.empty((n, copies * width, k), dtype=np.int8)
    linear = np.empty((n, copies * width))
    for p in numba.prange(n):
        real = copies * count[p]
        for c in range(width):
            size = np.sqrt(max(sq[p, c], 0.0))
            for m in range(copies):
                slot = copies * c + m
                flip = 1 - 2 * m
                for i in range(k):
                    signs[p, slot, order[p, i]] = flip * (2 * ((codes[p, c] >> i) & 1) - 1)
                linear[p, slot] = size if slot < real else np.nan
    return signs, linear


def _tied_corner(z: np.ndarray, g0: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """For poses (N, 3, k) whose corners all tie within the margin: one corner's code (bit i set
    for s_i = +1, s_i = sign(u . z_i) along ``u`` = g0's direction, else the largest
    generator's), its squared linear error, and the bound ``|g0| + sum |z_i|`` of the largest."""
    norms = np.linalg.norm(z, axis=1)
    size = np.linalg.norm(g0, axis=1)
    largest = np.take_along_axis(z, np.argmax(norms, axis=1)[:, None, None], axis=2)[:, :, 0]
    u = np.where((size > 0.0)[:, None], g0, largest)
    plus = np.einsum("nd,ndk->nk", u, z) >= 0.0
    signs = np.where(plus, 1.0, -1.0)
    e = g0 + np.einsum("ndk,nk->nd", z, signs)
    codes = (plus.astype(np.int64) << np.arange(z.shape[2], dtype=np.int64)).sum(axis=1)
    return codes, (e**2).sum(axis=1), size + norms.sum(axis=1)


def _with_null(found: CornerSearch, null: np.ndarray, moved: np.ndarray) -> CornerSearch:
    """The candidates of the other parameters, each with every sign combination of the
    ``null`` ones (no first-order effect: the same linear error, an exact error of their own),
    up to ``KEEP[-1]`` per pose (beyond, the first combinations only, and incomplete); the
    upper bound raised by ``moved`` (N,), the most the null ones' rounding-level first-order
    effect could add."""
    n, width, _ = found.signs.shape
    m = int(null.sum())
    combos = 1 << min(m, max(0, (KEEP[-1] // width).bit_length() - 1))
    signs = np.empty((n, width, combos, len(null)), dtype=np.int8)
    signs[:, :, :, ~null] = found.signs[:, :, None, :]
    bits = (np.arange(combos)[:, None] >> np.arange(m)[None, :]) & 1
    signs[:, :, :, null] = (2 * bits - 1).astype(np.int8)[None, None]
    # slot c * combos + j: candidate c with combination j, so the real ones come first
    listed = signs.reshape(n, width * combos, len(null))
    linear = np.repeat(found.linear, combos, axis=1)
    count = found.count * combos
    complete = found.complete & (combos == 1 << m)
    return CornerSearch(listed, linear, count, complete, found.upper_bound + moved)


def _vertex_search(z: np.ndarray, g0: np.ndarray) -> CornerSearch:
    """Every zonotope vertex: the largest linear error exactly; unproven beyond it."""
    n, _, k = z.shape
    best = np.empty((n, 1, k))
    linear = np.empty((n, 1))
    for start in range(0, n, 256):  # bounded memory: 8 C(k, 2) candidates per pose
        rows = slice(start, min(n, start + 256))
        cands = worst_case.candidate_signs(z[rows])
        norms = np.linalg.norm(g0[rows, None, :] + np.einsum("ndk,nmk->nmd", z[rows], cands), axis=2)
        top = np.argmax(norms, axis=1)
        best[rows, 0] = np.take_along_axis(cands, top[:, None, None], axis=1)[:, 0]
        linear[rows, 0] = np.take_along_axis(norms, top[:, None], axis=1)[:, 0]
    signs = best.astype(np.int8)
    return CornerSearch(signs, linear, np.ones(n, dtype=np.int64), np.zeros(n, dtype=bool), linear[:, 0].copy())
