"""The rotation worst case skipped where it is provably zero, against computing it (run by hand).

    python benchmarks/bench_zero_rotation.py [--repeats 3]

The bundled IRB 2600 with its six lengths at +-50 um (``deltatol analyze abb_irb2600 --tol
'd1=50um' ... --tol 'd6=50um'``; 10,000 poses drawn in the joint limits): ``analyze`` with the
skip (no length turns a placement, so the tool's rotation error is 0 at every corner) and
without it (the error model's ``cannot_rotate`` hidden: every corner's rotation solved),
interleaved A, B, A, B in one process after a warm-up; the ratio of the best times and the
largest rotation error the full computation finds (0 to rounding).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import deltatol
from deltatol.analysis import pinocchio_model
from deltatol.analysis.engine import Analysis, analyze

LENGTHS = ("d1", "a1", "a2", "a3", "d4", "d6")


def _run(robot: deltatol.Robot, spec: deltatol.ToleranceSpec, q: np.ndarray, skip: bool) -> tuple[float, Analysis]:
    cls = pinocchio_model.PinocchioErrorModel
    saved = cls.cannot_rotate
    if not skip:
        cls.cannot_rotate = lambda self: None  # type: ignore[method-assign]
    try:
        t0 = time.perf_counter()
        found = analyze(robot, spec, q)
        return time.perf_counter() - t0, found
    finally:
        cls.cannot_rotate = saved  # type: ignore[method-assign]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--poses", type=int, default=10_000)
    args = parser.parse_args()
    robot = deltatol.load("abb_irb2600")
    spec = deltatol.ToleranceSpec.parse([f"{n}=50um" for n in LENGTHS], robot.description)
    lo, hi = robot.lower, robot.upper
    q = np.random.default_rng(0).uniform(lo, hi, size=(args.poses, len(lo)))
    _run(robot, spec, q[:64], True), _run(robot, spec, q[:64], False)  # compile / load the kernels
    times: dict[bool, list[float]] = {True: [], False: []}
    full = None
    for _ in range(args.repeats):
        for skip in (False, True):
            t, found = _run(robot, spec, q, skip)
            times[skip].append(t)
            if not skip:
                full = found
    assert full is not None and full.worst_rotation is not None
    before, after = min(times[False]), min(times[True])
    print(f"abb_irb2600, 6 lengths +-50 um, {len(q):,} poses")
    print(f"  rotation solved (before): {before:.3f} s  (runs: {', '.join(f'{t:.3f}' for t in times[False])})")
    print(f"  rotation skipped (after): {after:.3f} s  (runs: {', '.join(f'{t:.3f}' for t in times[True])})")
    print(f"  ratio before / after: {before / after:.2f}")
    print(f"  largest rotation error solved in full: {np.nanmax(full.worst_rotation.error):.3g} rad")


if __name__ == "__main__":
    main()
