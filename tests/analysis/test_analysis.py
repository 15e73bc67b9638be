"""The analysis engine's math on models with known answers (brute force, closed forms)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from deltatol.analysis import contributions, statistics, worst_case
from deltatol.analysis.error_model import hessian_remainder
from deltatol.tolerance.spec import Tolerance, ToleranceSpec


class QuadraticModel:
    """``e(q, d) = A(q) d + 1/2 d^T B(q) d`` per component: exact answers by brute force."""

    def __init__(self, a: np.ndarray, b: np.ndarray) -> None:
        self.a, self.b = a, b  # (N, 3, k), (N, 3, k, k) symmetric
        self.names = [f"p{i}" for i in range(a.shape[2])]

    def linear(self, q: np.ndarray) -> np.ndarray:
        return self.a[q]

    def exact(self, q: np.ndarray, deviations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a, b = self.a[q], self.b[q]
        e = np.einsum("ndk,nmk->nmd", a, deviations) + 0.5 * np.einsum("ndij,nmi,nmj->nmd", b, deviations, deviations)
        return e, np.ones(e.shape[:2], dtype=bool)

    def remainder(
        self, q: np.ndarray, centre: np.ndarray, half_width: np.ndarray, rotation: bool = False
    ) -> np.ndarray:
        return hessian_remainder(self.b[q], centre, half_width)


def _model(n: int, k: int, curvature: float, seed: int) -> QuadraticModel:
    rng = np.random.default_rng(seed)
    a = rng.normal(size=(n, 3, k))
    b = rng.normal(size=(n, 3, k, k)) * curvature
    return QuadraticModel(a, 0.5 * (b + np.swapaxes(b, 2, 3)))


# the curvature leaves up to 46, 99 and 148 corners within the margin: every one listed (at most
# ``search.KEEP[-1]`` are; wider ties are estimates, tests/analysis/test_scaling.py)
@pytest.mark.parametrize(("k", "asymmetric", "curvature"), [(6, False, 0.5), (10, True, 0.1), (12, False, 0.1)])
def test_worst_case_is_the_brute_force_maximum(k: int, asymmetric: bool, curvature: float) -> None:
    n = 60
    model = _model(n, k, curvature=curvature, seed=k)
    lower = -np.full(k, 0.05)
    upper = np.full(k, 0.05) + (0.03 if asymmetric else 0.0)
    q = np.arange(n)
    result = worst_case.worst_case(model, q, lower, upper, exact_corners=0)  # the bounded search
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=k)))
    deviations = 0.5 * (lower + upper) + corners * 0.5 * (upper - lower)
    exact, _ = model.exact(q, np.broadcast_to(deviations, (n, *deviations.shape)))
    norms = np.linalg.norm(exact, axis=2)
    assert result.proven.all()
    assert np.allclose(result.error, norms.max(axis=1), rtol=0, atol=1e-15)
    # the curvature matters: at some poses the first-order worst corner is not the exact one
    linear = np.linalg.norm(np.einsum("ndk,mk->nmd", model.a, deviations), axis=2)
    assert (np.argmax(linear, axis=1) != np.argmax(norms, axis=1)).any()
    assert np.all(result.error >= np.linalg.norm(result.vector, axis=1) - 1e-15)


@pytest.mark.parametrize(
    ("limit", "block"), [(0, 16), (10**6, 16), (10**6, 1 << 14)], ids=["kernel", "numpy-blocks", "numpy"]
)
def test_moments_kernel_against_numpy(monkeypatch: pytest.MonkeyPatch, limit: int, block: int) -> None:
    """The moments (mean, covariance, variance shares), compiled or by numpy's blocks (a small
    job's path), equal numpy's products of the point rows of a (N, 6, k) Jacobian, with
    asymmetric bounds (a nonzero mean)."""
    monkeypatch.setattr(statistics, "NUMPY_MOMENTS", limit)
    monkeypatch.setattr(statistics, "_BLOCK", block)  # 50 poses in 4 blocks, the last one short
    rng = np.random.default_rng(8)
    k = 7
    spec = ToleranceSpec(tuple(Tolerance(f"p{i}", -rng.uniform(1, 3), rng.uniform(1, 3)) for i in range(k)))
    g = rng.normal(size=(50, 6, k))
    mom = statistics.moments(g, spec)
    point = g[:, :3]
    var = np.array([statistics.variance(t) for t in spec.tolerances])
    np.testing.assert_allclose(mom.mean, np.einsum("ndk,k->nd", point, spec.centre), rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(mom.covariance, np.einsum("ndk,k,nek->nde", point, var, point), rtol=1e-13)
    np.testing.assert_allclose(mom.parts, (point**2).sum(axis=1) * var, rtol=1e-13)
    assert np.abs(mom.mean).min() > 0


def test_moments_and_monte_carlo_against_closed_forms() -> None:
    """One uniform parameter, e = a d: P(|e| <= r) = min(1, r / (|a| w)); RSS = |a| w / sqrt(3)."""
    n, w, r = 200, 0.1, 0.05
    rng = np.random.default_rng(3)
    a = rng.uniform(0.2, 2.0, size=(n, 3, 1))
    model = QuadraticModel(a, np.zeros((n, 3, 1, 1)))
    spec = ToleranceSpec((Tolerance("p0", -w, w),))
    mom = statistics.moments(a, spec)
    length = np.linalg.norm(a[:, :, 0], axis=1)
    assert np.allclose(mom.rss, length * w / np.sqrt(3), rtol=1e-12)
    prob = statistics.probability(model, np.arange(n), spec, r, samples=4000, seed=1, chunk=50_000)
    truth = np.minimum(1.0, r / (length * w))
    inside = (prob.p_low <= truth) & (truth <= prob.p_high)
    assert inside.mean() >= 0.9  # a 95 % interval
    assert np.allclose(prob.rms, mom.rss, rtol=0.05)
    assert (prob.failed == 0).all() and (prob.samples == 4000).all()


def test_truncated_normal_variance_and_contributions() -> None:
    tol = Tolerance("p", -3e-5, 3e-5, "truncnormal", 1e-5)
    draws = np.random.default_rng(0).normal(0, 1e-5, 2_000_000)
    draws = draws[np.abs(draws) <= 3e-5]
    assert statistics.variance(tol) == pytest.approx(draws.var(), rel=0.01)
    # contributions add up to the first-order worst error and rank by size
    g = np.zeros((2, 3, 3))
    g[1, 0] = [1.0, 2.0, -0.5]
    half = np.array([1e-5, 1e-5, 1e-5])
    signs = np.array([[1.0, 1.0, 1.0], [1.0, 1.0, -1.0]])
    error = np.array([0.0, 3.5e-5])
    parts = (g**2).sum(axis=1) * half**2 / 3
    c = contributions.contributions(g, np.zeros(3), half, signs, error, parts)
    assert c.pose == 1
    assert np.allclose(c.worst_case, [1e-5, 2e-5, 0.5e-5])
    assert c.worst_case.sum() == pytest.approx(3.5e-5)
    assert list(c.rank) == [2, 1, 3]
    assert c.percent_variance.sum() == pytest.approx(100.0)
