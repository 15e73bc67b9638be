"""``deltatol compensate ROBOT``: joint commands that put an as-built robot's tool where the
nominal robot's is, per pose."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from deltatol.cli.arguments import (
    Subparsers,
    add_out,
    add_quiet,
    add_robot_arguments,
    add_seed,
    add_workspace_arguments,
    load_robot,
    workspace,
)
from deltatol.errors import InvalidParameterError, ParameterConflictError

if TYPE_CHECKING:
    from deltatol.kinematics.robot import Robot


def add_parser(sub: Subparsers[argparse.ArgumentParser]) -> None:
    """The ``compensate`` command's parser."""
    comp = sub.add_parser(
        "compensate",
        help="joint commands that put an as-built robot's tool where the nominal robot's is, per pose",
    )
    add_robot_arguments(comp)
    comp.add_argument(
        "--as-built",
        metavar="FILE",
        help="the as-built robot: a URDF of it (calibrated or varied; .urdf), a Universal Robots kinematics "
        "yaml (ur_calibration's; .yaml) or a CSV parameter,value (values with units) or calibrate's output",
    )
    comp.add_argument(
        "--as-built-set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="an as-built value with a unit: with a sign a deviation from the nominal (upper_arm_1=+40um), "
        "without one absolute (lower_arm_2=1.0001m); repeatable",
    )
    add_workspace_arguments(comp)
    add_seed(comp, "workspace-sampling seed")
    add_out(comp)
    add_quiet(comp, "accepted for the same flags everywhere (compensate shows no progress bar)")
    comp.set_defaults(func=run)


def as_built_values(args: argparse.Namespace, nominal: Robot) -> dict[str, float | str]:
    """The as-built values of ``--as-built`` and the ``--as-built-set`` items (typed ones as text)."""
    from deltatol.description.as_built import as_built_value
    from deltatol.folders.as_built import check_built_name, read_as_built

    built_values: dict[str, float | str] = {}
    if args.as_built:
        built_values.update(read_as_built(args.as_built, nominal))
    for item in args.as_built_set:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise InvalidParameterError(
                "--as-built-set", item, "write NAME=VALUE with a unit, e.g. lower_arm_2=1.0001m"
            )
        if name.strip() in built_values:
            raise ParameterConflictError(
                [name.strip(), name.strip()],
                [item, args.as_built or item],
                f"--as-built-set {item}: {name.strip()!r} is already given"
                + (
                    f" (by {args.as_built} or another --as-built-set)"
                    if args.as_built
                    else " by another --as-built-set"
                ),
            )
        key, text = name.strip(), value.strip()
        check_built_name(key, nominal, "--as-built-set", item)
        described = nominal.description
        # a name the model lacks is left for variant() to refuse with the parameters listed
        built_values[key] = (
            as_built_value(text, described.kind(key), nominal.parameters[key], f"--as-built-set {item}", key)
            if key in described.defaults
            else text
        )
    if not built_values:
        raise InvalidParameterError(
            "--as-built",
            None,
            "give the as-built robot: --as-built FILE (.urdf, .yaml or .csv) or --as-built-set NAME=VALUE",
        )
    return built_values


def run(args: argparse.Namespace) -> None:
    """Compensate the as-built robot over the workspace; write the folder ``--out``."""
    import numpy as np

    from deltatol._format import length
    from deltatol.analysis.compensation import compensate
    from deltatol.folders import analysis as analysis_files

    nominal = load_robot(args)
    as_built = nominal.variant(**as_built_values(args, nominal))
    q = workspace(args, nominal)
    result = compensate(nominal, as_built, q)
    out = analysis_files.write_compensation(result, nominal, args.out, as_built.overrides)
    before, residual = result.largest_error_before, result.largest_residual
    failed = np.flatnonzero(~result.ok)
    print(
        f"{nominal.name}: {int(result.ok.sum())} of {len(q)} poses compensated; error before up to "
        + ("(no pose where both robots are solved)" if before is None else length(before))
        + ", residual after "
        + ("(none compensated)" if residual is None else f"up to {length(residual)}")
        + (f"; not compensated: pose {failed[0]}: {result.reasons[failed[0]]}" if failed.size else "")
        + (f" ({failed.size} in all)" if failed.size > 1 else "")
        + f"; files in {out}"
    )
