"""analyze() against baselines measured in the same run (run by hand: python benchmarks/bench_analysis.py).

1. The Delta paper's six arm lengths (+-100 um) over 31^3 poses: analyze's proven worst case
   against the brute force a user would write: every one of the 64 corners solved exactly by
   the vectorised rod-platform solver at every pose.
2. All 15 lengths of a revolute Delta (+-30 um) over 31^3 poses: analyze, with its peak memory.
3. A third-party arm (example-robot-data's UR5), 18 joint-origin parameters over 10^4 poses.
"""

from __future__ import annotations

import importlib.metadata
import itertools
import resource
import time
from pathlib import Path

import numpy as np

import deltatol
from deltatol import rod_platform, workspace
from deltatol.analysis.engine import analyze
from deltatol.tolerance import ToleranceSpec

ARMS = [f"upper_arm_{i}" for i in (1, 2, 3)] + [f"lower_arm_{i}" for i in (1, 2, 3)]
LENGTHS = (
    [f"base_radius_{i}" for i in (1, 2, 3)]
    + [f"platform_radius_{i}" for i in (1, 2, 3)]
    + ARMS[:3]
    + [f"lower_arm_{i}{r}" for i in (1, 2, 3) for r in "ab"]
)


def six_arm_lengths() -> None:
    robot = deltatol.load("delta_revolute")
    q = workspace.joint_grid(robot).q
    spec = ToleranceSpec.symmetric({n: 100e-6 for n in ARMS})
    analyze(robot, spec, q[:50])  # warm-up (numba, caches)
    t0 = time.perf_counter()
    result = analyze(robot, spec, q)
    t_analyze = time.perf_counter() - t0
    geom = robot.rod_platform
    assert geom is not None
    t0 = time.perf_counter()
    rates = rod_platform.parameter_rates(robot, ARMS)
    corners = np.array(list(itertools.product((-1.0, 1.0), repeat=6))) * 100e-6
    built = rod_platform.perturbed(geom, rates, corners)
    points, _, _ = rod_platform.forward(built, q)
    nominal, _, _ = rod_platform.forward(geom, q)
    brute = np.linalg.norm(points - nominal[None], axis=2).max(axis=0)
    t_brute = time.perf_counter() - t0
    print(
        f"six arm lengths, {len(q)} poses: analyze {t_analyze:.2f} s ({result.worst.proven.mean():.0%} proven), "
        f"brute force over 64 corners {t_brute:.2f} s: ratio {t_brute / t_analyze:.2f}; "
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
        f"15 lengths, {len(q)} poses: {elapsed:.1f} s ({_stages(result.timings)}), "
        f"peak memory {peak / 1024:.0f} MB (was {before / 1024:.0f}); {result.worst.proven.mean():.1%} proven; "
        f"worst {np.nanmax(result.worst.error) * 1e6:.2f} um"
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
    return ", ".join(f"{k} {v:.1f} s" for k, v in timings.items())


if __name__ == "__main__":
    six_arm_lengths()
    serial_arm()
    fifteen_lengths()
