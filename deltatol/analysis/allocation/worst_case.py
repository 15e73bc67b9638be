"""The worst-case allocation: cutting planes on the first-order worst case, certified on the
exact model (see the package docstring, steps 1-3), symmetric or along directions.
"""

from __future__ import annotations

import numpy as np

from deltatol.analysis.allocation.problem import (
    CERTIFY_ROUNDS,
    COARSE_LEVEL,
    CUT_ROUNDS,
    CUT_TOLERANCE,
    CUTS_PER_ROUND,
    FINE_LEVEL,
    TIGHTNESS,
    Problem,
)
from deltatol.analysis.allocation.program import Cuts, solve, solve_offsets
from deltatol.analysis.allocation.result import Certificate, Design
from deltatol.analysis.corners.support import Directions, ascent_from
from deltatol.analysis.corners.zonotope import near_corners
from deltatol.analysis.worst_case import worst_case
from deltatol.errors import AssemblyError, InvalidParameterError


def first_order_worst(g: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(N,) the first-order worst case ``max_s |G diag(t) s|`` [m] of first-order errors ``g``
    (N, 3, k) over ``+-t`` (the ascent from the best of a coarse direction set: a lower bound,
    the worst itself at most poses; the certificate never relies on it)."""
    z = g * t
    return ascent_from(z, Directions.build(COARSE_LEVEL).best(z)[1])[0]


def first_order_bound(g: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(N,) a proven upper bound of the first-order worst case over ``+-t`` [m]."""
    return Directions.build(FINE_LEVEL).bound(g * t)


def linear_along(along: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """(N, D) the first-order maximum of ``u . error`` [m] over the box ``[lower, upper]`` of the
    first-order columns ``along`` (N, D, k) along each direction."""
    return np.asarray(np.maximum(along * lower, along * upper).sum(axis=2))


def allocate_symmetric(problem: Problem) -> Design:
    """The least-cost symmetric half-widths ``+-t`` [m or rad] whose exact worst case of ``|error|``
    meets the requirement [m] at every pose, certified."""
    r = problem.requirement.limit
    target = r
    cuts = Cuts(len(problem.lo))
    u = problem.coarse.best(problem.g * problem.hi)[1]  # warm starts of the ascent
    t = problem.hi.copy()
    cert = None
    for _ in range(CERTIFY_ROUNDS):
        t, u = first_order_symmetric(problem, target, cuts, t, u)
        cert, corners = certify_norm(problem, t)
        problem.count("certificates")
        w = cert.worst
        for p, s in corners:  # the worst corners' first-order directions as cuts
            e = problem.g[p] @ (s * t)
            norm = np.linalg.norm(e)
            if norm > 0:
                cuts.add(np.abs((e / norm) @ problem.g[p]))
        if w <= r and (w >= r * (1 - TIGHTNESS) or np.all(t >= problem.hi * (1 - 1e-9))):
            break
        target *= r * (1 - TIGHTNESS / 4) / w
    assert cert is not None
    if not cert.meets(problem.requirement):
        t, cert = shrink_until_met(problem, t, cert)
    return Design("allocated", -t, t, problem.cost(t), cert)


def first_order_symmetric(
    problem: Problem, target: float, cuts: Cuts, t: np.ndarray, u: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Cutting planes until no pose's first-order worst case exceeds ``target`` [m]: the
    half-widths ``t`` [m or rad] and the ascent's directions ``u`` (N, 3), warm starts of the next
    call."""
    if len(cuts):  # the program's optimum for this target over the cuts found so far
        t = solve(problem, cuts.matrix, target, power=1, start=t)
    for _ in range(CUT_ROUNDS):
        value, u = ascent_from(problem.g * t, u)
        over = np.flatnonzero(value > target * (1 + CUT_TOLERANCE))
        if not over.size:
            return t, u
        worst = over[np.argsort(-value[over])[:CUTS_PER_ROUND]]
        for p in worst:
            cuts.add(np.abs(u[p] @ problem.g[p]))
        problem.count("cut_rounds")
        problem.counts["cuts"] = len(cuts)
        t = solve(problem, cuts.matrix, target, power=1, start=t)
    raise InvalidParameterError(
        "allocation", CUT_ROUNDS, "the cutting-plane loop did not converge (report this robot and workspace)"
    )


def certify_norm(problem: Problem, t: np.ndarray) -> tuple[Certificate, list[tuple[int, np.ndarray]]]:
    """The exact worst case of ``|error|`` over ``+-t`` over the workspace, and the worst
    corners found (pose, signs), largest first."""
    n = len(problem.q)
    rho = problem.remainders(np.zeros_like(t), t)
    support, start = problem.coarse.best(problem.g * t)
    low, _ = ascent_from(problem.g * t, start)  # first-order errors of real corners
    bound = support / problem.coarse.cos_theta
    floor = float(np.max(low - rho))  # the exact worst case of the workspace is at least this
    maybe = np.flatnonzero(bound + rho >= floor)
    fine = problem.fine.bound(problem.g[maybe] * t)
    bound[maybe] = np.minimum(bound[maybe], fine)
    candidates = np.flatnonzero(bound + rho >= floor)
    found = worst_case(
        problem.model, problem.q[candidates], -t, t, g=problem.g[candidates], map_chunks=problem.map_chunks
    )
    error = np.full(n, np.nan)
    upper = bound + rho
    exact = np.zeros(n, dtype=bool)
    error[candidates] = found.error
    upper[candidates] = np.where(np.isfinite(found.upper_bound), found.upper_bound, upper[candidates])
    exact[candidates] = True
    if not np.isfinite(found.error).any():
        raise AssemblyError(
            candidates.tolist(),
            "no corner of the tolerance box assembles at the poses that could hold the worst case "
            f"(half-widths {', '.join(f'{x:.4g}' for x in t)} [m or rad]): tighten the LOOSEST bounds",
        )
    best = int(candidates[np.nanargmax(found.error)])
    worst = float(error[best])
    proven = bool(found.proven.all() and np.nanmax(np.where(exact, -np.inf, upper)) <= worst)
    order = np.argsort(-np.nan_to_num(found.error, nan=-np.inf))[:CUTS_PER_ROUND]
    corners = [(int(candidates[i]), found.signs[i]) for i in order]
    return Certificate(error, upper, exact, worst, best, proven), corners


def shrink_until_met(problem: Problem, t: np.ndarray, cert: Certificate) -> tuple[np.ndarray, Certificate]:
    """Scale the tolerances down until the exact certificate meets the requirement."""
    r = problem.requirement.limit
    for _ in range(CERTIFY_ROUNDS):
        top = float(np.nanmax(cert.bound))
        t = np.maximum(t * r * (1 - TIGHTNESS / 4) / top, problem.lo)
        cert = certify_norm(problem, t)[0] if problem.requirement.symmetric else certify_along(problem, -t, t)
        problem.count("certificates")
        if cert.meets(problem.requirement):
            return t, cert
    raise InvalidParameterError(
        "--require", f"{r * 1e6:.4g} um", f"no certified allocation found (worst {cert.worst * 1e6:.4g} um)"
    )


def allocate_along(problem: Problem) -> Design:
    """Asymmetric bounds ``[-L, H]`` (``L, H >= 0``) for ``u . error <= limit`` along each
    direction: variables the half-width ``w = (L + H) / 2`` and the offset ``c = (H - L) / 2``,
    ``|c| <= w``; at a pose the first-order worst is ``sum_i a_i c_i + |a_i| w_i`` (linear)."""
    r = problem.requirement.limit
    target = r
    k = len(problem.lo)
    rows: list[np.ndarray] = []
    w, c = problem.hi.copy(), np.zeros(k)
    cert = None
    for _ in range(CERTIFY_ROUNDS):
        if rows:
            w, c = solve_offsets(problem, np.array(rows), target, w, c)
        for _ in range(CUT_ROUNDS):
            value = linear_along(problem.along, c - w, c + w)  # (N, D)
            over = np.argwhere(value > target * (1 + CUT_TOLERANCE))
            if not len(over):
                break
            order = np.argsort(-value[over[:, 0], over[:, 1]])[:CUTS_PER_ROUND]
            for p, d in over[order]:
                a = problem.along[p, d]
                rows.append(np.concatenate([np.abs(a), a]))
            problem.count("cut_rounds")
            problem.counts["cuts"] = len(rows)
            w, c = solve_offsets(problem, np.array(rows), target, w, c)
        else:
            raise InvalidParameterError("allocation", CUT_ROUNDS, "the cutting-plane loop did not converge")
        cert = certify_along(problem, c - w, c + w)
        problem.count("certificates")
        if cert.worst <= r and (cert.worst >= r * (1 - TIGHTNESS) or np.all(w >= problem.hi * (1 - 1e-9))):
            break
        target *= r * (1 - TIGHTNESS / 4) / cert.worst
    assert cert is not None
    if not cert.meets(problem.requirement):
        raise InvalidParameterError(
            "--require", f"{r * 1e6:.4g} um", f"no certified allocation found (worst {cert.worst * 1e6:.4g} um)"
        )
    return Design("allocated", c - w, c + w, problem.cost(w), cert)


def certify_along(problem: Problem, lower: np.ndarray, upper: np.ndarray) -> Certificate:
    """The exact worst case of ``max_u u . error`` over the box, over the workspace: per
    pose, every corner whose first-order value is within twice the remainder of the
    first-order maximum is solved exactly (the worst corner is among them)."""
    n = len(problem.q)
    centre, half = 0.5 * (lower + upper), 0.5 * (upper - lower)
    rho = problem.remainders(centre, half)
    linear = linear_along(problem.along, lower, upper)  # (N, D)
    floor = float(np.max(linear - rho[:, None]))
    error = np.full(n, np.nan)
    upper_bound = linear.max(axis=1) + rho
    exact = np.zeros(n, dtype=bool)
    proven = True
    poses, dirs = np.nonzero(linear + rho[:, None] >= floor)
    for p in np.unique(poses):
        best = -np.inf
        for d in dirs[poses == p]:
            a = problem.along[p, d]
            signs, complete = near_corners(a * half, 2 * rho[p])
            deviations = centre + signs * half
            err, ok = problem.model.exact(problem.q[p : p + 1], deviations[None])
            values = err[0, :, :3] @ problem.requirement.directions[d]  # type: ignore[index]
            proven &= bool(complete and ok.all())
            best = max(best, float(np.max(np.where(ok[0], values, -np.inf))))
        error[p] = best
        exact[p] = True
        upper_bound[p] = best if proven else upper_bound[p]
    if not np.isfinite(error).any():
        raise AssemblyError(
            np.flatnonzero(exact).tolist(),
            "no corner of the tolerance box assembles at the poses that could hold the worst case: "
            "tighten the LOOSEST bounds",
        )
    top = int(np.nanargmax(error))
    worst = float(error[top])
    proven &= bool(np.max(np.where(exact, -np.inf, upper_bound)) <= worst)
    return Certificate(error, upper_bound, exact, worst, top, proven)
