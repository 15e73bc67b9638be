"""``deltatol allocate ROBOT``: the cheapest tolerances that meet an accuracy requirement."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from deltatol._arguments import real
from deltatol.cli.arguments import (
    Subparsers,
    add_cluster_arguments,
    add_out,
    add_quiet,
    add_robot_arguments,
    add_samples,
    add_seed,
    add_workspace_arguments,
    deprecated,
    load_robot,
    workspace,
)
from deltatol.errors import InvalidParameterError

if TYPE_CHECKING:
    import numpy as np

    from deltatol.analysis.allocation import Allocation, FreeParameter, Requirement
    from deltatol.kinematics.robot import Robot


def add_parser(sub: Subparsers[argparse.ArgumentParser]) -> None:
    """The ``allocate`` command's parser."""
    alloc = sub.add_parser(
        "allocate",
        help="the cheapest tolerances that meet an accuracy requirement over your workspace",
        description="Least-cost tolerances of the free parameters (c = a + b / t^k) whose exact worst case "
        "(or Monte Carlo probability, with --probability) meets --require at every pose, certified on the "
        "exact model; beside it the uniform and proportional (serial paper's eq. 4) rules.",
    )
    add_robot_arguments(alloc)
    alloc.add_argument(
        "--free",
        action="append",
        default=[],
        metavar="PATTERN=TIGHTEST:LOOSEST",
        help="a free parameter (or glob) and its achievable half-widths with units (upper_arm_?=5um:100um); repeatable",
    )
    alloc.add_argument(
        "--free-file",
        metavar="FILE.toml",
        help="free parameters, ranges and costs: a TOML file's [free] table (README)",
    )
    deprecated(alloc, "--tol-file", "--free-file", "free_file", metavar="FILE.toml")
    alloc.add_argument(
        "--distribution",
        choices=["uniform", "normal"],
        default="uniform",
        help="with --probability: the deviations' shape",
    )
    alloc.add_argument("--cost-k", type=real, default=1.0, help="exponent k of the cost a + b / t^k (default 1)")
    alloc.add_argument("--require", required=True, help="accuracy target with a unit (0.1mm)")
    alloc.add_argument(
        "--probability", type=real, help="statistical requirement: P(|error| <= require) at every pose (0.9973)"
    )
    alloc.add_argument(
        "--along", metavar="AXIS", help="require only the error's component: z (both signs) or +z / -z (one-sided)"
    )
    add_workspace_arguments(alloc)
    add_samples(alloc, 10_000, " (with --probability; default 10,000)")
    add_seed(alloc, "Monte Carlo and workspace-sampling seed")
    add_out(alloc)
    alloc.add_argument("--no-figures", action="store_true", help="tables and summary only")
    add_quiet(alloc, "no progress messages")
    add_cluster_arguments(alloc)
    alloc.set_defaults(func=run)


def free_parameters(args: argparse.Namespace, robot: Robot) -> list[FreeParameter]:
    """The free parameters of ``--free`` items or a ``--free-file``."""
    from deltatol.analysis.allocation import CostModel
    from deltatol.folders import allocation as allocation_files

    if args.free_file and args.free:
        raise InvalidParameterError("--free", args.free, "give --free items or a --free-file, not both")
    if args.free_file:
        return allocation_files.read_free(args.free_file, robot.description)
    if args.free:
        cost = CostModel(k=args.cost_k)
        return allocation_files.parse_free(args.free, robot.description, args.distribution, cost, typed=True)
    raise InvalidParameterError(
        "--free", None, "name the free parameters: --free PATTERN=TIGHTEST:LOOSEST ... or --free-file FILE.toml"
    )


def directions(along: str | None) -> np.ndarray | None:
    """The unit directions (K, 3) of ``--along`` (``z``: both signs, ``+z`` / ``-z``: one), or None."""
    if along is None:
        return None
    import numpy as np

    axis = along.strip().lower()
    sign = -1.0 if axis.startswith("-") else 1.0
    letter = axis[1:] if axis[:1] in ("+", "-") else axis  # one sign at most: '+-z' is no axis
    if letter not in ("x", "y", "z"):
        raise InvalidParameterError("--along", along, "x, y or z (both signs), or +x, -x, +y, -y, +z, -z")
    unit = np.eye(3)["xyz".index(letter)]
    return np.array([unit, -unit]) if axis == letter else np.array([sign * unit])


def run(args: argparse.Namespace) -> None:
    """Allocate the free parameters' tolerances; write the folder ``--out``."""
    from deltatol.analysis import distributed
    from deltatol.analysis.allocation import STATISTICAL, WORST_CASE, Requirement, allocate
    from deltatol.folders import allocation as allocation_files
    from deltatol.tolerance.spec import Tolerance, ToleranceSpec
    from deltatol.units import typed_quantity

    if args.samples < 100:
        raise InvalidParameterError("--samples", args.samples, "at least 100 Monte Carlo samples per pose")
    robot = load_robot(args)
    free = free_parameters(args, robot)
    requirement = Requirement(
        limit=typed_quantity(args.require, "length", "--require"),
        kind=STATISTICAL if args.probability is not None else WORST_CASE,
        probability=args.probability,
        directions=directions(args.along),
        samples=args.samples,
        seed=args.seed,
    )
    q = workspace(args, robot)
    say = (lambda message: None) if args.quiet else (lambda message: print(f"  {message} ...", flush=True))
    loosest = ToleranceSpec(tuple(Tolerance(p.name, -p.loosest, p.loosest) for p in free))
    samples = args.samples if requirement.kind == STATISTICAL else 0
    seconds = distributed.allocation_seconds(len(q), samples, len(free))
    with distributed.cluster(robot, loosest, seconds, args.workers, args.in_process, args.scheduler) as chunks:
        result = allocate(robot, free, q, requirement, progress=say, map_chunks=chunks)
    out = allocation_files.write(result, args.out, figures=not args.no_figures)
    report(robot, result, requirement, len(free))
    print(f"files in {out}")


def report(robot: Robot, result: Allocation, requirement: Requirement, free: int) -> None:
    """Print the allocation (of ``free`` parameters): its cost, certificate, comparison and binding parameters."""
    from deltatol.analysis.allocation import STATISTICAL

    design = result.design
    cert = design.certificate
    if requirement.kind == STATISTICAL:
        pose = cert.lowest_probability
        shown = (
            f"lowest P(|error| <= {requirement.limit * 1e3:g} mm) {cert.p_within[pose]:.5f} "  # type: ignore[index]
            f"(95 % CI {cert.p_low[pose]:.5f}-{cert.p_high[pose]:.5f}, {cert.samples} samples) at pose {pose}"  # type: ignore[index]
        )
    else:
        shown = (
            f"certified worst case {cert.worst * 1e6:.3f} um at pose {cert.pose} "
            f"({cert.worst / requirement.limit:.2%} of the requirement; {'proven' if cert.proven else 'bounded'})"
        )
    print(
        f"{robot.name}: {free} free parameters over {len(result.q)} poses; total cost {design.total_cost:.6g}; {shown}"
    )
    if len(result.failed_rows):
        print(result.failures())
    for rule, other in result.comparison.items():
        if other is None:
            print(f"  {rule} rule: cannot meet the requirement within the ranges")
        else:
            print(f"  {rule} rule: total cost {other.total_cost:.6g}; the allocation saves {result.saving(rule):.2f} %")
    binding = [n for n, s in zip(result.names, result.status, strict=True) if s != "loosest"]
    print(f"  binding parameters: {', '.join(binding) or 'none'}; binding poses: {len(result.binding)}")
