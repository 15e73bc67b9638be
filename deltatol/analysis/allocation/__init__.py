"""Tolerance allocation: the cheapest tolerances whose tool error meets a requirement everywhere.

The inverse of the analysis: given free parameters, each with a range of achievable
tolerances ``[tightest, loosest]`` (half-widths, [m] or [rad]) and a cost ``c_i(t)``, and a
requirement on the tool point at every pose of a workspace, find the tolerances of least total
cost that meet it, and certify them on the exact model.

Requirements (``Requirement``):

- **worst case** (``kind="worst-case"``): at every pose the exact worst case of ``|error|``
  over the allocated box is at most ``limit``; symmetric tolerances ``+-t_i``;
- **along directions** (``directions``): the same on the components ``u . error`` (``+z``: a
  one-sided requirement, ``z``: both signs), where bounds may be asymmetric
  (``lower_i <= 0 <= upper_i``): a parameter whose error along ``u`` keeps one sign over the
  workspace can put its whole zone on the harmless side;
- **statistical** (``kind="statistical"``): at every pose ``P(|error| <= limit) >= probability``
  under each parameter's distribution (its shape fixed, its width the allocated one).

Cost (``CostModel``): the reciprocal-power family of the tolerance-cost literature,
``c(t) = a + b / (t / unit)^k`` with ``t`` the half-width in micrometres (lengths) or
microradians (angles); defaults ``a = 0, b = 1, k = 1`` (the reciprocal rule). Sources:
Sutherland & Roth (1975), "Mechanism design: accounting for manufacturing tolerances and costs
in function generating problems", ASME J. Eng. Ind. 97(1):283-286 (the reciprocal power law);
Chase, Greenwood, Loosli & Hauglund (1990), "Least cost tolerance allocation for mechanical
assemblies with automated process selection", Manufacturing Review 3(1):49-59 (the family
beside the exponential and reciprocal-square rules). Fit ``a, b, k`` to your shop's data.

Method (worst case; the tests check each step against an independent computation):

1. First order: the worst error at pose ``p`` over ``+-t`` is ``f_p(t) = max_s |G_p diag(t) s|
   = max_{|u|=1} sum_i t_i |u . g_pi|`` (the zonotope's support), convex and positively
   homogeneous in ``t``. Each direction ``u`` gives a linear cut ``sum_i t_i |u . g_pi| <= r'``
   that every feasible ``t`` satisfies. A cutting-plane loop (Kelley) solves the convex
   program ``min sum c_i(t_i)`` over the cuts (scipy SLSQP in ``log t``: a geometric program), evaluates
   ``f_p`` at every pose by a compiled fixed-point ascent (warm-started from the last round's
   directions), adds the cuts of the most violated poses, and stops when no pose exceeds the
   target ``r'``.
2. Certificate on the exact model: a proven upper bound of ``f_p`` at every pose (the support
   over a geodesic direction set of covering angle ``theta``, divided by ``cos theta``) plus
   the model's remainder rules out every pose that cannot hold the workspace's worst; the
   rest go through ``worst_case`` (the proven exact worst corner). The workspace maximum is
   exact: no pose left out can exceed it.
3. Tight: if the certified worst ``W`` is above the requirement, or more than
   ``TIGHTNESS`` below it, the first-order target becomes ``r' * r (1 - TIGHTNESS/4) / W``
   (the worst corners' directions are added as cuts) and steps 1-2 run again.

Statistical: the first-order covariance ``C_p(t) = sum_i v_i t_i^2 g_pi g_pi^T`` (``v_i`` the
variance of a unit-half-width deviation of that shape) must satisfy ``u^T C_p u <= (r /
chi_3(p))^2`` for every direction: cuts linear in ``t^2``, the same loop. Then a scale on the
allocated shape is bisected on Monte Carlo of the exact model (``statistics.probability``,
common random numbers) until the lowest 95 % Wilson bound over the workspace meets the
probability. Pure math, no I/O.

The modules: ``problem`` (the cost model, the free parameters, the requirement, the shared
state), ``program`` (the convex programs), ``worst_case`` and ``statistical`` (the two
allocations and their certificates), ``rules`` (the uniform and proportional rules), ``result``
(what is returned) and ``entry`` (``allocate``).
"""

from __future__ import annotations

from deltatol.analysis.allocation.entry import Progress, allocate
from deltatol.analysis.allocation.problem import (
    COARSE_LEVEL,
    COST_UNIT,
    FINE_LEVEL,
    KINDS,
    STATISTICAL,
    TIGHTNESS,
    UNIT_VARIANCE,
    WORST_CASE,
    CostModel,
    FreeParameter,
    Requirement,
)
from deltatol.analysis.allocation.result import BINDING, NOT_SOLVED, Allocation, Certificate, Design
from deltatol.analysis.allocation.worst_case import first_order_bound, first_order_worst

__all__ = [
    "BINDING",
    "COARSE_LEVEL",
    "COST_UNIT",
    "FINE_LEVEL",
    "KINDS",
    "NOT_SOLVED",
    "STATISTICAL",
    "TIGHTNESS",
    "UNIT_VARIANCE",
    "WORST_CASE",
    "Allocation",
    "Certificate",
    "CostModel",
    "Design",
    "FreeParameter",
    "Progress",
    "Requirement",
    "allocate",
    "first_order_bound",
    "first_order_worst",
]
