"""``deltatol info ROBOT``: a robot model's joints, limits and parameters."""

from __future__ import annotations

import argparse

from deltatol.cli.arguments import Subparsers, add_quiet, add_robot_arguments, load_robot


def add_parser(sub: Subparsers[argparse.ArgumentParser]) -> None:
    """The ``info`` command's parser."""
    info = sub.add_parser("info", help="describe a robot model: joints, limits, parameters")
    add_robot_arguments(info)
    add_quiet(info, "accepted for the same flags everywhere (info prints no progress)")
    info.set_defaults(func=run)


def run(args: argparse.Namespace) -> None:
    """Print the robot's joints, limits and parameters."""
    import numpy as np

    robot = load_robot(args)
    print(f"{robot.name}: {robot.description.path}")
    print(f"  tool frame: {robot.tool_name}")
    if robot.description.xacro_args:
        print(f"  xacro arguments: {' '.join(f'{k}:={v}' for k, v in robot.description.xacro_args)}")
    cut = robot.description.cut()
    if cut is not None:
        print(f"  base: {cut.base} (joints cut away: {', '.join(cut.joints) or 'none'})")
    if robot.lock:
        print(f"  locked joints: {', '.join(robot.lock)}")
    print(f"  actuated joints: {', '.join(robot.actuated)}")
    unit = ["mm" if p else "deg" for p in robot.solver.prismatic]
    for name, lo, hi, u in zip(robot.actuated, robot.lower, robot.upper, unit, strict=True):
        if name in robot.continuous:  # its solver limits are a stand-in for none
            print(f"    {name:10s} continuous (any angle)")
            continue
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
