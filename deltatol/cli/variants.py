"""``deltatol variants ROBOT``: perturbed-link URDF variants and an index CSV."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from deltatol._arguments import whole
from deltatol._choices import MODES
from deltatol.cli.arguments import (
    Subparsers,
    add_cluster_arguments,
    add_out,
    add_quiet,
    add_robot_arguments,
    add_seed,
    add_tolerance_arguments,
    deprecated,
    load_robot,
    tolerance_spec,
)

if TYPE_CHECKING:
    from deltatol.kinematics.robot import Robot
    from deltatol.tolerance.spec import ToleranceSpec


def add_parser(sub: Subparsers[argparse.ArgumentParser]) -> None:
    """The ``variants`` command's parser."""
    var = sub.add_parser("variants", help="write perturbed-link URDF variants and an index CSV")
    add_robot_arguments(var)
    add_tolerance_arguments(var)
    var.add_argument("--mode", choices=MODES, default="corners", help="how the deviations are drawn")
    var.add_argument(
        "--count",
        type=whole,
        default=11,
        help="sweep: values per parameter; monte-carlo: variants in all; sobol: base samples (default 11)",
    )
    deprecated(var, "--n", "--count", "count", type=whole, metavar="N")
    add_seed(var, "seed of the monte-carlo and sobol draws")
    add_out(var, "output folder")
    add_quiet(var, "no progress bar")
    add_cluster_arguments(var)
    var.set_defaults(func=run)


def run(args: argparse.Namespace) -> None:
    """Write the variants' URDF files and index.csv to ``--out``."""
    from deltatol.analysis import distributed
    from deltatol.tolerance import variants

    robot = load_robot(args)
    spec = tolerance_spec(args, robot)
    check_output(args, robot, spec)
    deviations = variants.generate(spec, args.mode, args.count, args.seed)
    seconds = distributed.variants_seconds(robot, len(deviations))
    with distributed.cluster(robot, spec, seconds, args.workers, args.in_process, args.scheduler) as chunks:
        count = variants.write(
            robot, spec, deviations, args.out, progress=not args.quiet,
            texts=lambda full: distributed.urdf_texts(robot.description, full, chunks),
        )  # fmt: skip
    print(f"wrote {count} URDF variants of {robot.name} and index.csv to {args.out}")


def check_output(args: argparse.Namespace, robot: Robot, spec: ToleranceSpec) -> None:
    """Refuse (``TooLargeError``) a variant set whose files would be too many or too big, before any is made."""
    from deltatol import limits

    k = len(spec)
    counts = {"corners": 2**k, "sweep": k * args.count, "monte-carlo": args.count, "sobol": args.count * (2 * k + 2)}
    files = counts.get(args.mode, args.count)
    per_file = len(robot.description.urdf(robot.overrides).encode())
    if args.mode == "corners":
        what = f"--mode corners with {k} toleranced parameters (2^{k} corners)"
        advice = "tolerance fewer parameters"
    else:
        what = f"--mode {args.mode} with {k} toleranced parameters and --count {args.count}"
        advice = "use a smaller --count or tolerance fewer parameters"
    limits.check_output(
        files,
        float(files) * (per_file + 40 * k),
        args.out,
        what,
        f"{advice}; for exact worst cases over many parameters run deltatol analyze (its corner search "
        "writes no file per corner)",
    )
