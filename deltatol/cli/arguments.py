"""The argument groups the commands share, and what they name: the robot (ROBOT and the xacro
options), tolerances, the workspace, where the work runs, the output folder, ``--quiet``,
``--samples`` and ``--seed``; and :class:`Deprecated`, an old spelling kept for one release.

Only light modules at the top (no numpy, Pinocchio, xacro): ``deltatol --help`` builds every
parser; the functions that read a robot or a workspace import what they need.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from deltatol._arguments import whole
from deltatol._choices import DISTRIBUTIONS
from deltatol.description.bundled import bundled_robots
from deltatol.errors import DeltatolWarning, InvalidParameterError

if TYPE_CHECKING:
    import numpy as np

    from deltatol.kinematics.robot import Robot
    from deltatol.tolerance.spec import ToleranceSpec

#: the type of ``add_subparsers()``, which each command module adds its parser to
Subparsers = argparse._SubParsersAction


class Deprecated(argparse.Action):
    """An option's old spelling, kept for one release: it sets the new option's value and prints
    one ``deltatol: warning: OLD is deprecated; use NEW`` line (once, however often it is given)."""

    def __init__(self, option_strings: Sequence[str], dest: str, new: str, **kwargs: Any) -> None:
        self.new = new
        kwargs.setdefault("default", argparse.SUPPRESS)  # the new option's default stands
        kwargs.setdefault("help", f"deprecated spelling of {new}")
        super().__init__(option_strings, dest, **kwargs)

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: str | Sequence[Any] | None,
        option_string: str | None = None,
    ) -> None:
        warned: set[str] = namespace.__dict__.setdefault("deprecated_warned", set())
        if option_string not in warned:
            warned.add(str(option_string))
            print(f"deltatol: warning: {option_string} is deprecated; use {self.new}", file=sys.stderr)
        setattr(namespace, self.dest, values)


def deprecated(parser: argparse.ArgumentParser | Any, old: str, new: str, dest: str, **kwargs: Any) -> None:
    """Add ``old`` to ``parser`` as a deprecated spelling of option ``new`` (value in ``dest``)."""
    parser.add_argument(old, dest=dest, action=Deprecated, new=new, **kwargs)


def add_quiet(parser: argparse.ArgumentParser, what: str = "no progress bars or messages") -> None:
    """``--quiet``, which every command takes."""
    parser.add_argument("--quiet", action="store_true", help=what)


def add_out(parser: argparse.ArgumentParser, what: str = "output folder (written whole, or left as it was)") -> None:
    """``--out FOLDER``, required."""
    parser.add_argument("--out", required=True, help=what)


def add_seed(parser: argparse.ArgumentParser, what: str) -> None:
    """``--seed N`` (default 0)."""
    parser.add_argument("--seed", type=whole, default=0, help=what)


def add_samples(parser: argparse.ArgumentParser, default: int, what: str = "") -> None:
    """``--samples N``: Monte Carlo samples per pose, whichever command takes it."""
    parser.add_argument(
        "--samples", type=whole, default=default, help=f"Monte Carlo samples per pose on the exact model{what}"
    )


def add_robot_arguments(parser: argparse.ArgumentParser) -> None:
    """ROBOT and the options every command that reads a description takes."""
    parser.add_argument(
        "robot",
        help=f"bundled name ({', '.join(bundled_robots())}), a URDF/xacro path (.urdf, .xml, .xacro) or "
        "package://PKG/PATH (PKG/PATH) in a ROS package",
    )
    parser.add_argument(
        "--arg",
        action="append",
        default=[],
        metavar="NAME:=VALUE",
        help="a xacro argument, in xacro's syntax (ur_type:=ur5e, name:=ur); text as given; not a "
        "deltatol parameter (those take --set); repeatable",
    )
    parser.add_argument(
        "--base",
        metavar="LINK",
        help="cut the model at LINK: only its subtree is kept (a mobile base, a torso cut away)",
    )
    parser.add_argument(
        "--srdf", metavar="FILE.srdf", help="a MoveIt SRDF; with --group, the group's chain gives base, tool and joints"
    )
    parser.add_argument("--group", metavar="NAME", help="the SRDF planning group (with --srdf)")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="change a nominal parameter, with a unit (upper_arm=0.35m, motor_upper=75deg); repeatable",
    )
    parser.add_argument("--tool", metavar="FRAME", help="tool frame (default: tool0, else the one end link)")
    parser.add_argument(
        "--lock",
        action="append",
        default=[],
        metavar="JOINT=VALUE",
        help="hold a joint (a gripper, another arm) at a value with unit (0deg, 20mm); repeatable",
    )
    parser.add_argument(
        "--package-path",
        action="append",
        default=[],
        metavar="DIR",
        help="folder holding ROS packages, for $(find pkg) and package:// meshes (besides "
        "ROS_PACKAGE_PATH and AMENT_PREFIX_PATH); repeatable",
    )
    parser.add_argument(
        "--trust",
        action="store_true",
        help="expand a xacro with xacro's own Python evaluator and let it read any file (only for "
        "descriptions you trust; by default expressions are restricted and reads stay in the "
        "description's folder and the package folders)",
    )


def load_robot(args: argparse.Namespace) -> Robot:
    """The robot named by ROBOT, --arg, --base, --srdf, --group, --set, --tool, --lock,
    --package-path and --trust; every --set and --lock value needs its unit
    (``units.typed_quantity``: a bare 80 would be 80 rad)."""
    from deltatol.description.models import describe
    from deltatol.kinematics.robot import load
    from deltatol.units import typed_quantity

    lock = _pairs(args.lock, "--lock", "=", "JOINT=VALUE, e.g. panda_finger_joint1=0mm", "locked")
    settings = _pairs(getattr(args, "set", []), "--set", "=", "NAME=VALUE with a unit, e.g. upper_arm=0.35m", "set")
    xacro_args = _pairs(
        getattr(args, "arg", []), "--arg", ":=", "NAME:=VALUE (xacro's syntax), e.g. ur_type:=ur5e", "given"
    )
    base, srdf, group = getattr(args, "base", None), getattr(args, "srdf", None), getattr(args, "group", None)
    for option, value in (("--base", base), ("--srdf", srdf), ("--group", group), ("--tool", args.tool)):
        if value is not None and not value.strip():  # named as typed; the API names its keyword
            raise InvalidParameterError(option, value, "an empty name names nothing")
    if (srdf is None) != (group is None):
        given, missing = ("--srdf", "--group NAME") if group is None else ("--group", "--srdf FILE")
        raise InvalidParameterError(given, srdf if group is None else group, f"give {missing} too")
    for folder in args.package_path:
        if not os.path.isdir(os.path.expanduser(folder)):
            warnings.warn(
                f"--package-path {folder}: not a folder; nothing is found there", DeltatolWarning, stacklevel=2
            )
    if settings or lock:
        # checked here with the kinds the description gives, passed on as typed (load() converts them
        # the same way, and its messages then show the text); unknown names are left to load()
        description = describe(args.robot, args.package_path, args.trust, xacro_args, base)
        for name, value in settings.items():
            if name in description.defaults:
                typed_quantity(value, description.kind(name), f"--set {name}={value}", name)
        if lock:
            from deltatol.description.structure import parse_joints

            types = {j.name: j.type for j in parse_joints(description.urdf({}))}
            for name, value in lock.items():
                if types.get(name) in ("revolute", "continuous", "prismatic"):
                    kind = "length" if types[name] == "prismatic" else "angle"
                    typed_quantity(value, kind, f"--lock {name}={value}", name, "locked joint")
    return load(
        args.robot,
        tool_frame=args.tool,
        lock=dict(lock),
        package_paths=args.package_path,
        trusted=args.trust,
        xacro_args=xacro_args,
        base=base,
        srdf=srdf,
        group=group,
        **settings,
    )


def _pairs(items: Sequence[str], option: str, sep: str, form: str, done: str) -> dict[str, str]:
    """``NAME<sep>VALUE`` items of a repeatable option as a dict (each name once)."""
    out: dict[str, str] = {}
    for item in items:
        name, found, value = item.partition(sep)
        if sep == "=" and name.endswith(":"):  # NAME:=VALUE given to --set or --lock
            raise InvalidParameterError(option, item, f"write {form}; NAME:=VALUE is for xacro arguments (--arg)")
        if not found or not name.strip():
            raise InvalidParameterError(option, item, f"write {form}")
        if name.strip() in out:
            raise InvalidParameterError(option, item, f"{name.strip()!r} is {done} twice")
        out[name.strip()] = value.strip() if sep == "=" else value
    return out


def add_tolerance_arguments(parser: argparse.ArgumentParser, file: bool = True) -> None:
    parser.add_argument(
        "--tol",
        action="append",
        default=[],
        metavar="PATTERN=BOUND",
        help="tolerance: PATTERN=30um (+-30 um) or PATTERN=-20um:40um, optionally @normal or "
        "@truncnormal(10um); PATTERN is a parameter or a glob (upper_arm_?); lengths take length "
        "units, angles angle units (0.01deg); only 0 may be bare; repeatable",
    )
    if file:
        parser.add_argument(
            "--tol-file", metavar="FILE.toml", help="tolerances from a TOML file (docs: Tolerance files)"
        )
    parser.add_argument("--distribution", choices=DISTRIBUTIONS, default="uniform", help="default distribution")
    parser.add_argument(
        "--sigma",
        default=None,
        help="standard deviation of normal distributions, with a unit of the parameters' kind (10um, 0.002deg)",
    )


def add_cluster_arguments(parser: argparse.ArgumentParser) -> None:
    where = parser.add_argument_group(
        "where the work runs (default: this process, unless a local Dask cluster on all cores would finish "
        "sooner with its start counted)"
    ).add_mutually_exclusive_group()
    where.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="send the work to a running Dask cluster (default: $DELTATOL_SCHEDULER, if set)",
    )
    where.add_argument(
        "--workers", type=whole, metavar="N", help="a local cluster of N worker processes, whatever the size"
    )
    where.add_argument("--in-process", action="store_true", help="no cluster, whatever the size")


def tolerance_spec(args: argparse.Namespace, robot: Robot) -> ToleranceSpec:
    """The tolerance spec of --tol items or a --tol-file, checked against the robot."""
    from deltatol.tolerance.spec import ToleranceSpec

    if getattr(args, "tol_file", None):
        if args.tol:
            raise InvalidParameterError("--tol", args.tol, "give --tol items or a --tol-file, not both")
        spec = ToleranceSpec.from_toml(args.tol_file, robot.description)
    elif args.tol:
        spec = ToleranceSpec.parse(args.tol, robot.description, args.distribution, args.sigma, typed=True)
    else:
        raise InvalidParameterError(
            "--tol", None, "name the tolerances: --tol PATTERN=BOUND ... or --tol-file FILE.toml"
        )
    return spec.check(robot.description, robot.parameters)


def add_workspace_arguments(parser: argparse.ArgumentParser) -> None:
    ws = parser.add_argument_group("workspace (default: a joint grid over the limits, 31 values per joint)")
    ws.add_argument("--grid", type=whole, help="values per actuated joint of the joint grid")
    ws.add_argument(
        "--joint-range",
        action="append",
        default=[],
        metavar="JOINT=LO:HI[:COUNT]",
        help="one joint's range of the joint grid, with units (motor_1=0deg:60deg:13); repeatable",
    )
    ws.add_argument("--box", metavar="X0:X1,Y0:Y1,Z0:Z1", help="a Cartesian box of tool points (with units), by IK")
    ws.add_argument(
        "--plane", metavar="Z", help="a horizontal plane of tool points at height Z with a unit (with --xy), by IK"
    )
    ws.add_argument("--xy", metavar="X0:X1,Y0:Y1", help="the plane's rectangle (with units)")
    ws.add_argument("--counts", help="points per axis of --box or --plane (NX,NY[,NZ])")
    ws.add_argument(
        "--poses",
        metavar="FILE.csv",
        help="poses: joint columns (motor_1_deg, ...; joint:x_mm for a joint named x) or x_mm,y_mm,z_mm",
    )
    ws.add_argument(
        "--joint-limits",
        metavar="FILE.yaml",
        help="MoveIt joint_limits.yaml: its position limits (has_position_limits: true) narrow the joints' "
        "for the grid, --joint-range, the sample, --poses and the IK of --box/--plane",
    )
    ws.add_argument(
        "--workspace-samples", type=whole, help="seeded poses for more than 3 joints (default 10,000; no grid given)"
    )


def workspace(args: argparse.Namespace, robot: Robot) -> np.ndarray:
    """The usable poses (N, n) of the workspace the flags name; unusable ones are reported."""
    import numpy as np

    from deltatol.tolerance import workspace

    samples = args.workspace_samples
    other = args.grid is not None or any(v is not None for v in (args.box, args.plane, args.poses))
    if samples is not None and (len(robot.actuated) <= workspace.GRID_JOINTS or other):
        raise InvalidParameterError(
            "--workspace-samples",
            samples,
            "only the default workspace of a robot with more than 3 joints is sampled; this one is a grid, "
            "a Cartesian grid or a pose file",
        )
    space = workspace.parse_workspace(
        robot,
        grid=args.grid,
        joint_range=args.joint_range,
        box=args.box,
        plane=args.plane,
        xy=args.xy,
        counts=args.counts,
        poses=args.poses,
        samples=workspace.DEFAULT_SAMPLES if samples is None else samples,
        seed=args.seed,
        joint_limits=getattr(args, "joint_limits", None),
    )
    usable = np.asarray(space.ok, dtype=bool)
    if not usable.any():  # which rows and why: a unit slip in a pose file shows in its first rows
        shown = "; ".join(space.reasons[:3]) + (f"; and {len(space) - 3:,} more" if len(space) > 3 else "")
        raise InvalidParameterError(
            "workspace", f"{len(space):,} poses", f"no pose of the workspace can be used: {shown}"
        )
    if not usable.all():
        first = space.reasons[int(np.flatnonzero(~usable)[0])]
        print(f"{int((~usable).sum())} of {len(space)} workspace poses are left out (not solved); first: {first}")
    q: np.ndarray = np.asarray(space.q)[usable]
    return q
