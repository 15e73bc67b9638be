"""Compensate an as-built robot from measurements: identify its parameters, then re-command it.

Run: ``python scripts/compensate_from_measurements.py [--out DIR]``. A stand-in for a real
workshop: a "true" as-built Delta (every arm and rod off by up to +-100 um, unknown to the
script) is measured at 40 poses by a simulated laser tracker with 5 um of noise. The script
identifies the as-built lengths from those measurements (Gauss-Newton, ``calibration.identify``),
computes at 200 working poses the motor commands that put the identified robot's tool where the
nominal robot's is (``analysis.compensation.compensate``, constrained IK on Pinocchio), and then
checks them on the true robot: the error before compensation and what is left after, in um.
Writes ``DIR/measurements.csv`` (the format ``deltatol calibrate`` reads) and the
compensation table (``DIR/compensation``, as ``deltatol compensate`` writes it).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import numpy as np

import deltatol
from deltatol.analysis import calibration
from deltatol.analysis.compensation import compensate
from deltatol.folders import analysis as analysis_files

NAMES = [f"upper_arm_{i}" for i in (1, 2, 3)] + [f"lower_arm_{i}{r}" for i in (1, 2, 3) for r in "ab"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default="results/compensation_from_measurements")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    nominal = deltatol.load("delta_revolute")
    truth = {n: nominal.parameters[n] + rng.uniform(-100e-6, 100e-6) for n in NAMES}
    true_robot = nominal.variant(**truth)

    # the measurement campaign: 40 poses inside the motor range, tool points with 5 um noise
    lower, upper = nominal.lower, nominal.upper
    q_measured = rng.uniform(lower + 0.1, upper - 0.1, size=(40, 3))
    measured = true_robot.fk(q_measured) + rng.normal(0.0, 5e-6, size=(40, 3))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "measurements.csv", "w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow([*(f"{j}_deg" for j in nominal.actuated), "x_mm", "y_mm", "z_mm"])
        for q, p in zip(q_measured, measured, strict=True):
            writer.writerow([*(f"{v:.6f}" for v in np.degrees(q)), *(f"{v:.6f}" for v in p * 1e3)])

    ident = calibration.identify(nominal, q_measured, measured, NAMES)
    identified = nominal.variant(**ident.overrides())
    off = max(abs(ident.identified[i] - truth[n]) for i, n in enumerate(NAMES))
    print(
        f"identified {ident.rank} of {len(NAMES)} lengths from {len(q_measured)} measured poses: "
        f"RMS residual {ident.rms_before * 1e6:.1f} -> {ident.rms_after * 1e6:.1f} um; "
        f"largest difference from the true lengths {off * 1e6:.1f} um"
    )

    # the working poses: commands for the identified robot, checked on the true one
    q_work = rng.uniform(lower + 0.05, upper - 0.05, size=(200, 3))
    result = compensate(nominal, identified, q_work)
    analysis_files.write_compensation(result, nominal, out / "compensation", ident.overrides())
    before = np.linalg.norm(true_robot.fk(q_work) - result.desired, axis=1)
    commands = result.commands[result.ok]
    after = np.linalg.norm(true_robot.fk(commands, check_limits=False) - result.desired[result.ok], axis=1)
    print(
        f"{int(result.ok.sum())} of {len(q_work)} poses compensated; on the true robot the largest error "
        f"is {before.max() * 1e6:.1f} um before and {after.max() * 1e6:.2f} um after "
        f"(median {np.median(before) * 1e6:.1f} -> {np.median(after) * 1e6:.2f} um)"
    )
    for i in np.flatnonzero(~result.ok)[:5]:
        print(f"pose {i}: {result.reasons[i]}")
    print(f"files in {out}")


if __name__ == "__main__":
    main()
