"""The ``deltatol`` command line."""

from __future__ import annotations

import argparse
import os
import re
import sys
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING

# only light modules here (no numpy, Pinocchio, xacro): `deltatol --help` builds the parser and
# stops; each command imports what it needs (tests/test_startup.py checks this)
from deltatol._arguments import real as _real
from deltatol._arguments import whole as _whole
from deltatol._choices import DISTRIBUTIONS, MODES
from deltatol.description.bundled import bundled_robots
from deltatol.errors import DeltatolError, DeltatolWarning, InvalidParameterError, ParameterConflictError, TooLargeError

if TYPE_CHECKING:
    import numpy as np

    from deltatol.kinematics.robot import Robot
    from deltatol.tolerance.spec import ToleranceSpec


def _add_robot_arguments(parser: argparse.ArgumentParser) -> None:
    """ROBOT and the options every command that reads a description takes."""
    parser.add_argument("robot", help=f"bundled name ({', '.join(bundled_robots())}) or a URDF/xacro path")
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


def _load_robot(args: argparse.Namespace) -> Robot:
    """The robot named by ROBOT, --set, --tool, --lock, --package-path and --trust; every --set and
    --lock value needs its unit (``units.typed_quantity``: a bare 80 would be 80 rad)."""
    from deltatol.description.models import describe
    from deltatol.kinematics.robot import load
    from deltatol.units import typed_quantity

    lock: dict[str, float | str] = {}
    for item in args.lock:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise InvalidParameterError("--lock", item, "write JOINT=VALUE, e.g. panda_finger_joint1=0mm")
        if name.strip() in lock:
            raise InvalidParameterError("--lock", item, f"{name.strip()!r} is locked twice")
        lock[name.strip()] = value.strip()
    settings: dict[str, str] = {}
    for item in getattr(args, "set", []):
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise InvalidParameterError("--set", item, "write NAME=VALUE with a unit, e.g. upper_arm=0.35m")
        if name.strip() in settings:
            raise InvalidParameterError("--set", item, f"{name.strip()!r} is set twice")
        settings[name.strip()] = value.strip()
    for folder in args.package_path:
        if not os.path.isdir(os.path.expanduser(folder)):
            warnings.warn(
                f"--package-path {folder}: not a folder; nothing is found there", DeltatolWarning, stacklevel=2
            )
    if settings or lock:
        # checked here with the kinds the description gives, passed on as typed (load() converts them
        # the same way, and its messages then show the text); unknown names are left to load()
        description = describe(args.robot, args.package_path, args.trust)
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
        args.robot, tool_frame=args.tool, lock=lock, package_paths=args.package_path, trusted=args.trust, **settings
    )


def _info(args: argparse.Namespace) -> None:
    import numpy as np

    robot = _load_robot(args)
    print(f"{robot.name}: {robot.description.path}")
    print(f"  tool frame: {robot.tool_name}")
    if robot.lock:
        print(f"  locked joints: {', '.join(robot.lock)}")
    print(f"  actuated joints: {', '.join(robot.actuated)}")
    unit = ["mm" if p else "deg" for p in robot.solver.prismatic]
    for name, lo, hi, u in zip(robot.actuated, robot.lower, robot.upper, unit, strict=True):
        scale = np.degrees(1.0) if u == "deg" else 1000.0
        print(f"    {name:10s} [{lo * scale:9.3f}, {hi * scale:9.3f}] {u}")
    print(f"  loop closures: {len(robot.closures)}")
    desc = robot.description
    print("  parameters (independent: no other parameter follows it; sets default of: toleranced alone, it moves")
    print("  those together, a common-mode tolerance, and cannot be toleranced with them):")
    for key, value in robot.parameters.items():
        follows = desc.derived.get(key)
        shown = f"{np.degrees(value):10.4f} deg" if desc.kind(key) == "angle" else f"{value * 1e3:10.4f} mm"
        followers = desc.followers(key, direct=True)
        if desc.role(key) == "limit":
            role = "joint range (a limit, not toleranced)"
        elif followers:
            role = f"sets default of: {', '.join(followers)}"
        else:
            role = "independent"
        print(f"    {key:18s} {shown}   {role}" + (f"; follows {follows}" if follows else ""))


def _check(args: argparse.Namespace) -> None:
    """Reference poses of the papers, computed on the bundled models."""
    del args
    import numpy as np

    from deltatol.kinematics.robot import load
    from deltatol.studies import papers

    delta = load("delta_revolute")
    p = delta.fk(np.radians(papers.TABLE1_INPUT_DEG)) * 1000
    angles = ", ".join(f"{v:g}" for v in papers.TABLE1_INPUT_DEG)
    desired = ", ".join(f"{v:g}" if v == 0 else f"{v:.2f}" for v in papers.TABLE1_DESIRED_MM)
    print(
        f"delta_revolute, motors at {angles} deg: platform centre "
        f"({p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}) mm   [paper Table 1: ({desired}) mm]"
    )
    d1_mm, pz_mm, _ = papers.TABLE3_ROWS_MM[0]
    abb = load("abb_irb2600", d1=d1_mm * 1e-3)
    q = list(papers.TABLE3_Q_RAD)
    p = abb.fk(q, check_limits=False) * 1000
    px, py = papers.TABLE3_PX_PY_MM
    print(
        f"abb_irb2600, d1 = {d1_mm} mm at Table 3's joints: ({p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}) mm   "
        f"[paper Table 3: ({px}, {py}, {pz_mm}) mm]"
    )
    try:
        abb.check_limits(np.atleast_2d(q))
    except DeltatolError as exc:
        print(f"  note: {exc}")


def _spec(args: argparse.Namespace, robot: Robot) -> ToleranceSpec:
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


def _add_workspace_arguments(parser: argparse.ArgumentParser) -> None:
    ws = parser.add_argument_group("workspace (default: a joint grid over the limits, 31 values per joint)")
    ws.add_argument("--grid", type=_whole, help="values per actuated joint of the joint grid")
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
    ws.add_argument("--poses", metavar="FILE.csv", help="poses: joint columns (motor_1_deg, ...) or x_mm,y_mm,z_mm")
    ws.add_argument(
        "--workspace-samples", type=_whole, help="seeded poses for more than 3 joints (default 10,000; no grid given)"
    )


def _workspace(args: argparse.Namespace, robot: Robot) -> np.ndarray:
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
    return np.asarray(space.q)[usable]


def _add_tolerance_arguments(parser: argparse.ArgumentParser, file: bool = True) -> None:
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
        parser.add_argument("--tol-file", metavar="FILE.toml", help="tolerances from a TOML file (see the README)")
    parser.add_argument("--distribution", choices=DISTRIBUTIONS, default="uniform", help="default distribution")
    parser.add_argument(
        "--sigma",
        default=None,
        help="standard deviation of normal distributions, with a unit of the parameters' kind (10um, 0.002deg)",
    )


def _add_cluster_arguments(parser: argparse.ArgumentParser) -> None:
    where = parser.add_argument_group(
        "where the work runs (default: this process for small jobs, else a local Dask cluster on all cores)"
    ).add_mutually_exclusive_group()
    where.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="send the work to a running Dask cluster (default: $DELTATOL_SCHEDULER, if set)",
    )
    where.add_argument(
        "--workers", type=_whole, metavar="N", help="a local cluster of N worker processes, whatever the size"
    )
    where.add_argument("--in-process", action="store_true", help="no cluster, whatever the size")


def _variants(args: argparse.Namespace) -> None:
    from deltatol.analysis import distributed
    from deltatol.tolerance import variants

    robot = _load_robot(args)
    spec = _spec(args, robot)
    _check_variant_output(args, robot, spec)
    deviations = variants.generate(spec, args.mode, args.n, args.seed)
    seconds = distributed.variants_seconds(robot, len(deviations))
    with distributed.cluster(robot, spec, seconds, args.workers, args.in_process, args.scheduler) as chunks:
        count = variants.write(
            robot, spec, deviations, args.out, progress=True,
            texts=lambda full: distributed.urdf_texts(robot.description, full, chunks),
        )  # fmt: skip
    print(f"wrote {count} URDF variants of {robot.name} and index.csv to {args.out}")


def _check_variant_output(args: argparse.Namespace, robot: Robot, spec: ToleranceSpec) -> None:
    """Refuse (``TooLargeError``) a variant set whose files would be too many or too big, before any is made."""
    from deltatol.limits import check_output

    k = len(spec)
    counts = {"corners": 2**k, "sweep": k * args.n, "monte-carlo": args.n, "sobol": args.n * (2 * k + 2)}
    files = counts.get(args.mode, args.n)
    per_file = len(robot.description.urdf(robot.overrides).encode())
    if args.mode == "corners":
        what = f"--mode corners with {k} toleranced parameters (2^{k} corners)"
        advice = "tolerance fewer parameters"
    else:
        what = f"--mode {args.mode} with {k} toleranced parameters and --n {args.n}"
        advice = "use a smaller --n or tolerance fewer parameters"
    check_output(
        files,
        float(files) * (per_file + 40 * k),
        args.out,
        what,
        f"{advice}; for exact worst cases over many parameters run deltatol analyze (its corner search "
        "writes no file per corner)",
    )


def _analyze(args: argparse.Namespace) -> None:
    import numpy as np
    from tqdm import tqdm

    from deltatol.analysis.engine import analyze
    from deltatol.folders import analysis as analysis_files
    from deltatol.units import typed_quantity

    if args.seed < 0:
        raise InvalidParameterError("--seed", args.seed, "a seed is a whole number >= 0")
    if args.samples < 0:
        raise InvalidParameterError("--samples", args.samples, "a number of samples >= 0")
    robot = _load_robot(args)
    spec = _spec(args, robot)
    q = _workspace(args, robot)
    requirement = typed_quantity(args.require, "length", "--require") if args.require else None
    from deltatol.analysis import distributed

    seconds = distributed.analysis_seconds(len(q), args.samples, len(spec))
    with distributed.cluster(robot, spec, seconds, args.workers, args.in_process, args.scheduler) as chunks:
        bar = tqdm(total=len(q), desc="monte carlo", unit="pose", disable=args.quiet or not args.samples)
        result = analyze(robot, spec, q, requirement, args.samples, args.seed, progress=bar.update, map_chunks=chunks)
        bar.close()
    out = analysis_files.write(result, args.out)
    pose = result.worst_pose
    w = result.worst
    state = "proven" if w.proven.all() else f"{int(w.proven.sum())} of {len(w.proven)} poses proven"
    print(
        f"{robot.name}: {len(spec)} toleranced parameters over {len(result.q)} poses; worst case "
        f"{w.error[pose] * 1e6:.2f} um at pose {pose} ({state}); largest RSS {result.largest_rss * 1e6:.2f} um"
    )
    if len(result.failed_rows):
        print(result.failures())
    meets = result.meets_requirement
    if requirement is not None and meets is not None:
        print(
            f"requirement {requirement * 1e3:g} mm: the worst case meets it at {int(meets.sum())} of {len(meets)} poses"
        )
    if result.probability is not None:
        low = int(np.argmin(result.probability.p_within))
        p = result.probability
        print(
            f"lowest P(|error| <= requirement): {p.p_within[low]:.4f} (95 % CI {p.p_low[low]:.4f}-{p.p_high[low]:.4f})"
        )
    print(f"files in {out}")


def _allocate(args: argparse.Namespace) -> None:
    import numpy as np

    from deltatol.analysis.allocation import STATISTICAL, WORST_CASE, CostModel, Requirement, allocate
    from deltatol.folders import allocation as allocation_files
    from deltatol.units import typed_quantity

    if args.samples < 100:
        raise InvalidParameterError("--samples", args.samples, "at least 100 Monte Carlo samples per pose")
    robot = _load_robot(args)
    if args.tol_file and args.free:
        raise InvalidParameterError("--free", args.free, "give --free items or a --tol-file, not both")
    if args.tol_file:
        free = allocation_files.read_free(args.tol_file, robot.description)
    elif args.free:
        cost = CostModel(k=args.cost_k)
        free = allocation_files.parse_free(args.free, robot.description, args.distribution, cost, typed=True)
    else:
        raise InvalidParameterError("--free", None, "name the free parameters: --free PATTERN=TIGHTEST:LOOSEST ...")
    directions = None
    if args.along is not None:
        axis = args.along.strip().lower()
        sign = -1.0 if axis.startswith("-") else 1.0
        letter = axis[1:] if axis[:1] in ("+", "-") else axis  # one sign at most: '+-z' is no axis
        if letter not in ("x", "y", "z"):
            raise InvalidParameterError("--along", args.along, "x, y or z (both signs), or +x, -x, +y, -y, +z, -z")
        unit = np.eye(3)["xyz".index(letter)]
        directions = np.array([unit, -unit]) if axis == letter else np.array([sign * unit])
    requirement = Requirement(
        limit=typed_quantity(args.require, "length", "--require"),
        kind=STATISTICAL if args.probability is not None else WORST_CASE,
        probability=args.probability,
        directions=directions,
        samples=args.samples,
        seed=args.seed,
    )
    q = _workspace(args, robot)
    say = (lambda message: None) if args.quiet else (lambda message: print(f"  {message} ...", flush=True))
    from deltatol.analysis import distributed
    from deltatol.tolerance.spec import Tolerance, ToleranceSpec

    loosest = ToleranceSpec(tuple(Tolerance(p.name, -p.loosest, p.loosest) for p in free))
    samples = args.samples if requirement.kind == STATISTICAL else 0
    seconds = distributed.allocation_seconds(len(q), samples, len(free))
    with distributed.cluster(robot, loosest, seconds, args.workers, args.in_process, args.scheduler) as chunks:
        result = allocate(robot, free, q, requirement, progress=say, map_chunks=chunks)
    out = allocation_files.write(result, args.out, figures=not args.no_figures)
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
        f"{robot.name}: {len(free)} free parameters over {len(result.q)} poses; total cost {design.total_cost:.6g}; "
        f"{shown}"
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
    print(f"files in {out}")


def _check_built_name(name: str, robot: Robot, option: str, where: str) -> None:
    """Refuse a joint-range (limit) parameter as an as-built value (a file's row or a typed item): a
    limit says where a joint may go, not what was made, and compensation keeps the nominal's."""
    if name in robot.description.limits:
        raise InvalidParameterError(
            option, where, f"{name!r} is a joint-range (limit) parameter, not a manufactured dimension"
        )


def _read_as_built(path: str, robot: Robot) -> dict[str, float | str]:
    """As-built parameter values [m or rad] from a CSV: ``parameter,value`` (values with units,
    ``units.typed_quantity``) or the ``identified_parameters.csv`` that ``deltatol calibrate``
    writes (``identified_m``: the header gives the unit). Read through ``user_files.read_text``."""
    import csv
    import io

    from deltatol.io.user_files import MAX_TABLE_BYTES, InputFileError, read_text
    from deltatol.units import parse_number, reason, typed_quantity

    try:
        reader = csv.DictReader(io.StringIO(read_text(path, "--as-built", MAX_TABLE_BYTES), newline=""))
        numbered = [(reader.line_num, row) for row in reader]  # row numbers as a spreadsheet shows them
    except InputFileError as exc:
        raise InvalidParameterError("--as-built", path, f"cannot read it as a CSV file ({reason(exc)})") from None
    except csv.Error as exc:
        raise InvalidParameterError("--as-built", path, f"cannot read it as a CSV file ({exc})") from None
    rows = [row for _, row in numbered]
    if not rows or "parameter" not in rows[0] or not ({"value", "identified_m"} & set(rows[0])):
        raise InvalidParameterError(
            "--as-built", path, "a CSV with columns parameter,value (with units) or parameter,identified_m"
        )
    if {"value", "identified_m"} <= set(rows[0]):
        raise InvalidParameterError(
            "--as-built", path, "columns value and identified_m both give the as-built values; keep one of them"
        )
    column = "value" if "value" in rows[0] else "identified_m"
    kinds = {name: robot.description.kind(name) for name in robot.description.defaults}
    values: dict[str, float | str] = {}
    for number, row in numbered:
        where = f"{path} row {number}"
        name = (row.get("parameter") or "").strip()
        cell = row.get(column)
        if None in row or cell is None:
            raise InvalidParameterError("--as-built", where, "the row's cells do not match the header's columns")
        if not name:
            raise InvalidParameterError("--as-built", where, "no parameter name in column 'parameter'")
        if name in values:
            raise InvalidParameterError("--as-built", where, f"parameter {name!r} is listed twice")
        _check_built_name(name, robot, "--as-built", where)
        if name not in kinds:
            values[name] = cell.strip()  # refused by the model with its parameters listed
        elif column == "value":
            values[name] = cell.strip()  # checked here, converted by the model as typed
            typed_quantity(values[name], kinds[name], f"--as-built {where}, {name} (column 'value')", name)
        else:
            try:
                values[name] = parse_number(cell, where)
            except InvalidParameterError:
                raise InvalidParameterError(
                    "--as-built", where, f"{name}: identified_m = {cell!r} is not a number [m or rad]"
                ) from None
    return values


def _compensate(args: argparse.Namespace) -> None:
    import numpy as np

    from deltatol._format import length
    from deltatol.analysis.compensation import compensate
    from deltatol.folders import analysis as analysis_files
    from deltatol.units import typed_quantity

    nominal = _load_robot(args)
    built_values: dict[str, float | str] = {}
    if args.as_built:
        built_values.update(_read_as_built(args.as_built, nominal))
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
        _check_built_name(key, nominal, "--as-built-set", item)
        described = nominal.description
        # a name the model lacks is left for variant() to refuse with the parameters listed
        if key in described.defaults:
            typed_quantity(text, described.kind(key), f"--as-built-set {item}", key)  # converted by variant()
        built_values[key] = text
    if not built_values:
        raise InvalidParameterError(
            "--as-built", None, "give the as-built robot: --as-built FILE.csv or --as-built-set NAME=VALUE"
        )
    as_built = nominal.variant(**built_values)
    q = _workspace(args, nominal)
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


#: the options of ``deltatol study`` that apply to each study, and their defaults
_STUDY_OPTIONS: dict[str, dict[str, object]] = {
    "delta-tolerance": {"grid": 31},
    "serial-links": {"robot": None, "points": 12, "samples": 10_001, "seed": 0, "no_xlsx": False},
    "calibration": {},
    "sensitivity": {"robot": None, "grid_plane": 40, "scheduler": None, "workers": None, "in_process": False},
}
_STUDY_FLAGS = {
    "scheduler": "--scheduler",
    "workers": "--workers",
    "in_process": "--in-process",
    "grid": "--grid",
    "robot": "--robot",
    "points": "--points",
    "samples": "--samples",
    "seed": "--seed",
    "no_xlsx": "--no-xlsx",
    "grid_plane": "--grid-plane",
}


def _check_study_options(args: argparse.Namespace) -> None:
    """Refuse options that the chosen study does not read (they would be ignored), fill in the
    defaults of those it does, and refuse sizes over the limits (``deltatol.limits``) before it runs."""
    from deltatol.limits import FLOAT, check_memory
    from deltatol.tolerance.workspace import MAX_POSES

    own = _STUDY_OPTIONS[args.name]
    for key, flag in _STUDY_FLAGS.items():
        value = getattr(args, key)
        if key in own:
            if value is None or value is False:
                setattr(args, key, own[key] if value is None else value)
        elif value is not None and value is not False:
            users = [n for n, o in _STUDY_OPTIONS.items() if key in o]
            raise InvalidParameterError(flag, value, f"{args.name} does not use {flag} (it is for {', '.join(users)})")
    if "seed" in own and args.seed < 0:
        raise InvalidParameterError("--seed", args.seed, "a seed is a whole number >= 0")
    for key, least in (("grid", 2), ("grid_plane", 1), ("points", 1), ("samples", 1)):
        if key in own and getattr(args, key) < least:
            raise InvalidParameterError(_STUDY_FLAGS[key], getattr(args, key), f"must be a whole number >= {least}")
    sizes = {"grid": (3, "motor grid"), "grid_plane": (2, "plane grid")}
    for key, (power, what) in sizes.items():
        if key in own:
            n = getattr(args, key)
            if n**power > MAX_POSES:
                raise TooLargeError(
                    f"{_STUDY_FLAGS[key]} {n} gives a {what} of {n:,}^{power} = {n**power:,} poses, over the limit of "
                    f"{MAX_POSES:,} (about {float(n**power) * FLOAT * 200:.3g} bytes of results); use a smaller "
                    f"{_STUDY_FLAGS[key]}",
                    n**power,
                    MAX_POSES,
                    "poses",
                )
    if args.name == "serial-links":
        rows = args.points * 6 * args.samples
        check_memory(
            float(rows) * FLOAT * 24,
            f"--points {args.points} x 6 links x --samples {args.samples} = {rows:,} swept rows",
            "use fewer --points or --samples",
        )


def _study(args: argparse.Namespace) -> None:
    from dataclasses import replace

    from deltatol.folders import studies as study_files
    from deltatol.folders.studies import progress_bar

    _check_study_options(args)
    bar = progress_bar(not args.quiet)
    if args.name == "sensitivity":
        from deltatol.kinematics.robot import load
        from deltatol.studies import sensitivity as ss

        if args.robot is None:
            raise InvalidParameterError("--robot", None, "sensitivity needs delta_revolute or delta_prismatic")
        from deltatol.analysis import distributed

        preset = ss.PRESETS.get(args.robot) or ss.preset_for(load(args.robot))  # refuses a non-Delta
        preset = replace(preset, grid=args.grid_plane)
        robot = load(preset.robot)
        seconds = ss.sweep_seconds(robot, preset)
        with distributed.cluster(robot, None, seconds, args.workers, args.in_process, args.scheduler) as chunks:
            sen = ss.run(preset, bar, map_chunks=chunks)
        study_files.write_sensitivity(sen, args.out)
        hold = sen.claims
        combos = [f"{d} z={z * 1e3:g} mm" for d in hold.directions for z in hold.heights if hold.all_hold(d, float(z))]
        print(
            f"sensitivity {args.robot}: {int(sen.map.ok.sum())} usable points; every paper claim holds for "
            f"{', '.join(combos) or 'no direction and height'}; files in {args.out}"
        )
        return
    if args.name == "calibration":
        from deltatol.studies import calibration

        cal = calibration.run(calibration.PRESET, bar)
        study_files.write_calibration(cal, args.out)
        print(f"calibration: error before {cal.before.max() * 1e6:.1f} um; see {args.out}/calibration.csv")
        return
    if args.name == "delta-tolerance":
        from deltatol.studies import delta_tolerance as dt

        result = dt.run(replace(dt.PRESET, grid=args.grid), bar)
        study_files.write_delta_tolerance(result, args.out)
        table = max(r.difference_mm for r in result.table1)
        print(
            f"delta-tolerance: {len(result.study.q)} poses; max error at "
            f"{result.tolerances_um[-1]:g} um: {result.study.levels[-1].max_error * 1e6:.1f} um; Table 1 "
            f"reproduced within {table:.4f} mm; files in {args.out}"
        )
        return
    from deltatol.studies import serial_links as sl

    if args.robot not in sl.PRESETS:
        raise InvalidParameterError("--robot", args.robot, "serial-links needs --robot abb_irb2600 or kuka_kr6")
    arm = replace(sl.PRESETS[args.robot], points=args.points, samples=args.samples, seed=args.seed)
    serial = sl.run(arm, bar)
    study_files.write_serial_links(serial, args.out, xlsx=not args.no_xlsx, progress=not args.quiet)
    ranking = ", ".join(n for n, *_ in serial.ranking)
    paper = ", ".join(arm.paper_ranking)
    print(
        f"serial-links {args.robot}: {serial.sweep.n_rows} rows; ranking {ranking} (paper: {paper}); "
        f"files in {args.out}"
    )


def _calibrate(args: argparse.Namespace) -> None:
    from deltatol.analysis.calibration import check_names
    from deltatol.folders.studies import calibrate

    robot = _load_robot(args)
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


def _view(args: argparse.Namespace) -> None:
    import numpy as np

    from deltatol.folders import scenes
    from deltatol.units import joint_kinds, typed_quantity

    robot = _load_robot(args)
    q = None
    if args.q:
        values = args.q.split(",")
        if len(values) != len(robot.actuated):
            raise InvalidParameterError(
                "--q",
                args.q,
                f"give {len(robot.actuated)} values, one per actuated joint ({', '.join(robot.actuated)})",
            )
        kinds = joint_kinds(robot.solver.prismatic)
        q = np.array(
            [
                typed_quantity(v, k, f"--q {args.q}", j, "joint")
                for v, k, j in zip(values, kinds, robot.actuated, strict=True)
            ]
        )
        robot.fk(q)  # refuses a pose outside the limits or one that does not assemble before a server starts
    from deltatol.view.visualization import is_loopback

    serve = not args.html  # an exported scene needs no server
    if serve and not is_loopback(args.host):
        print(
            f"deltatol: warning: the meshcat page listens on {args.host}, not a loopback address: anyone who "
            "reaches this machine there can see the scene (its command socket stays on 127.0.0.1)",
            file=sys.stderr,
        )
    paths, host = args.package_path, args.host
    if args.study and scenes.is_analysis_folder(args.study):
        found = scenes.load_analysis(args.study, robot)  # refuses another robot or geometry
        scene = scenes.analysis_scene(robot, found, q, package_paths=paths, host=host, serve=serve)
    elif args.study:
        data = scenes.load_workspace_study(args.study)
        animate = not args.no_animation
        scene = scenes.workspace_scene(robot, data, q, animate=animate, package_paths=paths, host=host, serve=serve)
    else:
        scene = scenes.robot_scene(robot, q, package_paths=paths, host=host, serve=serve)
    if args.html:
        try:
            scene.save_html(args.html, f"deltatol: {args.robot}")
        finally:
            scene.close()
        print(f"wrote {args.html}")
        return
    scene.open()
    print(f"meshcat scene at {scene.url} (server on {args.host}); press Ctrl-C to stop", flush=True)
    try:
        import time

        while True:  # until Ctrl-C or SIGTERM, which end every command alike (main: exit 130 / 143)
            time.sleep(3600)
    finally:
        scene.close()


def _reproduce(args: argparse.Namespace) -> None:
    from deltatol.folders import reproduce as report

    index = report.reproduce(args.out, xlsx=not args.no_xlsx, progress=not args.quiet, quick=args.quick)
    print(f"report: {index}")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="deltatol", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="describe a robot model: joints, limits, parameters")
    _add_robot_arguments(info)
    info.set_defaults(func=_info)
    check = sub.add_parser("check", help="compute the papers' reference poses on the bundled models")
    check.set_defaults(func=_check)
    var = sub.add_parser("variants", help="write perturbed-link URDF variants and an index CSV")
    _add_robot_arguments(var)
    _add_tolerance_arguments(var)
    var.add_argument("--mode", choices=MODES, default="corners")
    var.add_argument("--n", type=_whole, default=11, help="samples per parameter (sweep) or in all (monte-carlo)")
    var.add_argument("--seed", type=_whole, default=0)
    var.add_argument("--out", required=True, help="output folder")
    _add_cluster_arguments(var)
    var.set_defaults(func=_variants)
    ana = sub.add_parser(
        "analyze",
        help="worst cases, probabilities and contributions of your tolerances over your workspace",
        description="Exact worst case (proven per pose, or an estimate with its bound), first-order RSS, "
        "Monte Carlo probability of meeting --require on the exact model, and each parameter's contribution.",
    )
    _add_robot_arguments(ana)
    _add_tolerance_arguments(ana)
    _add_workspace_arguments(ana)
    ana.add_argument("--require", help="accuracy target with a unit (0.1mm): probabilities and the pass map")
    ana.add_argument("--samples", type=_whole, default=0, help="Monte Carlo samples per pose on the exact model")
    ana.add_argument("--seed", type=_whole, default=0, help="Monte Carlo and workspace-sampling seed")
    ana.add_argument("--out", required=True, help="output folder (written whole, or left as it was)")
    ana.add_argument("--quiet", action="store_true", help="no progress bars")
    _add_cluster_arguments(ana)
    ana.set_defaults(func=_analyze)
    alloc = sub.add_parser(
        "allocate",
        help="the cheapest tolerances that meet an accuracy requirement over your workspace",
        description="Least-cost tolerances of the free parameters (c = a + b / t^k) whose exact worst case "
        "(or Monte Carlo probability, with --probability) meets --require at every pose, certified on the "
        "exact model; beside it the uniform and proportional (serial paper's eq. 4) rules.",
    )
    _add_robot_arguments(alloc)
    alloc.add_argument(
        "--free",
        action="append",
        default=[],
        metavar="PATTERN=TIGHTEST:LOOSEST",
        help="a free parameter (or glob) and its achievable half-widths with units (upper_arm_?=5um:100um); repeatable",
    )
    alloc.add_argument("--tol-file", metavar="FILE.toml", help="free parameters, ranges and costs from TOML (README)")
    alloc.add_argument(
        "--distribution",
        choices=["uniform", "normal"],
        default="uniform",
        help="with --probability: the deviations' shape",
    )
    alloc.add_argument("--cost-k", type=_real, default=1.0, help="exponent k of the cost a + b / t^k (default 1)")
    alloc.add_argument("--require", required=True, help="accuracy target with a unit (0.1mm)")
    alloc.add_argument(
        "--probability", type=_real, help="statistical requirement: P(|error| <= require) at every pose (0.9973)"
    )
    alloc.add_argument(
        "--along", metavar="AXIS", help="require only the error's component: z (both signs) or +z / -z (one-sided)"
    )
    _add_workspace_arguments(alloc)
    alloc.add_argument("--samples", type=_whole, default=10_000, help="Monte Carlo samples per pose (--probability)")
    alloc.add_argument("--seed", type=_whole, default=0, help="Monte Carlo and workspace-sampling seed")
    alloc.add_argument("--out", required=True, help="output folder (written whole, or left as it was)")
    alloc.add_argument("--no-figures", action="store_true", help="tables and summary only")
    alloc.add_argument("--quiet", action="store_true", help="no progress messages")
    _add_cluster_arguments(alloc)
    alloc.set_defaults(func=_allocate)
    comp = sub.add_parser(
        "compensate",
        help="joint commands that put an as-built robot's tool where the nominal robot's is, per pose",
    )
    _add_robot_arguments(comp)
    comp.add_argument(
        "--as-built",
        metavar="FILE.csv",
        help="as-built parameters: parameter,value (values with units) or calibrate's output",
    )
    comp.add_argument(
        "--as-built-set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="an as-built value with a unit (lower_arm_2=1.0001m); repeatable",
    )
    _add_workspace_arguments(comp)
    comp.add_argument("--seed", type=_whole, default=0, help="workspace-sampling seed")
    comp.add_argument("--out", required=True, help="output folder (written whole, or left as it was)")
    comp.set_defaults(func=_compensate)
    study = sub.add_parser("study", help="run one of the papers' studies and write its tables and figures")
    study.add_argument("name", choices=["delta-tolerance", "serial-links", "calibration", "sensitivity"])
    study.add_argument("--out", required=True, help="output folder")
    study.add_argument(
        "--robot",
        choices=["abb_irb2600", "kuka_kr6", "delta_revolute", "delta_prismatic"],
        help="serial-links: the arm; sensitivity: the Delta",
    )
    study.add_argument("--grid-plane", type=_whole, help="sensitivity: points per side of the plane grid (default 40)")
    study.add_argument("--grid", type=_whole, help="delta-tolerance: values per motor (default 31 -> 29,791 poses)")
    study.add_argument("--points", type=_whole, help="serial-links: survey points (default 12)")
    study.add_argument("--samples", type=_whole, help="serial-links: samples per link (default 10,001, the paper's)")
    study.add_argument("--seed", type=_whole, help="serial-links: seed of the survey points (default 0)")
    study.add_argument("--no-xlsx", action="store_true", help="serial-links: skip deviations.xlsx (slow to write)")
    study.add_argument("--quiet", action="store_true", help="no progress bars")
    _add_cluster_arguments(study)  # sensitivity: the design sweeps' maps
    study.set_defaults(func=_study)
    cal = sub.add_parser("calibrate", help="identify as-built parameters from measured tool positions")
    _add_robot_arguments(cal)
    cal.add_argument(
        "--measurements",
        required=True,
        help="CSV: <joint>_rad|_deg per revolute joint (<joint>_m|_mm per prismatic one) and x_m, y_m, z_m "
        "(or _mm, _um)",
    )
    cal.add_argument("--out", required=True, help="output folder")
    cal.add_argument("--parameters", help="comma-separated parameters to identify (default: the geometric lengths)")
    cal.set_defaults(func=_calibrate)
    view = sub.add_parser("view", help="meshcat scene of a robot (and a study's workspace) in the browser")
    _add_robot_arguments(view)
    view.add_argument(
        "--q",
        help="actuated joints, comma separated, with units: angles for revolute joints (20deg,30deg,40deg), "
        "lengths for prismatic ones (120mm); only 0 may be bare",
    )
    view.add_argument(
        "--study",
        help="a delta-tolerance study folder or a deltatol analyze folder (made for this robot and "
        "geometry): its workspace coloured by the worst-case error",
    )
    view.add_argument(
        "--html", help="write the scene as one self-contained HTML file instead of serving it (starts no server)"
    )
    view.add_argument(
        "--host",
        default="127.0.0.1",
        help="address the meshcat page listens on (default 127.0.0.1; another address is reachable from the network)",
    )
    view.add_argument("--no-animation", action="store_true", help="no animation through the workspace")
    view.set_defaults(func=_view)
    rep = sub.add_parser("reproduce", help="run the three papers' studies and write a report")
    rep.add_argument("--out", default="results", help="output folder (default: results)")
    rep.add_argument("--no-xlsx", action="store_true", help="skip the 720,072-row Excel files (saves ~3 min)")
    rep.add_argument("--quiet", action="store_true", help="no progress bars")
    rep.add_argument("--quick", action="store_true", help="small grids: a smoke run of the pipeline, not the papers")
    rep.set_defaults(func=_reproduce)
    return parser


#: a value that starts like a negative number, with or without a unit (-0.1mm, -40deg, -1.2)
_NEGATIVE = re.compile(r"^-(\d|\.\d)")


def _value_options(parser: argparse.ArgumentParser) -> set[str]:
    """The option strings of ``parser`` and its sub-commands that take a value."""
    found: set[str] = set()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                found |= _value_options(sub)
        elif action.option_strings and action.nargs != 0:
            found.update(action.option_strings)
    return found


def _join_negative_values(parser: argparse.ArgumentParser, argv: Sequence[str]) -> list[str]:
    """``--require -0.1mm`` as ``--require=-0.1mm``: argparse takes a value that starts with '-'
    and is not a plain number for an option and says "expected one argument"."""
    options = _value_options(parser)
    out: list[str] = []
    items = list(argv)
    i = 0
    while i < len(items):
        item = items[i]
        if item in options and i + 1 < len(items) and _NEGATIVE.match(items[i + 1]):
            out.append(f"{item}={items[i + 1]}")
            i += 2
            continue
        out.append(item)
        i += 1
    return out


def _check_paths(args: argparse.Namespace) -> None:
    """Refuse output paths that would replace a user's file or folder, and unusable seeds, before any work.

    The rule is output's (``check_dir``, ``check_file``), applied again when the files are written.
    """
    from deltatol.io.output import check_dir, check_file

    for option, kind in (("out", "an output folder, e.g. results"), ("html", "an HTML file to write, e.g. scene.html")):
        given = getattr(args, option, None)
        if given is not None and not given.strip():  # '' would name the current folder, or fall back to a server
            raise InvalidParameterError(f"--{option}", given, f"an empty path; give {kind}")
    out = getattr(args, "out", None)
    if out is not None and os.path.exists(out) and not os.path.isdir(out):
        raise InvalidParameterError("--out", out, "is an existing file, not a folder; name a folder to write into")
    if out is not None:
        # reproduce writes into its folder (open_dir); every other command replaces --out whole
        check_dir(out, replace=getattr(args, "func", None) is not _reproduce)
    html = getattr(args, "html", None)
    if html is not None:
        if os.path.isdir(html):
            raise InvalidParameterError("--html", html, "is a folder; name the HTML file to write, e.g. scene.html")
        parent = os.path.dirname(os.path.abspath(html))
        if not os.path.isdir(parent):
            raise InvalidParameterError("--html", html, f"its folder {parent} does not exist")
        check_file(html)
    seed = getattr(args, "seed", None)
    if seed is not None and seed < 0:
        raise InvalidParameterError("--seed", seed, "a seed is a whole number >= 0")


def _check_options(args: argparse.Namespace) -> None:
    """A person's network addresses and worker count, checked where they are read (before any
    work, any process): their option names the error; so is the environment numba reads when the
    first command module imports it (``NUMBA_NUM_THREADS=0`` fails inside that import)."""
    from deltatol._addresses import check_host, check_scheduler
    from deltatol._environment import check_numba_threads, drop_plot_backend
    from deltatol.limits import check_workers

    check_numba_threads()
    drop_plot_backend()  # figures are drawn on the Agg canvas, whatever the user's MPLBACKEND

    if getattr(args, "host", None) is not None:
        check_host(args.host, "--host")
    if getattr(args, "scheduler", None) is not None:
        check_scheduler(args.scheduler, "--scheduler")
    workers = getattr(args, "workers", None)
    if workers is not None:
        if workers < 1:
            raise InvalidParameterError("--workers", workers, "a number of worker processes >= 1")
        check_workers(workers, "--workers")


#: the exit status when the reader of stdout went away (``deltatol info | head -1``): a tool that
#: SIGPIPE ends reports 128 + 13 (the shell's pipeline status is the reader's own)
READER_GONE = 141


class _ReaderGone(BaseException):
    """stdout's reader closed the pipe: the command ends quietly (not an ``Exception``, so that no
    handler on the way takes it for the command's own failure)."""


class _Stdout:
    """``sys.stdout`` for one command: writing it when its reader is gone raises :class:`_ReaderGone`,
    any other failure (a full device) an :class:`~deltatol.io.output.OutputError`; the stream then
    goes to /dev/null, so that Python's own flush at exit finds nothing left to fail on."""

    def __init__(self, stream: object) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        try:
            return int(self._stream.write(text))  # type: ignore[attr-defined]
        except OSError as exc:
            raise self._failed(exc) from None

    def flush(self) -> None:
        try:
            self._stream.flush()  # type: ignore[attr-defined]
        except OSError as exc:
            raise self._failed(exc) from None

    def __getattr__(self, name: str) -> object:
        return getattr(self._stream, name)

    def _failed(self, exc: OSError) -> BaseException:
        import errno
        from pathlib import Path

        from deltatol.io.output import OutputError

        try:  # what is still buffered goes nowhere, now and at exit
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, self._stream.fileno())  # type: ignore[attr-defined]
            os.close(null)
        except (OSError, AttributeError, ValueError):  # not a file descriptor (a test's capture)
            pass
        if exc.errno == errno.EPIPE:
            return _ReaderGone()
        return OutputError(Path("the standard output"), exc.strerror or str(exc))


def main(argv: Sequence[str] | None = None) -> int:
    """Run one ``deltatol`` command; the exit status: 0, 2 for a refusal (one ``deltatol: error:``
    line; a standard output that cannot be written, e.g. a full device, too), 130 / 143 when
    SIGINT / SIGTERM ended it (one ``deltatol: interrupted`` line; whatever it was writing is left
    as it was before), :data:`READER_GONE` (141, nothing printed) when the reader of its output
    closed the pipe before the end (``| head``): the command stops there, as tools ended by
    SIGPIPE do.

    Without ``argv`` (the process's own command line) the process ends here, once its exit hooks
    have run: the interpreter's teardown of numba, Pinocchio and the rest takes about a second
    and runs with Python's default signal handlers, so a SIGTERM then would kill it silently.
    """
    status = _command(argv)
    if argv is None:
        _end_process(status)
    return status


def _end_process(status: int) -> None:
    """End the process with ``status`` as the interpreter would, without its module teardown:
    other threads' shutdown and the ``atexit`` hooks first (meshcat's server, logging), then the
    standard streams flushed."""
    import atexit
    import contextlib
    import threading

    shutdown = getattr(threading, "_shutdown", None)  # what Python's own exit runs first
    if shutdown is not None:
        shutdown()
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):
            stream.flush()
    os._exit(status)


def _command(argv: Sequence[str] | None) -> int:
    """:func:`main`'s command, in this process."""
    from deltatol import _signals

    previous = _signals.install()
    real = sys.stdout
    guard = _Stdout(real)
    sys.stdout = guard  # type: ignore[assignment]
    try:
        try:
            status = _main(argv)
        except SystemExit:  # argparse's --help or usage error: its text flushed here, not at exit
            _flush(guard)
            raise
        return status if _flush(guard) else 2
    except _ReaderGone:
        return READER_GONE
    except DeltatolError as exc:  # stdout that fails while argparse writes (the commands' own: in _main)
        print(f"deltatol: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        print(_signals.MESSAGE, file=sys.stderr, flush=True)
        return _signals.exit_status(exc)
    except Exception as exc:
        interrupt = _signals.interrupt_in(exc)
        if interrupt is None:
            raise
        print(_signals.MESSAGE, file=sys.stderr, flush=True)
        return _signals.exit_status(interrupt)
    finally:
        sys.stdout = real
        if argv is None:  # the process's own command line: the process ends next
            _signals.until_exit()
        else:
            _signals.restore(previous)


def _flush(guard: _Stdout) -> bool:
    """Flush the command's stdout; False (one error line printed) if it cannot be written."""
    try:
        guard.flush()
    except DeltatolError as exc:
        print(f"deltatol: error: {exc}", file=sys.stderr)
        return False
    return True


def _main(argv: Sequence[str] | None) -> int:
    import contextlib

    from deltatol.io.output import lock_dir

    parser = build_parser()
    args = parser.parse_args(_join_negative_values(parser, sys.argv[1:] if argv is None else argv))
    shown = warnings.showwarning

    def show(message: Warning | str, category: type[Warning], *rest: object, **named: object) -> None:
        """deltatol's own warnings as one line, like its errors; others as Python shows them."""
        if issubclass(category, DeltatolWarning):
            print(f"deltatol: warning: {message}", file=sys.stderr)
        else:
            shown(message, category, *rest, **named)  # type: ignore[arg-type]

    warnings.showwarning = show
    try:
        _check_options(args)
        _check_paths(args)
        # a command that writes a folder holds its lock for the whole run, computing included
        with lock_dir(args.out) if getattr(args, "out", None) else contextlib.nullcontext():
            args.func(args)
    except DeltatolError as exc:
        print(f"deltatol: error: {exc}", file=sys.stderr)
        return 2
    finally:
        warnings.showwarning = shown
    return 0

