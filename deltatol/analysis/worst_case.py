"""The exact worst case over a tolerance box at every pose, and the corner that gives it.

With few parameters (``EXACT_CORNERS``) every corner is solved exactly. Otherwise, for each
pose: the first-order error ``e(s) = g0 + Z s`` over the corners ``s``; a remainder
bound ``rho`` of the exact error's distance from it; every corner within ``2 rho`` of the
largest first-order error (``corner_search``); the exact error of each of those corners.
Their largest is the worst corner, proven, where the search kept every such corner. Where
too many corners lie within the margin to list (many parameters, some of which barely move
the tool), the largest first-order corner is bounded to within ``rho``
(``largest_corner``) and solved alone: an estimate, a real corner's exact error, with the
bound ``max |e_linear| + rho`` above it.
Pure math, no I/O.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from deltatol.analysis.chunks import ChunkMap, InProcess, pose_step
from deltatol.analysis.corners import search as corner_search
from deltatol.analysis.corners.largest import LargestCorner, largest_corner
from deltatol.analysis.error_model import ErrorModel


@dataclass(frozen=True)
class WorstCase:
    """The worst corner per pose.

    Attributes:
        error: (N,) exact error of the worst corner [m]; NaN where no candidate was solved.
        vector: (N, 3) that error as a vector [m].
        signs: (N, k) the worst corner (+-1 per parameter: the parameter at its upper / lower bound).
        linear: (N,) its first-order error [m].
        remainder: (N,) the bound of ``|exact - first order|`` used [m].
        proven: (N,) True where every corner that could be the worst was solved exactly.
        upper_bound: (N,) an upper bound of the worst exact error [m] (equal to ``error``
            where proven).
        candidates: (N,) how many corners were solved exactly.
        within: (N,) how far the model's exact errors may be from the description's as-built
            forward kinematics at any corner [m, or rad with ``rotation``]: 0 where the model's
            geometry edits are exact, the model's own bound where they are not
            (``inexactness``), NaN where no bound is known (then nothing is ``proven``).
            ``proven`` means the worst corner of the model, its error exact to within this.
    """

    error: np.ndarray
    vector: np.ndarray
    signs: np.ndarray
    linear: np.ndarray
    remainder: np.ndarray
    proven: np.ndarray
    upper_bound: np.ndarray
    candidates: np.ndarray
    within: np.ndarray

    def claim(self, unit: str = "um") -> str:
        """What is proven, for a person: ``proven``, with the model's inexactness where it is
        not 0 (in ``unit``: um, nm, or deg for a rotation), or how many poses are proven."""
        n, proven = len(self.proven), int(self.proven.sum())
        state = "proven" if proven == n else f"{proven:,} of {n:,} poses proven"
        within = float(np.nanmax(self.within)) if n and np.isfinite(self.within).any() else 0.0
        if proven and within > 0:
            scale = {"um": 1e6, "nm": 1e9, "deg": float(np.degrees(1.0))}[unit]
            state += (
                f" to within {within * scale:.3g} {unit} of the as-built description's forward kinematics "
                "(first-order geometry edits)"
            )
        return state


#: up to this many corners, every corner is solved exactly (beyond, the bounds cost less:
#: six parameters, 64 corners, take 5 times longer solved one by one than bounded)
EXACT_CORNERS = 16
#: beyond the Gray walk's parameters, the corners within the margin are listed (the worst corner
#: proven) at poses where about this many or fewer are expected; elsewhere the largest linear
#: corner alone is solved, an estimate with its bound
LIST_MAX = 32
#: poses per chunk: memory stays bounded whatever the workspace (a model may set its own
#: ``chunk`` when its memory per pose is small)
CHUNK = 4096


def worst_case(
    model: ErrorModel,
    q: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    exact_corners: int = EXACT_CORNERS,
    g: np.ndarray | None = None,
    rotation: bool = False,
    map_chunks: ChunkMap | None = None,
) -> WorstCase:
    """Exact worst corner of the box ``[lower, upper]`` (deviations [m or rad]) at poses ``q``.

    With at most ``exact_corners`` corners every one is solved exactly; beyond, the corners
    that the remainder bound cannot rule out are. Poses go in chunks of ``CHUNK``. ``g`` is
    ``model.linear(q)`` when the caller has it already. With ``rotation`` the error is the
    tool's rotation vector [rad] (rows 3-5 of the model's errors), not its point.
    ``map_chunks`` runs the chunks (default: in this process); a chunk's result depends only
    on its poses, so the result is the same whoever runs them.
    """
    part = slice(3, 6) if rotation else slice(0, 3)
    if rotation and rotation_is_zero(model) is not None:
        return _with_inexactness(_zero(len(q), len(lower)), model_inexactness(model, lower, upper, rotation))
    g = (model.linear(q) if g is None else g)[:, part]
    solve = _all_corners_exact if 2 ** len(lower) <= exact_corners else _bounded
    run = InProcess(model) if map_chunks is None else map_chunks
    chunk = pose_step(len(q), int(getattr(model, "chunk", CHUNK)), run.parts)
    fn = functools.partial(_chunk, solve=solve, lower=lower, upper=upper, part=part)
    starts = range(0, len(q), chunk)
    parts: list[WorstCase | None] = [None] * len(starts)
    for i, found in run(fn, [(q[s : s + chunk], g[s : s + chunk]) for s in starts]):
        parts[i] = found
    joined = WorstCase(*(np.concatenate([getattr(p, f) for p in parts]) for f in WorstCase.__dataclass_fields__))
    return _with_inexactness(joined, model_inexactness(model, lower, upper, rotation))


def model_inexactness(model: ErrorModel, lower: np.ndarray, upper: np.ndarray, rotation: bool = False) -> float:
    """How far ``model``'s exact errors may be from the description's as-built forward kinematics
    at any corner of ``[lower, upper]`` [m] (with ``rotation``: of the tool's rotation [rad]): 0
    where the model says its edits are exact (``exactness`` lists none), its ``inexactness`` bound
    where it has one, NaN where it is unknown."""
    check = getattr(model, "exactness", None)  # a model without it claims exact edits (test models)
    if check is None or not check(lower, upper):
        return 0.0
    bound = getattr(model, "inexactness", None)
    found = None if bound is None else bound(lower, upper, rotation=rotation)
    return float("nan") if found is None else float(found)


def _with_inexactness(found: WorstCase, within: float) -> WorstCase:
    """``found`` with the model's inexactness: added to the upper bound, and nothing proven where
    it is unknown (NaN)."""
    if within == 0.0:
        return found
    known = np.isfinite(within)
    return dataclasses.replace(
        found,
        within=np.full(len(found.error), within),
        proven=found.proven & known,
        upper_bound=np.where(found.proven & known, found.error, found.upper_bound) + (within if known else 0.0),
    )


def rotation_is_zero(model: ErrorModel) -> str | None:
    """Why the tool's rotation error is identically 0 for ``model``'s parameters (the model
    proves it from its structure: ``cannot_rotate``), or None where it may not be."""
    proof = getattr(model, "cannot_rotate", None)
    return None if proof is None else proof()  # type: ignore[no-any-return]


def _zero(n: int, k: int) -> WorstCase:
    """The worst case of an error that is 0 at every corner of ``n`` poses and ``k`` parameters:
    0, proven, no corner solved (every corner is worst; the upper one is reported)."""
    zeros = np.zeros(n)
    return WorstCase(
        error=zeros,
        vector=np.zeros((n, 3)),
        signs=np.ones((n, k)),
        linear=zeros.copy(),
        remainder=zeros.copy(),
        proven=np.ones(n, dtype=bool),
        upper_bound=zeros.copy(),
        candidates=np.zeros(n, dtype=np.int64),
        within=zeros.copy(),
    )


def _chunk(
    model: ErrorModel,
    chunk: tuple[np.ndarray, np.ndarray],
    solve: Callable[..., WorstCase],
    lower: np.ndarray,
    upper: np.ndarray,
    part: slice,
) -> WorstCase:
    """The worst corners at one chunk's poses and first-order errors ``(q, g)``."""
    return solve(model, chunk[0], chunk[1], lower, upper, part)


def _all_corners_exact(
    model: ErrorModel, q: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray, part: slice
) -> WorstCase:
    k = len(lower)
    signs = np.array(list(itertools.product((-1.0, 1.0), repeat=k)))
    deviations = 0.5 * (lower + upper) + signs * 0.5 * (upper - lower)
    exact, ok = model.exact(q, np.broadcast_to(deviations, (len(q), *deviations.shape)))
    norms = np.where(ok, np.linalg.norm(exact[:, :, part], axis=2), -np.inf)
    best = np.argmax(norms, axis=1)
    rows = np.arange(len(q))
    solved = ok[rows, best]
    error = np.where(solved, norms[rows, best], np.nan)
    linear = np.linalg.norm(np.einsum("ndk,nk->nd", g, deviations[best]), axis=1)
    proven = np.asarray(ok.all(axis=1))
    return WorstCase(
        error=error,
        vector=np.where(solved[:, None], exact[rows, best, part], np.nan),
        signs=signs[best],
        linear=linear,
        remainder=np.zeros(len(q)),
        proven=proven,
        upper_bound=np.where(proven, error, np.nan),
        candidates=ok.sum(axis=1),
        within=np.zeros(len(q)),
    )


def _bounded(
    model: ErrorModel, q: np.ndarray, g: np.ndarray, lower: np.ndarray, upper: np.ndarray, part: slice
) -> WorstCase:
    centre = 0.5 * (lower + upper)
    half = 0.5 * (upper - lower)
    z = g * half[None, None, :]
    g0 = g @ centre
    rho = model.remainder(q, centre, half, rotation=part.start == 3)
    found, largest = _candidates(z, g0, rho)
    real = np.arange(found.signs.shape[1])[None, :] < found.count[:, None]
    exact, ok = _exact_candidates(model, q, found.signs, centre, half, real, part)
    norms = np.linalg.norm(exact, axis=2)
    usable = real & ok
    scored = np.where(usable, norms, -np.inf)
    best = np.argmax(scored, axis=1)
    rows = np.arange(len(q))
    solved = usable[rows, best]
    error = np.where(solved, norms[rows, best], np.nan)
    all_solved = (usable == real).all(axis=1)
    proven = found.complete & all_solved
    linear_bound = found.upper_bound if largest is None else np.minimum(found.upper_bound, largest.upper_bound)
    upper_bound = np.where(proven, error, linear_bound + rho)
    return WorstCase(
        error=error,
        vector=np.where(solved[:, None], exact[rows, best], np.nan),
        signs=found.signs[rows, best].astype(float),
        linear=found.linear[rows, best],
        remainder=rho,
        proven=proven,
        upper_bound=upper_bound,
        candidates=usable.sum(axis=1),
        within=np.zeros(len(q)),
    )


def _candidates(
    z: np.ndarray, g0: np.ndarray, rho: np.ndarray
) -> tuple[corner_search.CornerSearch, LargestCorner | None]:
    """The corners to solve exactly per pose, and (beyond the Gray walk's parameters) the
    largest linear corner with its bound. Up to ``BRUTE_FORCE_MAX_PARAMETERS`` every corner
    within the margin ``2 rho`` is listed. Beyond, the largest linear corner is bounded to
    within ``rho`` first; the corners within the margin are listed (a proof) only at poses
    where about ``LIST_MAX`` or fewer are expected, elsewhere that corner alone is solved (an
    estimate, its bound ``upper_bound + rho``)."""
    k = z.shape[2]
    if k <= corner_search.BRUTE_FORCE_MAX_PARAMETERS:
        return corner_search.search(z, g0, 2.0 * rho), None
    largest = largest_corner(z, g0, rho, margin=2.0 * rho, cap=LIST_MAX + 1)
    listable = np.flatnonzero(largest.near <= LIST_MAX)
    if k > corner_search.BRANCH_MAX_PARAMETERS:  # the branch and bound's codes are 64-bit
        listable = listable[:0]
    n = len(z)
    if listable.size == n:
        return corner_search.search(z, g0, 2.0 * rho), largest
    signs = largest.signs[:, None, :]
    linear = largest.linear[:, None]
    count = np.ones(n, dtype=np.int64)
    complete = np.zeros(n, dtype=bool)
    upper = largest.upper_bound.copy()
    if listable.size:
        listed = corner_search.search(z[listable], g0[listable], 2.0 * rho[listable])
        width = listed.signs.shape[1]
        signs = np.repeat(signs, width, axis=1)
        linear = np.pad(linear, ((0, 0), (0, width - 1)), constant_values=np.nan)
        signs[listable], linear[listable] = listed.signs, listed.linear
        count[listable], complete[listable], upper[listable] = listed.count, listed.complete, listed.upper_bound
    return corner_search.CornerSearch(signs, linear, count, complete, upper), largest


def _exact_candidates(
    model: ErrorModel,
    q: np.ndarray,
    signs: np.ndarray,
    centre: np.ndarray,
    half: np.ndarray,
    real: np.ndarray,
    part: slice,
) -> tuple[np.ndarray, np.ndarray]:
    """Exact errors (N, C, d) and solved flags (N, C) of the candidate corners ``signs`` (N, C, k)
    of the box ``centre +- half``: only the real ones (padding left unsolved) where the model
    solves rows (``exact_rows``), else every slot per pose."""
    rows = getattr(model, "exact_rows", None)
    if rows is None or part.start != 0:
        exact, ok = model.exact(q, centre + signs * half)
        return exact[:, :, part], ok
    pose, slot = np.nonzero(real)
    errors, solved = rows(q, pose, centre + signs[pose, slot] * half)
    exact = np.full((*real.shape, 3), np.nan)
    ok = np.zeros(real.shape, dtype=bool)
    exact[pose, slot] = errors[:, part]
    ok[pose, slot] = solved
    return exact, ok
