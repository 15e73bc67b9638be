"""Write Monte-Carlo variants of a robot as URDF files, then load them in plain Pinocchio.

Run: ``python scripts/monte_carlo_variants_in_pinocchio.py [ROBOT] [--out DIR]`` (default: the
bundled revolute Delta's six arm lengths, uniform +-50 um, 20 variants). Each variant is a
plain URDF that any URDF tool reads; here Pinocchio builds it, and its tree's tool point at
the home configuration is compared with deltatol's as-built model of the same deviations.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np
import pinocchio as pin

import deltatol
from deltatol.cli import main as deltatol_main


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("robot", nargs="?", default="delta_revolute")
    parser.add_argument("--out", default="results/delta_variants")
    parser.add_argument("--n", type=int, default=20)
    args = parser.parse_args()
    robot = deltatol.load(args.robot)
    if robot.name == "delta_revolute":
        names = [f"upper_arm_{i}" for i in (1, 2, 3)] + [f"lower_arm_{i}" for i in (1, 2, 3)]
    else:  # a user's URDF: the last moving joint's origin
        names = [f"{robot.actuated[-1]}.x"]
    tol = [x for n in names for x in ("--tol", f"{n}=50um")]
    mode = ["--mode", "monte-carlo", "--count", str(args.n)]
    code = deltatol_main(["variants", args.robot, *tol, *mode, "--out", args.out])
    if code:
        raise SystemExit(code)
    with (Path(args.out) / "index.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    worst = 0.0
    for row in rows:
        model = pin.buildModelFromUrdf(str(Path(args.out) / row["file"]))  # plain Pinocchio, no deltatol
        data = model.createData()
        pin.framesForwardKinematics(model, data, robot.home)
        tree_point = data.oMf[model.getFrameId("tool0")].translation
        built = robot.variant(**{n: float(row[f"{n}_m"]) for n in names})
        # the open tree at deltatol's nominal home configuration: the same placements as deltatol's variant
        worst = max(worst, float(np.abs(tree_point - built.solver.tool(robot.home)).max()))
    print(f"{len(rows)} variants written to {args.out} and read by plain Pinocchio; largest difference {worst:.1e} m")


if __name__ == "__main__":
    main()
