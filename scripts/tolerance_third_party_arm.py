"""Tolerance a third-party arm URDF: the UR5 of example-robot-data, joint origins at +-50 um, +-0.01 deg.

Run: ``python scripts/tolerance_third_party_arm.py [URDF] [--out DIR]`` (default: the UR5 that
PyPI's ``example-robot-data`` ships; ``pip install example-robot-data``). Prints the worst
case over 2,000 seeded poses, the probability of staying within 0.1 mm, and the ranking.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import math
from pathlib import Path

import numpy as np

import deltatol
from deltatol.analysis.engine import analyze
from deltatol.folders import analysis as analysis_files
from deltatol.tolerance.spec import Tolerance, ToleranceSpec


def default_urdf() -> Path:
    dist = importlib.metadata.distribution("example-robot-data")
    return Path(
        str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"))
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("urdf", nargs="?", default=None)
    parser.add_argument("--out", default="results/ur5_tolerances")
    parser.add_argument("--poses", type=int, default=2000)
    args = parser.parse_args()
    robot = deltatol.load(args.urdf or default_urdf())
    # every actuated joint's origin: positions +-50 um, angles +-0.01 deg
    tolerances = []
    for joint in robot.actuated:
        for axis in ("x", "y", "z"):
            tolerances.append(Tolerance(f"{joint}.{axis}", -50e-6, 50e-6))
        for axis in ("roll", "pitch", "yaw"):
            tolerances.append(Tolerance(f"{joint}.{axis}", -math.radians(0.01), math.radians(0.01)))
    spec = ToleranceSpec(tuple(tolerances))
    lower = np.maximum(robot.lower, -np.pi)
    upper = np.minimum(robot.upper, np.pi)
    q = np.random.default_rng(0).uniform(lower, upper, size=(args.poses, robot.n_actuated))
    result = analyze(robot, spec, q, requirement=0.1e-3, samples=200, seed=0)
    out = analysis_files.write(result, args.out)
    pose = result.worst_pose
    print(f"{robot.name}: {len(spec)} toleranced parameters over {len(q)} poses")
    margin = "proven" if result.worst.proven[pose] else f"within {2e6 * result.worst.remainder[pose]:.2g} um"
    print(f"worst case {result.worst.error[pose] * 1e6:.1f} um at pose {pose} ({margin})")
    assert result.probability is not None
    print(f"lowest P(|error| <= 0.1 mm) over the poses: {result.probability.p_within.min():.3f}")
    ranking = [spec.names[i] for i in np.argsort(result.contributions.rank)][:5]
    print(f"largest contributions: {', '.join(ranking)}")
    print(f"files in {out}")


if __name__ == "__main__":
    main()
