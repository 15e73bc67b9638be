"""allocate() against a baseline measured in the same run (run by hand: python benchmarks/bench_allocation.py).

1. A revolute Delta, 15 free lengths (2 um to 300 um), 31^3 poses, worst case <= 0.1 mm.
2. A third-party arm (example-robot-data's UR5), 18 free joint-origin lengths, 10^4 poses,
   worst case <= 0.5 mm.

Each: ``allocate`` (cutting planes and the certificate) with and without the uniform and
proportional comparisons, after the error model's setup and first-order errors (printed
apart). Baseline: scipy's SLSQP on the first-order worst case at every pose as N smooth
constraints in the support form would need N x directions; the baseline here is the plain
program a user would write, SLSQP with the constraints ``f_p(t) <= r`` for every pose (``f_p``
by the same compiled ascent), then the same certificate.
"""

from __future__ import annotations

import importlib.metadata
import time
from pathlib import Path

import numpy as np
from scipy import optimize

import deltatol
from deltatol.analysis import allocation as al
from deltatol.analysis.corners.support import Directions, ascent_from
from deltatol.analysis.engine import error_model
from deltatol.tolerance import workspace

LENGTHS = (
    [f"base_radius_{i}" for i in (1, 2, 3)]
    + [f"platform_radius_{i}" for i in (1, 2, 3)]
    + [f"upper_arm_{i}" for i in (1, 2, 3)]
    + [f"lower_arm_{i}{r}" for i in (1, 2, 3) for r in "ab"]
)


def baseline(g: np.ndarray, params: list[al.FreeParameter], r: float) -> tuple[float, np.ndarray]:
    """SLSQP over every pose's first-order worst case (ascent from the coarse directions)."""
    lo = np.array([p.tightest for p in params])
    hi = np.array([p.loosest for p in params])
    coarse = Directions.build(al.COARSE_LEVEL)
    start = coarse.best(g * hi)[1]
    t0 = time.perf_counter()
    result = optimize.minimize(
        lambda z: float(np.sum(1.0 / z)),
        np.full(len(lo), 0.5 * (lo / hi).max() + 0.01),
        jac=lambda z: -1.0 / z**2,
        method="SLSQP",
        bounds=list(zip(lo / hi, np.ones(len(lo)), strict=True)),
        constraints=[{"type": "ineq", "fun": lambda z: 1.0 - ascent_from(g * (z * hi), start)[0] / r}],
        options={"maxiter": 200, "ftol": 1e-10},
    )
    return time.perf_counter() - t0, result.x * hi


def run(robot: deltatol.Robot, names: list[str], q: np.ndarray, r: float, label: str, limit: float) -> None:
    t0 = time.perf_counter()
    model, _ = error_model(robot, names)
    setup = time.perf_counter() - t0
    t0 = time.perf_counter()
    g = model.linear(q)[:, :3]
    linear = time.perf_counter() - t0
    params = [al.FreeParameter(n, 2e-6, 300e-6) for n in names]
    al.allocate(robot, params, q[:50], al.Requirement(r), model=model)  # compiled kernels loaded (or built)
    t0 = time.perf_counter()
    alone = al.allocate(robot, params, q, al.Requirement(r), model=model, compare=False)
    allocation_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    full = al.allocate(robot, params, q, al.Requirement(r), model=model)
    full_s = time.perf_counter() - t0
    cert = alone.design.certificate
    saving = ", ".join(f"{rule} {full.saving(rule):.1f} %" for rule in full.comparison if full.saving(rule) is not None)
    print(
        f"{label}: {len(names)} free, {len(q)} poses: allocate {allocation_s:.2f} s (limit {limit:g} s: "
        f"{'met' if allocation_s < limit else 'MISSED'}), with both comparisons {full_s:.2f} s; setup {setup:.2f} s, "
        f"first order {linear:.2f} s; certified worst {cert.worst * 1e6:.3f} um ({cert.worst / r:.2%}), "
        f"{int(cert.exact.sum())} poses solved exactly, proven {cert.proven}; {alone.method}; saving {saving}"
    )
    elapsed, t = baseline(g, params, r)
    fo = al.first_order_worst(g, t).max()
    print(
        f"  baseline SLSQP over all {len(q)} pose constraints: {elapsed:.2f} s (first order only, worst "
        f"{fo * 1e6:.2f} um, cost {np.sum(1e-6 / t):.4f} vs {alone.design.total_cost:.4f}): "
        f"ratio {elapsed / allocation_s:.1f}"
    )


def delta() -> None:
    robot = deltatol.load("delta_revolute")
    space = workspace.joint_grid(robot)
    run(robot, LENGTHS, space.q[space.ok], 100e-6, "revolute Delta", 10.0)


def arm() -> None:
    dist = importlib.metadata.distribution("example-robot-data")
    urdf = Path(
        str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"))
    )
    robot = deltatol.load(urdf)
    names = [f"{j}.{a}" for j in robot.actuated for a in ("x", "y", "z")]
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, size=(10_000, 6))
    run(robot, names, q, 500e-6, "UR5", 5.0)


if __name__ == "__main__":
    delta()
    arm()
