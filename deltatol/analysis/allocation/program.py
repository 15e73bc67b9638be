"""The first-order convex programs of an allocation and the one-dimensional searches.

``solve``: ``min sum c_i(t_i)`` over linear cuts in ``t`` or ``t^2``, by SLSQP in ``log t`` (a
geometric program's convex form); ``solve_offsets``: the same with asymmetric zones (half-width
and offset); ``Cuts`` the cuts without duplicates; ``bisect`` and ``largest_scale`` the
largest feasible scale of a one-scale rule.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy import optimize

from deltatol.analysis.allocation.problem import ACTIVE_CUT, WORST_CASE, Problem
from deltatol.errors import InvalidParameterError


class Cuts:
    """Linear cuts ``a @ t <= target`` (rows), without duplicates."""

    def __init__(self, k: int) -> None:
        self.rows: list[np.ndarray] = []
        self._seen: set[bytes] = set()
        self.k = k

    def add(self, row: np.ndarray) -> None:
        """Add the cut ``row`` (k,) unless one of the same direction is there."""
        key = np.round(row / max(float(np.abs(row).max()), 1e-300), 12).tobytes()
        if key not in self._seen:
            self._seen.add(key)
            self.rows.append(np.asarray(row, dtype=float))

    def __len__(self) -> int:
        return len(self.rows)

    @property
    def matrix(self) -> np.ndarray:
        """(C, k) the cuts."""
        return np.array(self.rows).reshape(-1, self.k)


def solve(problem: Problem, cuts: np.ndarray, target: float, power: int, start: np.ndarray) -> np.ndarray:
    """(k,) the half-widths [m or rad] of ``min sum c_i(t_i)`` subject to ``cuts @ t**power <=
    target**power`` (``target`` [m]) within the ranges, from ``start``."""
    lo, hi = problem.lo, problem.hi
    scale = hi**power
    matrix = cuts * scale[None, :] / target**power  # in z = t**power / hi**power: matrix @ z <= 1
    lowest = (lo / hi) ** power
    if (matrix @ lowest).max() > 1 + 1e-9:
        worst = float((matrix @ lowest).max()) ** (1 / power) * target
        raise InvalidParameterError(
            "--require",
            f"{problem.requirement.limit * 1e6:.4g} um",
            f"cannot be met within the ranges: with every free parameter at its tightest the first-order "
            f"{'worst case' if problem.requirement.kind == WORST_CASE else 'error scale'} reaches "
            f"{worst * 1e6:.4g} um against a target of {target * 1e6:.4g} um; loosen the requirement, "
            "tighten the TIGHTEST bounds or free more parameters",
        )
    kappa = np.array([c.k for c in problem.costs]) / power
    weight = np.array([c.b * (h / c.unit) ** (-c.k) for c, h in zip(problem.costs, hi, strict=True)])
    weight = weight / weight.sum()

    def log_objective(y: np.ndarray) -> tuple[float, np.ndarray]:
        """The cost in ``y = log z`` (a geometric program's convex form)."""
        terms = weight * np.exp(-kappa * y)
        return float(terms.sum()), -kappa * terms

    z = np.clip((start / hi) ** power, lowest, 1.0)
    # SLSQP on the cuts that are near active at the start; a cut it left out and the result
    # violates joins, and the program is solved again (every cut holds at the end)
    use = (matrix @ z) >= ACTIVE_CUT * (matrix @ z).max()
    for _ in range(len(matrix)):
        part = matrix[use]
        z0 = z.copy()
        excess = (part @ z0).max()
        if excess > 1:
            z0 = np.maximum(z0 / excess, lowest)
        result = optimize.minimize(
            log_objective,
            np.log(z0),
            jac=True,
            method="SLSQP",
            bounds=list(zip(np.log(lowest), np.zeros_like(lowest), strict=True)),
            constraints=[{"type": "ineq", "fun": log_cut, "jac": log_cut_jacobian, "args": (part,)}],
            options={"maxiter": 500, "ftol": 1e-12},
        )
        problem.count("solver_iterations", int(result.nit))
        z = np.clip(np.exp(result.x), lowest, 1.0)
        violated = (matrix @ z > 1 + 1e-9) & ~use
        if not violated.any():
            break
        use |= violated
    excess = (matrix @ z).max()
    if excess > 1:  # SLSQP's own feasibility tolerance: stay inside the cuts
        z = np.maximum(z / excess, lowest)
    return np.asarray(hi * z ** (1.0 / power))


def solve_offsets(
    problem: Problem, rows: np.ndarray, target: float, w0: np.ndarray, c0: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The half-widths ``w`` and offsets ``c`` [m or rad] of ``min sum c_i(w_i)`` subject to
    ``rows @ [w, c] <= target`` [m], ``tightest <= w <= loosest``, ``|c| <= w``."""
    k = len(problem.lo)
    hi = problem.hi
    lowest = problem.lo / hi
    matrix = rows * np.concatenate([hi, hi])[None, :] / target  # variables x = [w, c] / hi
    if (matrix[:, :k] @ lowest - np.abs(matrix[:, k:]) @ lowest).max() > 1 + 1e-9:
        raise InvalidParameterError(
            "--require",
            f"{problem.requirement.limit * 1e6:.4g} um",
            "cannot be met within the ranges even with every free parameter at its tightest and its zone "
            "on the harmless side; loosen the requirement or tighten the TIGHTEST bounds",
        )
    box = np.zeros((2 * k, 2 * k))  # c - w <= 0 and -c - w <= 0
    box[:k, :k] = box[k:, :k] = -np.eye(k)
    box[:k, k:] = np.eye(k)
    box[k:, k:] = -np.eye(k)
    kappa = np.array([cm.k for cm in problem.costs])
    weight = np.array([cm.b * (h / cm.unit) ** (-cm.k) for cm, h in zip(problem.costs, hi, strict=True)])
    weight = weight / weight.sum()

    def objective(x: np.ndarray) -> tuple[float, np.ndarray]:
        z = np.maximum(x[:k], 1e-300)
        terms = weight * z ** (-kappa)
        return float(terms.sum()), np.concatenate([-kappa * terms / z, np.zeros(k)])

    x0 = np.concatenate([np.clip(w0 / hi, lowest, 1.0), c0 / hi])
    result = optimize.minimize(
        objective,
        x0,
        jac=True,
        method="SLSQP",
        bounds=[*zip(lowest, np.ones(k), strict=True), *([(-1.0, 1.0)] * k)],
        constraints=[
            {"type": "ineq", "fun": lambda x: 1.0 - matrix @ x, "jac": lambda x: -matrix},
            {"type": "ineq", "fun": lambda x: -box @ x, "jac": lambda x: -box},
        ],
        options={"maxiter": 500, "ftol": 1e-12},
    )
    x = result.x
    w = np.clip(x[:k], lowest, 1.0)
    c = np.clip(x[k:], -w, w)
    # stay inside the cuts: shrink the zones toward the harmless side until feasible
    excess = (matrix @ np.concatenate([w, c])).max()
    if excess > 1:
        scale = 1.0 / excess
        w, c = np.maximum(w * scale, lowest), c * scale
        c = np.clip(c, -w, w)
    return w * hi, c * hi


def bisect(ok: Callable[[float], bool], low: float, high: float, steps: int = 60) -> float:
    """The largest ``s`` in ``[low, high]`` with ``ok(s)`` (``ok`` monotone, true at ``low``), to
    ``steps`` halvings."""
    if ok(high):
        return high
    for _ in range(steps):
        mid = 0.5 * (low + high)
        if ok(mid):
            low = mid
        else:
            high = mid
        if high - low <= 1e-9 * high:
            break
    return low


def log_cut(y: np.ndarray, cuts: np.ndarray) -> np.ndarray:
    """``-log(cuts @ exp(y)) >= 0``: the cuts ``cuts @ z <= 1`` in log variables (convex)."""
    return np.asarray(-np.log(cuts @ np.exp(y)))


def log_cut_jacobian(y: np.ndarray, cuts: np.ndarray) -> np.ndarray:
    """The Jacobian of ``log_cut`` in ``y``."""
    z = np.exp(y)
    return np.asarray(-(cuts * z[None, :]) / (cuts @ z)[:, None])


def largest_scale(value: Callable[[float], float], target: float, top: float) -> float:
    """The largest ``s`` in ``[0, top]`` with ``value(s) <= target`` (``value`` nondecreasing,
    within ``target`` at 0): Brent's root of ``value - target``, stepped back onto the feasible side."""
    if value(top) <= target:
        return top
    root = optimize.brentq(lambda s: value(s) - target, 0.0, top, xtol=1e-12 * top, rtol=1e-10)
    while root > 0 and value(root) > target:
        root *= 1 - 1e-9
    return float(root)
