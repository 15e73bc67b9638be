"""Per-pose cost of fk, jacobian and ik for each bundled model (run by hand).

Deltas: Pinocchio closed-loop solves against the vectorised closed form, the ratio measured
in the same run. The revolute Delta runs over the Delta paper's 31^3 grid of motor angles
(-40..80 deg). The prismatic Delta runs over 31^3 slider triples whose platform points fill a
31^3 Cartesian grid (x, y in -60..60 mm, z in -50..150 mm): a box of the slider range itself
(0..0.4 m each) holds poses with nearly horizontal rods, where the real parallelograms meet
constraint singularities the 3-DOF closed form cannot see. Arms: Pinocchio on 29,791 seeded
random poses.

    python benchmarks/bench_kinematics.py [--ik-stride 8]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import deltatol
from deltatol.kinematics import closed_form


def grid(robot: deltatol.Robot, n: int = 31) -> np.ndarray:
    axes = [np.linspace(lo, hi, n) for lo, hi in zip(robot.lower, robot.upper, strict=True)]
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, len(axes))


def prismatic_grid(geom: closed_form.DeltaGeometry, n: int = 31) -> np.ndarray:
    axes = [np.linspace(-0.06, 0.06, n), np.linspace(-0.06, 0.06, n), np.linspace(-0.05, 0.15, n)]
    points = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    q, ok = closed_form.inverse(geom, points)
    return q[ok]


def timed(fn, *args):  # type: ignore[no-untyped-def]
    start = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - start


def us(seconds: float, n: int) -> str:
    return f"{seconds / n * 1e6:9.2f} us/pose"


def bench_delta(name: str, ik_stride: int) -> None:
    robot = deltatol.load(name)
    geom = robot.closed_form()
    q = grid(robot) if robot.name == "delta_revolute" else prismatic_grid(geom)
    n = len(q)
    sol, t_fk = timed(robot.solve_fk, q)
    ok = sol.ok
    (p_cf, ok_cf), t_fk_cf = timed(closed_form.forward, geom, q)
    jac, t_jac = timed(robot.jacobian, q[ok])
    jac_cf, t_jac_cf = timed(closed_form.jacobian, geom, q[ok])
    sub = np.flatnonzero(ok)[::ik_stride]
    ik, t_ik = timed(robot.solve_ik, sol.value[sub])
    _, t_ik_cf = timed(closed_form.inverse, geom, sol.value[ok])
    print(f"\n{name}: {n} grid poses, {ok.sum()} assemble (closed form: {ok_cf.sum()})")
    print(f"  fk        pinocchio {us(t_fk, n)}   closed form {us(t_fk_cf, n)}   ratio {t_fk / t_fk_cf:8.0f}x")
    print(
        f"  jacobian  pinocchio {us(t_jac, ok.sum())}   closed form {us(t_jac_cf, ok.sum())}   "
        f"ratio {t_jac / t_jac_cf:8.0f}x"
    )
    print(
        f"  ik        pinocchio {us(t_ik, len(sub))}   closed form {us(t_ik_cf, ok.sum())}   "
        f"ratio {(t_ik / len(sub)) / (t_ik_cf / ok.sum()):8.0f}x   (pinocchio on every {ik_stride}th pose)"
    )
    print(
        f"  agreement: fk {np.nanmax(np.abs(sol.value[ok] - p_cf[ok])):.2e} m, "
        f"jacobian {np.abs(jac - jac_cf).max():.2e}, ik {np.nanmax(np.abs(ik.value - q[sub])):.2e}, "
        f"ik failures {int((~ik.ok).sum())}"
    )


def bench_arm(name: str, n: int, ik_stride: int) -> None:
    robot = deltatol.load(name)
    q = np.random.default_rng(0).uniform(robot.lower, robot.upper, size=(n, 6))
    p, t_fk = timed(robot.fk, q)
    _, t_jac = timed(robot.jacobian, q)
    sub = np.arange(0, n, ik_stride)
    q0 = np.clip(q[sub] + 0.05, robot.lower, robot.upper)
    ik, t_ik = timed(robot.solve_ik, p[sub], q0)
    print(f"\n{name}: {n} random poses")
    print(f"  fk        pinocchio {us(t_fk, n)}")
    print(f"  jacobian  pinocchio {us(t_jac, n)}")
    print(
        f"  ik        pinocchio {us(t_ik, len(sub))}   (position only, from q + 0.05 rad; "
        f"{int((~ik.ok).sum())} failures)"
    )


def bench_as_built_near(n: int = 9) -> None:
    """An as-built revolute Delta (three lengths +0.1 %) over an n^3 grid: the usual
    continuation (warm-started from the last pose, the grid in order and shuffled) against one
    Newton solve a pose from the nominal robot's assembly there (``solve_fk(q, near=...)``)."""
    nominal = deltatol.load("delta_revolute")
    changed = ("upper_arm_1", "lower_arm_2a", "upper_arm_3")
    variant = nominal.variant(**{k: nominal.parameters[k] * 1.001 for k in changed})
    q_grid = grid(nominal, n)
    shuffled = q_grid[np.random.default_rng(0).permutation(len(q_grid))]
    for label, q in (("in grid order", q_grid), ("shuffled", shuffled)):
        start = nominal.solve_fk(q)
        reference, t_continued = timed(variant.solve_fk, q)
        t0 = time.perf_counter()
        found = variant.solve_fk(q, near=start.configuration)
        t_near = time.perf_counter() - t0
        gap = np.abs(found.value - reference.value).max()
        print(
            f"as-built delta_revolute, {len(q)} poses {label}: continuation {us(t_continued, len(q)).strip()}, "
            f"from the nominal's assembly {us(t_near, len(q)).strip()}: ratio {t_continued / t_near:.1f}; "
            f"same flags {bool(np.array_equal(found.ok, reference.ok))}, largest difference {gap:.1e} m"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ik-stride", type=int, default=8, help="Pinocchio IK on every k-th grid pose")
    args = parser.parse_args()
    for name in ("delta_revolute", "delta_prismatic"):
        bench_delta(name, args.ik_stride)
    for name in ("abb_irb2600", "kuka_kr6"):
        bench_arm(name, 29_791, args.ik_stride)
    bench_as_built_near()


if __name__ == "__main__":
    main()
