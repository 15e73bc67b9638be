"""``deltatol calibrate ROBOT``: as-built parameters identified from measured tool positions."""

from __future__ import annotations

import argparse

from deltatol.cli.arguments import Subparsers, add_out, add_quiet, add_robot_arguments, load_robot
from deltatol.errors import InvalidParameterError


def add_parser(sub: Subparsers[argparse.ArgumentParser]) -> None:
    """The ``calibrate`` command's parser."""
    cal = sub.add_parser("calibrate", help="identify as-built parameters from measured tool positions")
    add_robot_arguments(cal)
    cal.add_argument(
        "--measurements",
        required=True,
        help="CSV: <joint>_rad|_deg per revolute joint (<joint>_m|_mm per prismatic one) and x_m, y_m, z_m "
        "(or _mm, _um)",
    )
    add_out(cal, "output folder")
    cal.add_argument("--parameters", help="comma-separated parameters to identify (default: the geometric lengths)")
    add_quiet(cal, "accepted for the same flags everywhere (calibrate shows no progress bar)")
    cal.set_defaults(func=run)


def run(args: argparse.Namespace) -> None:
    """Identify the parameters; write the folder ``--out``."""
    from deltatol.analysis.calibration import check_names
    from deltatol.folders.studies import calibrate

    robot = load_robot(args)
    names = None
    if args.parameters is not None:
        names = [n.strip() for n in args.parameters.split(",")]
        if not all(names):
            raise InvalidParameterError(
                "--parameters",
                args.parameters,
                "an empty name; write comma-separated names, e.g. upper_arm_1,lower_arm_2",
            )
        check_names(robot, names)
    ident, poses = calibrate(robot, args.measurements, args.out, names)
    print(
        f"{args.robot}: {poses} poses, rank {ident.rank} of {len(ident.names)} parameters; RMS residual "
        f"{ident.rms_before * 1e6:.2f} -> {ident.rms_after * 1e6:.2f} um; files in {args.out}"
    )
