"""Analyse an own Delta from its xacro and a tolerance file, outside the repository.

Run: ``python scripts/analyse_own_delta.py [--out DIR]``. Copies ``my_delta/my_delta.urdf.xacro``
(a user's description that includes the installed package's leg macros with
``$(find deltatol)``) and ``my_delta/tolerances.toml`` into ``DIR/inputs``, away from this
repository, then analyses them there as ``deltatol analyze`` does: the proven worst case at
every pose of a joint grid, the probability of staying within 0.3 mm, the ranking. The same
from the shell::

    deltatol analyze DIR/inputs/my_delta.urdf.xacro --tol-file DIR/inputs/tolerances.toml \\
        --grid 11 --require 0.3mm --samples 500 --out DIR/analysis
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import numpy as np

import deltatol
from deltatol.analysis.engine import analyze
from deltatol.folders import analysis as analysis_files
from deltatol.tolerance import workspace
from deltatol.tolerance.spec import ToleranceSpec

HERE = Path(__file__).resolve().parent / "my_delta"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="results/my_delta")
    parser.add_argument("--grid", type=int, default=11, help="values per motor (default 11: 1,331 poses)")
    args = parser.parse_args()
    inputs = Path(args.out) / "inputs"
    inputs.mkdir(parents=True, exist_ok=True)
    xacro = Path(shutil.copy(HERE / "my_delta.urdf.xacro", inputs))
    toml = Path(shutil.copy(HERE / "tolerances.toml", inputs))

    robot = deltatol.load(xacro)
    spec = ToleranceSpec.from_toml(toml, robot.description)
    space = workspace.joint_grid(robot, counts=[args.grid] * robot.n_actuated)
    result = analyze(robot, spec, space.q[space.ok], requirement=0.3e-3, samples=500, seed=0)
    out = analysis_files.write(result, Path(args.out) / "analysis")

    worst = result.worst_pose
    q_deg = ", ".join(f"{v:.1f}" for v in np.degrees(result.q[worst]))
    print(f"{robot.name}: {len(spec)} toleranced parameters over {len(result.q)} poses")
    proof = (
        "proven" if result.worst.proven[worst] else f"estimate, at most {result.worst.upper_bound[worst] * 1e6:.2f} um"
    )
    print(f"worst case {result.worst.error[worst] * 1e6:.2f} um at motors ({q_deg}) deg ({proof})")
    assert result.probability is not None
    low = int(np.argmin(result.probability.p_within))
    print(
        f"lowest P(|error| <= 0.3 mm): {result.probability.p_within[low]:.3f} "
        f"(95 % interval {result.probability.p_low[low]:.3f} to {result.probability.p_high[low]:.3f})"
    )
    ranking = [spec.names[i] for i in np.argsort(result.contributions.rank)][:5]
    print(f"largest contributions: {', '.join(ranking)}")
    print(f"files in {out}")


if __name__ == "__main__":
    main()
