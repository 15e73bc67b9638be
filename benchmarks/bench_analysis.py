"""analyze() against baselines measured in the same run (run by hand: python benchmarks/bench_analysis.py).

1. The Delta paper's six arm lengths (+-100 um) over 31^3 poses: analyze's proven worst case
   against the brute force a user would write: every one of the 64 corners solved exactly by
   the equal-rod closed form (three-sphere intersection) compiled with numba, in parallel.
2. All 15 lengths of a revolute Delta (+-30 um) over 31^3 poses: analyze, with its peak memory.
3. Monte Carlo, 10^4 samples at each of the 31^3 poses, 15 lengths: P(|e| <= 100 um) against
   solving every sample exactly with the same compiled solver (timed on 300 poses, scaled).
4. A third-party arm (example-robot-data's UR5), 18 joint-origin parameters over 10^4 poses.
"""

from __future__ import annotations

import importlib.metadata
import itertools
import resource
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import numba
import numpy as np

import deltatol
from deltatol.analysis.engine import analyze
from deltatol.analysis.rod_platform_model import RodPlatformErrorModel
from deltatol.analysis.statistics import probability
from deltatol.tolerance import workspace
from deltatol.tolerance.spec import ToleranceSpec

T = TypeVar("T")
ARMS = [f"upper_arm_{i}" for i in (1, 2, 3)] + [f"lower_arm_{i}" for i in (1, 2, 3)]
LENGTHS = (
    [f"base_radius_{i}" for i in (1, 2, 3)]
    + [f"platform_radius_{i}" for i in (1, 2, 3)]
    + ARMS[:3]
    + [f"lower_arm_{i}{r}" for i in (1, 2, 3) for r in "ab"]
)


@numba.njit(cache=True)
def _centre(
    q: np.ndarray, base: np.ndarray, plat: np.ndarray, phi: np.ndarray, up: np.ndarray, i: int
) -> tuple[float, float, float]:  # pragma: no cover - compiled
    reach = base[i] - plat[i] + up[i] * np.cos(q[i])
    return reach * np.cos(phi[i]), reach * np.sin(phi[i]), -up[i] * np.sin(q[i])


@numba.njit(cache=True)
def _trilaterate(
    q: np.ndarray, base: np.ndarray, plat: np.ndarray, phi: np.ndarray, up: np.ndarray, low: np.ndarray
) -> tuple[float, float, float]:  # pragma: no cover
    """The equal-rod closed form: the platform centre on three spheres, the lower solution."""
    ax, ay, az = _centre(q, base, plat, phi, up, 0)
    bx, by, bz = _centre(q, base, plat, phi, up, 1)
    cx, cy, cz = _centre(q, base, plat, phi, up, 2)
    ex0, ex1, ex2 = bx - ax, by - ay, bz - az
    d = np.sqrt(ex0 * ex0 + ex1 * ex1 + ex2 * ex2)
    ex0, ex1, ex2 = ex0 / d, ex1 / d, ex2 / d
    v0, v1, v2 = cx - ax, cy - ay, cz - az
    ii = ex0 * v0 + ex1 * v1 + ex2 * v2
    ey0, ey1, ey2 = v0 - ii * ex0, v1 - ii * ex1, v2 - ii * ex2
    jj = np.sqrt(ey0 * ey0 + ey1 * ey1 + ey2 * ey2)
    ey0, ey1, ey2 = ey0 / jj, ey1 / jj, ey2 / jj
    ez0, ez1, ez2 = ex1 * ey2 - ex2 * ey1, ex2 * ey0 - ex0 * ey2, ex0 * ey1 - ex1 * ey0
    x = (low[0] ** 2 - low[1] ** 2 + d * d) / (2 * d)
    y = (low[0] ** 2 - low[2] ** 2 + ii * ii + jj * jj - 2 * ii * x) / (2 * jj)
    z = np.sqrt(max(low[0] ** 2 - x * x - y * y, 0.0)) * (-1.0 if ez2 > 0 else 1.0)
    return (
        ax + x * ex0 + y * ey0 + z * ez0,
        ay + x * ex1 + y * ey1 + z * ez1,
        az + x * ex2 + y * ey2 + z * ez2,
    )


@numba.njit(parallel=True, cache=True)
def _closed_form_worst(
    q: np.ndarray, base: np.ndarray, plat: np.ndarray, phi: np.ndarray, upper: np.ndarray, lower: np.ndarray
) -> np.ndarray:  # pragma: no cover - compiled
    """Largest |p(corner) - p(nominal)| over corners (rows of upper/lower (M, 3); row 0 nominal)."""
    n, m = q.shape[0], upper.shape[0]
    out = np.zeros(n)
    for a in numba.prange(n):
        x0, y0, z0 = _trilaterate(q[a], base, plat, phi, upper[0], lower[0])
        worst = 0.0
        for j in range(1, m):
            x, y, z = _trilaterate(q[a], base, plat, phi, upper[j], lower[j])
            worst = max(worst, np.sqrt((x - x0) ** 2 + (y - y0) ** 2 + (z - z0) ** 2))
        out[a] = worst
    return out


#: runs of each side of a comparison; the best of them is reported
REPEATS = 3


def _best(run: Callable[[], T]) -> tuple[float, T]:
    """The shortest of ``REPEATS`` runs [s] and the last result."""
    best = np.inf
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        out = run()
        best = min(best, time.perf_counter() - t0)
    return best, out


def six_arm_lengths() -> None:
    robot = deltatol.load("delta_revolute")
    q = workspace.joint_grid(robot).q
    spec = ToleranceSpec.symmetric({n: 100e-6 for n in ARMS})
    analyze(robot, spec, q[:50])  # warm-up (numba, caches)
    t_analyze, result = _best(lambda: analyze(robot, spec, q))
    geom = robot.closed_form()
    signs = np.array(list(itertools.product((-1.0, 1.0), repeat=6)))
    upper = np.vstack([geom.upper_arm, geom.upper_arm + 100e-6 * signs[:, :3]])
    lower = np.vstack([geom.lower_arm, geom.lower_arm + 100e-6 * signs[:, 3:]])
    args = (geom.base_radius, geom.platform_radius, geom.leg_angle, upper, lower)
    _closed_form_worst(q[:10], *args)  # compile
    t_brute, brute = _best(lambda: _closed_form_worst(q, *args))
    print(
        f"six arm lengths, {len(q)} poses (best of {REPEATS} each): analyze {t_analyze:.2f} s "
        f"({result.worst.proven.mean():.0%} proven), "
        f"numba closed-form brute force over 64 corners {t_brute:.2f} s "
        f"({t_brute / (65 * len(q)) * 1e9:.0f} ns per exact case): ratio {t_brute / t_analyze:.2f}; "
        f"largest difference {np.abs(result.worst.error - brute).max():.1e} m; worst {brute.max() * 1e6:.2f} um"
    )


def fifteen_lengths() -> None:
    robot = deltatol.load("delta_revolute")
    q = workspace.joint_grid(robot).q
    spec = ToleranceSpec.symmetric({n: 30e-6 for n in LENGTHS})
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    result = analyze(robot, spec, q)
    elapsed = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    print(
        f"15 lengths, {len(q)} poses: {elapsed:.2f} s ({_stages(result.timings)}), "
        f"peak memory {peak / 1024:.0f} MB (was {before / 1024:.0f}); {result.worst.proven.mean():.1%} proven; "
        f"worst {np.nanmax(result.worst.error) * 1e6:.2f} um"
    )


def monte_carlo() -> None:
    robot = deltatol.load("delta_revolute")
    q = workspace.joint_grid(robot).q
    spec = ToleranceSpec.symmetric({n: 30e-6 for n in LENGTHS})
    model = RodPlatformErrorModel.for_robot(robot, LENGTHS)
    assert model is not None
    probability(model, q[:20], spec, 100e-6, 100)  # warm-up
    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    result = probability(model, q, spec, 100e-6, 10_000)
    elapsed = time.perf_counter() - t0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    sub = q[:: len(q) // 300][:300]
    deviations = np.random.default_rng(0).uniform(-30e-6, 30e-6, size=(10_000, len(LENGTHS)))
    t0 = time.perf_counter()
    for lo in range(0, len(sub), 20):  # bounded memory, as probability() does
        model.exact(sub[lo : lo + 20], np.broadcast_to(deviations, (len(sub[lo : lo + 20]), *deviations.shape)))
    every = (time.perf_counter() - t0) * len(q) / len(sub)
    print(
        f"Monte Carlo 10^4 x {len(q)} poses, 15 lengths: {elapsed:.1f} s, peak memory {peak / 1024:.0f} MB "
        f"(was {before / 1024:.0f}); {result.solved.sum() / result.samples.sum():.2%} of the samples solved; "
        f"solving every sample (scaled from {len(sub)} poses): {every:.0f} s: ratio {every / elapsed:.1f}"
    )


def serial_arm() -> None:
    dist = importlib.metadata.distribution("example-robot-data")
    urdf = Path(
        str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"))
    )
    robot = deltatol.load(urdf)
    names = [f"{j}.{a}" for j in robot.actuated for a in ("x", "y", "z")]
    spec = ToleranceSpec.symmetric({n: 50e-6 for n in names})
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, size=(10_000, 6))
    t0 = time.perf_counter()
    result = analyze(robot, spec, q)
    elapsed = time.perf_counter() - t0
    print(
        f"UR5, 18 origin lengths, 10^4 poses: {elapsed:.1f} s ({_stages(result.timings)}); "
        f"{result.worst.proven.mean():.0%} proven"
    )


def _stages(timings: dict[str, float]) -> str:
    return ", ".join(f"{k} {v:.2f} s" for k, v in timings.items())


if __name__ == "__main__":
    six_arm_lengths()
    fifteen_lengths()
    monte_carlo()
    serial_arm()
