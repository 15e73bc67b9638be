"""``deltatol view ROBOT``: a meshcat scene of a robot (and a study's workspace) in the browser."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING

from deltatol.cli.arguments import Subparsers, add_quiet, add_robot_arguments, load_robot
from deltatol.errors import InvalidParameterError

if TYPE_CHECKING:
    import numpy as np

    from deltatol.kinematics.robot import Robot


def add_parser(sub: Subparsers[argparse.ArgumentParser]) -> None:
    """The ``view`` command's parser."""
    view = sub.add_parser("view", help="meshcat scene of a robot (and a study's workspace) in the browser")
    add_robot_arguments(view)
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
    add_quiet(view, "accepted for the same flags everywhere (view shows no progress bar)")
    view.set_defaults(func=run)


def pose(args: argparse.Namespace, robot: Robot) -> np.ndarray | None:
    """The pose of ``--q`` (values with units, one per actuated joint), checked on the robot; or None."""
    if not args.q:
        return None
    import numpy as np

    from deltatol.units import joint_kinds, typed_quantity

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
    return q


def run(args: argparse.Namespace) -> None:
    """Serve the scene (until Ctrl-C) or write it to ``--html``."""
    from deltatol.folders import scenes

    robot = load_robot(args)
    q = pose(args, robot)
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
