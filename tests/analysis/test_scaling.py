"""No cliff in the worst case: corners that tie within the margin are not listed by the
thousand; what the search gives up is labelled an estimate, and its bound still holds
(brute force over every corner)."""

from __future__ import annotations

import importlib.metadata
import itertools
import time
from pathlib import Path

import numpy as np
import pytest

from deltatol.analysis import worst_case
from deltatol.analysis.corners import search as corner_search
from deltatol.analysis.error_model import hessian_remainder


class _Quadratic:
    """``e(q, d) = A(q) d + 1/2 d^T B(q) d`` per component: exact answers by brute force."""

    def __init__(self, a: np.ndarray, b: np.ndarray) -> None:
        self.a, self.b = a, b

    def linear(self, q: np.ndarray) -> np.ndarray:
        return self.a[q]

    def exact(self, q: np.ndarray, deviations: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a, b = self.a[q], self.b[q]
        e = np.einsum("ndk,nmk->nmd", a, deviations) + 0.5 * np.einsum("ndij,nmi,nmj->nmd", b, deviations, deviations)
        return e, np.ones(e.shape[:2], dtype=bool)

    def remainder(self, q: np.ndarray, centre: np.ndarray, half: np.ndarray, rotation: bool = False) -> np.ndarray:
        return hessian_remainder(self.b[q], centre, half)


def _brute(model: _Quadratic, q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """(N, 2^k) exact error norms of every corner."""
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=len(lower))))
    deviations = 0.5 * (lower + upper) + corners * 0.5 * (upper - lower)
    exact, _ = model.exact(q, np.broadcast_to(deviations, (len(q), *deviations.shape)))
    return np.asarray(np.linalg.norm(exact, axis=2))


def test_wide_ties_are_estimates_within_their_bound() -> None:
    """A remainder so wide that hundreds to thousands of the 4,096 corners of 12 parameters are
    candidates: at most ``2 KEEP[-1]`` are solved per pose, and where the list was given up the
    estimate is some corner's exact error, at most the brute-force maximum, which its bound covers."""
    rng = np.random.default_rng(12)
    n, k = 40, 12
    b = rng.normal(size=(n, 3, k, k)) * 0.5
    model = _Quadratic(rng.normal(size=(n, 3, k)), 0.5 * (b + np.swapaxes(b, 2, 3)))
    lower, upper = -np.full(k, 0.05), np.full(k, 0.05)
    q = np.arange(n)
    found = worst_case.worst_case(model, q, lower, upper, exact_corners=0)
    norms = _brute(model, q, lower, upper)
    best = norms.max(axis=1)
    assert (~found.proven).any()  # the case this test is about
    assert (found.candidates <= 2 * corner_search.KEEP[-1]).all()
    assert np.allclose(found.error[found.proven], best[found.proven], rtol=0, atol=1e-15)
    # an estimate is a real corner's exact error, below the maximum, which the bound covers
    assert np.all(np.isclose(norms, found.error[:, None], rtol=0, atol=1e-14).any(axis=1))
    assert np.all(found.error <= best + 1e-15)
    assert np.all(found.upper_bound >= best - 1e-15)


@pytest.mark.parametrize("g0", [0.0, 0.3])
def test_corners_that_all_tie_are_not_walked(g0: float) -> None:
    """16 generators of which none moves the error at a pose (a rotation that only lengths are
    toleranced on): every one of the 2^16 corners ties; one corner comes back (two with its
    mirror), labelled incomplete, its bound ``|g0| + sum |z_i|``, without a walk over them."""
    n, k = 2000, 16
    z = np.zeros((n, 3, k))
    z[:, 0, :] = 1e-9  # tiny against the margin
    centre = np.zeros((n, 3))
    centre[:, 2] = g0
    t0 = time.perf_counter()
    found = corner_search.search(z, centre, np.full(n, 1e-3))
    elapsed = time.perf_counter() - t0
    assert found.count.max() <= 2 and not found.complete.any()
    assert np.allclose(found.upper_bound, np.hypot(g0, 0.0) + k * 1e-9)
    expected = np.linalg.norm(centre + np.einsum("ndk,nk->nd", z, found.signs[:, 0].astype(float)), axis=1)
    assert np.allclose(found.linear[:, 0], expected)
    assert elapsed < 2.0  # 2,000 x 2^15 corners walked took minutes


UR5 = Path(
    str(
        importlib.metadata.distribution("example-robot-data").locate_file(
            "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
        )
    )
)


@pytest.mark.slow
def test_ur5_fifteen_origin_lengths_no_cliff() -> None:
    """The issue's cliff: 15 origin lengths of the UR5 (none turns the tool) over 2,000 poses took
    minutes and gigabytes in the rotation's worst case (2^14 tied corners per pose solved); now
    about as long as 6 or 20 lengths, and the point is still proven."""
    import deltatol
    from deltatol.analysis.engine import analyze
    from deltatol.tolerance.spec import ToleranceSpec

    robot = deltatol.load(UR5)
    names = [f"{j}.{a}" for a in ("x", "y", "z") for j in robot.actuated][:15]
    spec = ToleranceSpec.symmetric({name: 20e-6 for name in names})
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, size=(2000, 6))
    analyze(robot, spec, q[:20])  # compiled kernels warm
    t0 = time.perf_counter()
    result = analyze(robot, spec, q)
    elapsed = time.perf_counter() - t0
    assert result.worst.proven.all()
    assert result.worst_rotation is not None
    assert result.worst_rotation.candidates.max() <= 2
    # none of these lengths turns the tool: its rotation is zero at every corner
    assert np.nanmax(result.worst_rotation.error) < 1e-12
    assert elapsed < 20.0  # it was over 2 minutes
