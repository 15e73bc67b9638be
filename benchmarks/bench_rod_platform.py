"""Speed of the rod-platform fast path against Pinocchio's closed-loop FK (run by hand).

    python benchmarks/bench_rod_platform.py

The revolute Delta's 31^3 motor grid x the 64 corners of its six arm lengths (+-50 um; equal
rods, so the equal-rod start guess is already the solution), then 64 variants with all 15
geometric parameters of each rod and leg at +-50 um (unequal rods: Newton on every row).
Baseline: ``robot.fk`` of each as-built variant on contiguous poses of the grid (Pinocchio's
Newton warm-started from the previous pose, as along a path), per (variant, pose).
"""

from __future__ import annotations

import itertools
import time

import numpy as np

import deltatol
from deltatol.kinematics import rod_platform
from deltatol.studies import delta_tolerance as dt

ALL_LENGTHS = [
    *(f"base_radius_{i}" for i in (1, 2, 3)),
    *(f"platform_radius_{i}" for i in (1, 2, 3)),
    *(f"upper_arm_{i}" for i in (1, 2, 3)),
    *(f"lower_arm_{i}{s}" for i in (1, 2, 3) for s in "ab"),
]


def _best(fn: object, repeats: int = 3) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()  # type: ignore[operator]
        times.append(time.perf_counter() - start)
    return min(times)


def _pinocchio_per_case(robot: deltatol.Robot, names: list[str], deviations: np.ndarray, q: np.ndarray) -> float:
    variants = [
        robot.variant(**{n: robot.parameters[n] + d for n, d in zip(names, row, strict=True)}) for row in deviations
    ]
    for v in variants:  # warm up (assembly at home is done in load)
        v.fk(q[:1])
    start = time.perf_counter()
    for v in variants:
        v.fk(q)
    return (time.perf_counter() - start) / (len(variants) * len(q))


def main() -> None:
    robot = deltatol.load("delta_revolute")
    geom = robot.rod_platform
    assert geom is not None
    q = dt.motor_grid(robot, 31)
    contiguous = q[:300]  # consecutive grid poses: Pinocchio warm-starts from the previous one

    corners = np.array(list(itertools.product([-1.0, 1.0], repeat=6))) * 50e-6
    rates = rod_platform.parameter_rates(robot, list(dt.ARM_LENGTHS))
    batch = rod_platform.perturbed(geom, rates, corners)
    seconds = _best(lambda: rod_platform.forward(batch, q))
    cases = len(corners) * len(q)
    ours = seconds / cases
    pin_case = _pinocchio_per_case(robot, list(dt.ARM_LENGTHS), corners[:4], contiguous)
    print(
        f"arm-length corners: forward() on {len(corners)} variants x {len(q)} poses = {cases:,} cases in "
        f"{seconds:.2f} s ({ours * 1e9:.0f} ns per case); Pinocchio fk {pin_case * 1e6:.1f} us per case "
        f"-> {pin_case / ours:.0f}x"
    )

    rng = np.random.default_rng(0)
    deviations = rng.choice([-1.0, 1.0], size=(64, len(ALL_LENGTHS))) * 50e-6
    rates_all = rod_platform.parameter_rates(robot, ALL_LENGTHS)
    batch_all = rod_platform.perturbed(geom, rates_all, deviations)
    seconds = _best(lambda: rod_platform.forward(batch_all, q), repeats=1)
    ours = seconds / cases
    _, _, ok = rod_platform.forward(batch_all[:2], contiguous)
    assert ok.all()
    pin_case = _pinocchio_per_case(robot, ALL_LENGTHS, deviations[:4], contiguous)
    print(
        f"all 15 lengths (unequal rods, Newton on every row): {cases:,} cases in {seconds:.2f} s "
        f"({ours * 1e9:.0f} ns per case); Pinocchio fk {pin_case * 1e6:.1f} us per case -> {pin_case / ours:.0f}x"
    )


if __name__ == "__main__":
    main()
