"""The ``deltatol`` command line."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

import numpy as np

from .description import bundled_robots
from .errors import DeltatolError
from .robot import load


def _info(args: argparse.Namespace) -> None:
    robot = load(args.robot)
    print(f"{robot.name}: {robot.description.path}")
    print(f"  actuated joints: {', '.join(robot.actuated)}")
    unit = ["mm" if p else "deg" for p in robot.solver.prismatic]
    for name, lo, hi, u in zip(robot.actuated, robot.lower, robot.upper, unit, strict=True):
        scale = np.degrees(1.0) if u == "deg" else 1000.0
        print(f"    {name:10s} [{lo * scale:9.3f}, {hi * scale:9.3f}] {u}")
    print(f"  loop closures: {len(robot.closures)}")
    print("  parameters [mm]:")
    for key, value in robot.parameters.items():
        follows = robot.description.derived.get(key)
        print(f"    {key:18s} {value * 1000:10.4f}" + (f"   (follows {follows})" if follows else ""))


def _check(args: argparse.Namespace) -> None:
    """Reference poses of the papers, computed on the bundled models."""
    del args
    delta = load("delta_revolute")
    p = delta.fk(np.radians([80.0, 80.0, 80.0])) * 1000
    print(
        "delta_revolute, motors at 80, 80, 80 deg: platform centre "
        f"({p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}) mm   [paper Table 1: (0, 0, -1368.40) mm]"
    )
    abb = load("abb_irb2600", d1=0.44475)
    q = [1.57, 1.34, 1.75, 0.87, 0.18, 2.15]
    p = abb.fk(q, check_limits=False) * 1000
    print(
        f"abb_irb2600, d1 = 444.75 mm at Table 3's joints: ({p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}) mm   "
        "[paper Table 3: (-11.504, 159.7782, 635.3439) mm]"
    )
    try:
        abb.check_limits(np.atleast_2d(q))
    except DeltatolError as exc:
        print(f"  note: {exc}")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="deltatol", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    info = sub.add_parser("info", help="describe a robot model: joints, limits, parameters")
    info.add_argument("robot", help=f"bundled name ({', '.join(bundled_robots())}) or a URDF/xacro path")
    info.set_defaults(func=_info)
    check = sub.add_parser("check", help="compute the papers' reference poses on the bundled models")
    check.set_defaults(func=_check)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except DeltatolError as exc:
        print(f"deltatol: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
