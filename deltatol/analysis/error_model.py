"""What the analysis needs from a robot: the tool error of parameter deviations, at poses.

An error model answers, for poses ``q`` (N, n) and the toleranced parameters:

- ``linear(q)``: (N, d, k) first-order error per unit deviation (d = 3: the tool point [m];
  the rows are the error of the as-built robot's tool point at the same joint values);
- ``exact(q, deviations)``: (N, M, d) the exact error of M as-built variants per pose, and
  (N, M) whether each was solved;
- ``remainder(q, centre, half_width, rotation=False)``: (N,) a bound of ``|exact - linear|``
  of the tool point (or, with ``rotation``, of its rotation vector) over the box
  (Delta-type models: the closed-form second-order term times a safety factor; serial
  chains: a rigorous bound of every order; 0 where the error is affine in the parameters);
- ``tool_points(q)``: (N, 3) the nominal tool points [m];
- ``exactness(lower, upper)``: the parameters whose as-built geometry is first order only.

Implementations: the rod-platform fast path of Delta robots, and Pinocchio for any model.
Pure math, no I/O.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

#: the remainder bound is this many times the second-order Taylor term (room for the third order)
REMAINDER_SAFETY = 2.0
#: an absolute floor of the remainder bound [m]: the exact solves' rounding
REMAINDER_FLOOR = 1e-12


class ErrorModel(Protocol):
    """The tool error of parameter deviations (see the module docstring)."""

    names: list[str]

    def linear(self, q: np.ndarray) -> np.ndarray: ...

    def exact(self, q: np.ndarray, deviations: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...

    def remainder(
        self, q: np.ndarray, centre: np.ndarray, half_width: np.ndarray, rotation: bool = False
    ) -> np.ndarray: ...

    def tool_points(self, q: np.ndarray) -> np.ndarray: ...

    def exactness(self, lower: np.ndarray, upper: np.ndarray) -> list[str]: ...


def hessian_remainder(hessian: np.ndarray, centre: np.ndarray, half_width: np.ndarray) -> np.ndarray:
    """(N,) bound of the second-order term over the box, times ``REMAINDER_SAFETY``, plus the floor.

    ``hessian`` (N, d, k, k) are the second derivatives of the error; over the box
    ``centre +- half_width`` each component's quadratic term is at most
    ``1/2 sum_ij |H_ij| a_i a_j`` with ``a = |centre| + half_width``.
    """
    a = np.abs(centre) + half_width
    per_component = 0.5 * np.einsum("ndij,i,j->nd", np.abs(hessian), a, a)
    bound: np.ndarray = REMAINDER_SAFETY * np.linalg.norm(per_component, axis=1) + REMAINDER_FLOOR
    return bound
