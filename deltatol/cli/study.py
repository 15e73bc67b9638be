"""``deltatol study NAME [ROBOT]``: one of the papers' studies, its tables and figures."""

from __future__ import annotations

import argparse

from deltatol._arguments import whole
from deltatol._choices import STUDIES, STUDY_ROBOTS
from deltatol.cli.arguments import Subparsers, add_cluster_arguments, add_out, add_quiet, deprecated
from deltatol.errors import InvalidParameterError, TooLargeError

#: the options of ``deltatol study`` that apply to each study, and their defaults
OPTIONS: dict[str, dict[str, object]] = {
    "delta-tolerance": {"grid": 31},
    "serial-links": {"robot": None, "points": 12, "link_samples": 10_001, "seed": 0, "no_xlsx": False},
    "calibration": {},
    "sensitivity": {"robot": None, "grid_plane": 40, "scheduler": None, "workers": None, "in_process": False},
}
FLAGS = {
    "scheduler": "--scheduler",
    "workers": "--workers",
    "in_process": "--in-process",
    "grid": "--grid",
    "robot": "ROBOT",
    "points": "--points",
    "link_samples": "--link-samples",
    "seed": "--seed",
    "no_xlsx": "--no-xlsx",
    "grid_plane": "--grid-plane",
}


def add_parser(sub: Subparsers[argparse.ArgumentParser]) -> None:
    """The ``study`` command's parser."""
    study = sub.add_parser("study", help="run one of the papers' studies and write its tables and figures")
    study.add_argument("name", choices=STUDIES, help="the study")
    study.add_argument(
        "robot", nargs="?", choices=STUDY_ROBOTS, metavar="ROBOT", help="serial-links: the arm; sensitivity: the Delta"
    )
    deprecated(study, "--robot", "the positional ROBOT", "robot_option", choices=STUDY_ROBOTS, metavar="ROBOT")
    add_out(study, "output folder")
    study.add_argument("--grid-plane", type=whole, help="sensitivity: points per side of the plane grid (default 40)")
    study.add_argument("--grid", type=whole, help="delta-tolerance: values per motor (default 31 -> 29,791 poses)")
    study.add_argument("--points", type=whole, help="serial-links: survey points (default 12)")
    study.add_argument(
        "--link-samples", type=whole, help="serial-links: swept values per link (default 10,001, the paper's)"
    )
    deprecated(study, "--samples", "--link-samples", "link_samples", type=whole, metavar="N")
    study.add_argument("--seed", type=whole, help="serial-links: seed of the survey points (default 0)")
    study.add_argument("--no-xlsx", action="store_true", help="serial-links: skip deviations.xlsx (slow to write)")
    add_quiet(study, "no progress bars")
    add_cluster_arguments(study)  # sensitivity: the design sweeps' maps
    study.set_defaults(func=run)


def _robot(args: argparse.Namespace) -> None:
    """ROBOT from the positional or the deprecated ``--robot`` (one of them)."""
    option = getattr(args, "robot_option", None)
    if option is not None:
        if args.robot is not None and args.robot != option:
            raise InvalidParameterError("ROBOT", args.robot, f"and --robot {option} name two robots; give ROBOT alone")
        args.robot = option


def check_options(args: argparse.Namespace) -> None:
    """Refuse options that the chosen study does not read (they would be ignored), fill in the
    defaults of those it does, and refuse sizes over the limits (``deltatol.limits``) before it runs."""
    from deltatol.limits import FLOAT, check_memory
    from deltatol.tolerance.workspace import MAX_POSES

    _robot(args)
    own = OPTIONS[args.name]
    for key, flag in FLAGS.items():
        value = getattr(args, key)
        if key in own:
            if value is None or value is False:
                setattr(args, key, own[key] if value is None else value)
        elif value is not None and value is not False:
            users = [n for n, o in OPTIONS.items() if key in o]
            raise InvalidParameterError(flag, value, f"{args.name} does not use {flag} (it is for {', '.join(users)})")
    if "seed" in own and args.seed < 0:
        raise InvalidParameterError("--seed", args.seed, "a seed is a whole number >= 0")
    for key, least in (("grid", 2), ("grid_plane", 1), ("points", 1), ("link_samples", 1)):
        if key in own and getattr(args, key) < least:
            raise InvalidParameterError(FLAGS[key], getattr(args, key), f"must be a whole number >= {least}")
    sizes = {"grid": (3, "motor grid"), "grid_plane": (2, "plane grid")}
    for key, (power, what) in sizes.items():
        if key in own:
            n = getattr(args, key)
            if n**power > MAX_POSES:
                raise TooLargeError(
                    f"{FLAGS[key]} {n} gives a {what} of {n:,}^{power} = {n**power:,} poses, over the limit of "
                    f"{MAX_POSES:,} (about {float(n**power) * FLOAT * 200:.3g} bytes of results); use a smaller "
                    f"{FLAGS[key]}",
                    n**power,
                    MAX_POSES,
                    "poses",
                )
    if args.name == "serial-links":
        rows = args.points * 6 * args.link_samples
        check_memory(
            float(rows) * FLOAT * 24,
            f"--points {args.points} x 6 links x --link-samples {args.link_samples} = {rows:,} swept rows",
            "use fewer --points or --link-samples",
        )


def run(args: argparse.Namespace) -> None:
    """Run the study and write its folder ``--out`` (:func:`deltatol.folders.runner.run_study`)."""
    from deltatol.folders import runner

    check_options(args)
    changes = {
        "delta-tolerance": {"grid": args.grid},
        "serial-links": {"points": args.points, "samples": args.link_samples, "seed": args.seed},
        "calibration": {},
        "sensitivity": {"grid": args.grid_plane},
    }[args.name]
    chosen = runner.preset(args.name, args.robot, **changes)
    where = runner.Where(args.workers, args.in_process, args.scheduler)
    result = runner.run_study(args.name, chosen, args.out, not args.quiet, not args.no_xlsx, where)
    print(runner.summary(result, args.out))
