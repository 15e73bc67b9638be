"""Speed of the serial-arm error model against its previous implementation (run by hand).

    python benchmarks/bench_serial.py [--poses 100000] [--old-poses 10000] [--analyze-poses 100000]

Example-robot-data's UR5 with 50 joint-origin parameters (every origin on the tool's chain
and two that do not move the tool; +-50 um, +-0.01 deg), random poses.

1. Each stage of ``PinocchioErrorModel`` (``linear``, ``remainder`` of the point and of the
   rotation, ``tool_points``, ``exact`` at 64 corners per pose as the worst case passes them
   and at 1000 Monte Carlo samples shared by every pose, in the chunks ``worst_case`` and
   ``statistics`` use) over ``--poses``, against the previous implementation (commit
   d33b7b5, read from git: a Pinocchio sweep of the poses from Python, then numpy) over
   ``--old-poses`` (it holds (N, 7, k, 6) world twists: 10^5 poses would not fit), both per
   pose, measured in the same run; the largest difference of their results.
2. ``analyze`` end to end over ``--analyze-poses`` (the issue's 10^5 poses, target 5 s for the
   worst case and RSS), its time split into the error model's calls and the rest.
3. What the worst case costs besides the corner search over ``--poses``: the remainders, the
   exact errors of C candidates per pose, both for the point and the rotation, for C = 1, 16, 64.

Timings are the best of a few runs (the machine is shared); numba's compiled kernels are
cached on disk and warmed up first.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import subprocess
import sys
import time
from collections import defaultdict
from pathlib import Path
from types import ModuleType

import numpy as np

import deltatol
from deltatol.analysis import engine
from deltatol.analysis import worst_case as worst_case_module
from deltatol.analysis.corners import search as corner_search
from deltatol.analysis.pinocchio_model import PinocchioErrorModel
from deltatol.analysis.statistics import probability
from deltatol.analysis.worst_case import CHUNK
from deltatol.tolerance.spec import ToleranceSpec

OLD_COMMIT = "d33b7b5"
UR5 = Path(
    str(
        importlib.metadata.distribution("example-robot-data").locate_file(
            "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
        )
    )
)


def ur5_fifty() -> tuple[deltatol.Robot, list[str], ToleranceSpec]:
    robot = deltatol.load(UR5)
    joints = ["world_joint", *robot.actuated, "wrist_3_link-tool0_fixed_joint"]
    names = [f"{j}.{a}" for j in joints for a in ("x", "y", "z", "roll", "pitch", "yaw")]
    names += ["ee_fixed_joint.x", "ee_fixed_joint.y"]
    bounds = {n: np.deg2rad(0.01) if robot.description.kind(n) == "angle" else 50e-6 for n in names}
    return robot, names, ToleranceSpec.symmetric(bounds)


def old_model_class() -> type | None:
    """The previous ``PinocchioErrorModel``, from git (None outside the repository)."""
    root = Path(__file__).resolve().parents[1]
    try:
        text = subprocess.run(
            ["git", "show", f"{OLD_COMMIT}:deltatol/analysis/pinocchio_model.py"],
            cwd=root,
            check=True,
            capture_output=True,
            text=True,
        ).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    name = "deltatol.analysis._previous_pinocchio_model"
    module = ModuleType(name)
    module.__package__ = "deltatol.analysis"
    sys.modules[name] = module
    exec(compile(text, f"{OLD_COMMIT}:pinocchio_model.py", "exec"), module.__dict__)
    return module.PinocchioErrorModel  # type: ignore[no-any-return]


def best(fn: object, repeats: int = 3) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()  # type: ignore[operator]
        times.append(time.perf_counter() - start)
    return min(times)


def chunked(model: object, q: np.ndarray, deviations: np.ndarray, step: int) -> None:
    """``model.exact`` over ``q`` in chunks of ``step`` poses, with the same deviations (a
    chunk's worth) each time."""
    for start in range(0, len(q), step):
        rows = q[start : start + step]
        model.exact(rows, deviations[: len(rows)])  # type: ignore[attr-defined]


def stages(poses: int, old_poses: int) -> None:
    robot, names, spec = ur5_fifty()
    k = len(names)
    rng = np.random.default_rng(0)
    q = rng.uniform(-np.pi, np.pi, size=(poses, 6))
    new = PinocchioErrorModel(robot, names)
    old_class = old_model_class()
    old = old_class(robot, names) if old_class is not None else None
    corners = spec.centre + rng.choice([-1.0, 1.0], size=(CHUNK, 64, k)) * spec.half_width
    samples = rng.uniform(spec.lower, spec.upper, size=(1000, k))
    mc_step = 2_000_000 // 1000  # statistics.probability's chunk

    new.exact(q[:50], corners[:50])  # warm-up: compiled kernels (cached on disk)
    new.exact(q[:50], np.broadcast_to(samples, (50, *samples.shape)))
    work = {
        "linear": (lambda m, qq: m.linear(qq), 1),
        "remainder (point)": (lambda m, qq: m.remainder(qq, spec.centre, spec.half_width), 1),
        "remainder (rotation)": (lambda m, qq: m.remainder(qq, spec.centre, spec.half_width, rotation=True), 1),
        "tool_points": (lambda m, qq: m.tool_points(qq), 1),
        "exact, 64 corners": (lambda m, qq: chunked(m, qq, corners, CHUNK), 1),
        "exact, 1000 samples": (
            lambda m, qq: chunked(m, qq, np.broadcast_to(samples, (mc_step, *samples.shape)), mc_step),
            10,
        ),
    }
    print(f"UR5, {k} parameters; new over {poses} poses, previous over {old_poses} poses (per pose below)")
    for label, (fn, shrink) in work.items():
        n_new = max(1, poses // shrink)
        t_new = best(lambda fn=fn, n_new=n_new: fn(new, q[:n_new])) / n_new
        line = f"  {label:22s} new {t_new * 1e6:9.3f} us/pose ({t_new * 1e5:7.3f} s per 10^5)"
        if old is not None:
            n_old = max(1, old_poses // shrink // (8 if "exact" in label else 1))

            def run_old(fn: object = fn, n_old: int = n_old) -> None:
                old._last = None  # its pose sweep is part of every stage here
                fn(old, q[:n_old])  # type: ignore[operator]

            t_old = best(run_old, repeats=1) / n_old
            line += f"   previous {t_old * 1e6:9.1f} us/pose (over {n_old})   ratio {t_old / t_new:7.1f}"
        print(line, flush=True)
    if old is not None:
        rows = q[:200]
        # the previous model composed the world joint's origin after the first joint's (the
        # order of the file), inexact at second order ("all parameters at once" was flagged):
        # the results are compared without those six parameters, where both are exact
        same = [i for i, n in enumerate(names) if not n.startswith("world_joint.")]
        kept = [names[i] for i in same]
        a, b = PinocchioErrorModel(robot, kept), old_class(robot, kept)  # type: ignore[misc]
        sampled = np.broadcast_to(samples[:64, same], (200, 64, len(same)))
        worst = max(
            np.abs(a.linear(rows) - b.linear(rows)).max(),
            np.abs(a.tool_points(rows) - b.tool_points(rows)).max(),
            np.abs(a.exact(rows, corners[:200][:, :, same])[0] - b.exact(rows, corners[:200][:, :, same])[0]).max(),
            np.abs(a.exact(rows, sampled)[0] - b.exact(rows, sampled)[0]).max(),
        )
        print(f"  largest difference new - previous (linear, tool points, exact; {len(same)} parameters): {worst:.1e}")
        for rotation in (False, True):
            ratio = old.remainder(rows, spec.centre, spec.half_width, rotation=rotation) / new.remainder(
                rows, spec.centre, spec.half_width, rotation=rotation
            )
            print(f"  previous remainder bound / new one ({'rotation' if rotation else 'point'}): ", end="")
            print(f"{ratio.min():.1f} to {ratio.max():.1f}")


def analyze_total(poses: int) -> None:
    """``analyze`` end to end, its time split by wrapping the model's methods and the search."""
    robot, names, spec = ur5_fifty()
    q = np.random.default_rng(1).uniform(-np.pi, np.pi, size=(poses, 6))
    engine.analyze(robot, spec, q[:20])  # warm-up
    spent: dict[str, float] = defaultdict(float)
    wrapped = []

    def timed(owner: object, attr: str, label: str) -> None:
        original = getattr(owner, attr)

        def wrapper(*args: object, **kwargs: object) -> object:
            start = time.perf_counter()
            try:
                return original(*args, **kwargs)
            finally:
                spent[label] += time.perf_counter() - start

        setattr(owner, attr, wrapper)
        wrapped.append((owner, attr, original))

    for method in ("linear", "remainder", "exact", "tool_points", "exactness", "__init__"):
        timed(PinocchioErrorModel, method, f"model.{method}")
    timed(corner_search, "search", "corner_search.search")
    timed(worst_case_module, "largest_corner", "largest_corner")
    try:
        start = time.perf_counter()
        result = engine.analyze(robot, spec, q)
        total = time.perf_counter() - start
    finally:
        for owner, attr, original in reversed(wrapped):
            setattr(owner, attr, original)
    parts = ", ".join(f"{k} {v:.2f} s" for k, v in spent.items())
    rest = total - sum(spent.values())
    print(f"analyze, UR5, {len(names)} parameters, {poses} poses: {total:.1f} s ({parts}, the rest {rest:.2f} s)")
    print(f"  engine stages: {', '.join(f'{k} {v:.2f} s' for k, v in result.timings.items())}")
    turn = result.worst_rotation
    assert turn is not None
    point = result.worst
    gap = point.upper_bound - point.error
    turn_gap = np.degrees(np.nanmax(turn.upper_bound - turn.error))
    print(
        f"  proven {point.proven.mean():.0%} (point), {turn.proven.mean():.0%} (rotation); "
        f"candidates per pose {point.candidates.mean():.1f}; worst {np.nanmax(point.error) * 1e6:.1f} um, "
        f"bound above the estimate at most {np.nanmax(gap) * 1e6:.2f} um "
        f"({np.nanmax(gap / point.error):.2%}), rotation {turn_gap:.2e} deg"
    )


def budget(poses: int) -> None:
    """The worst case's cost besides the corner search: remainders and exact errors of C
    candidates per pose, point and rotation (chunks of ``worst_case.CHUNK`` poses)."""
    robot, names, spec = ur5_fifty()
    k = len(names)
    rng = np.random.default_rng(2)
    q = rng.uniform(-np.pi, np.pi, size=(poses, 6))
    model = PinocchioErrorModel(robot, names)
    setup = best(lambda: PinocchioErrorModel(robot, names).exactness(spec.lower, spec.upper), repeats=1)
    first = best(lambda: model.linear(q), repeats=2)
    points = best(lambda: model.tool_points(q), repeats=2)
    print(f"worst case besides the corner search, {poses} poses: setup (rates, exactness) {setup:.2f} s, ", end="")
    print(f"linear {first:.2f} s, tool points {points:.2f} s")
    for count in (1, 16, 64):
        signs = rng.choice([-1.0, 1.0], size=(CHUNK, count, k))

        def passes(signs: np.ndarray = signs) -> None:
            for rotation in (False, True):
                for start in range(0, poses, CHUNK):
                    rows = q[start : start + CHUNK]
                    model.remainder(rows, spec.centre, spec.half_width, rotation=rotation)
                    deviations = spec.centre + signs[: len(rows)] * spec.half_width
                    model.exact(rows, deviations)

        print(f"  C = {count:3d} candidates per pose: remainders + exact, point and rotation {best(passes, 2):.2f} s")


def monte_carlo(poses: int) -> None:
    robot, names, spec = ur5_fifty()
    q = np.random.default_rng(3).uniform(-np.pi, np.pi, size=(poses, 6))
    model = PinocchioErrorModel(robot, names)
    probability(model, q[:10], spec, 1e-3, 1000)
    elapsed = best(lambda: probability(model, q, spec, 1e-3, 1000), repeats=1)
    print(f"statistics.probability, {poses} poses x 1000 samples: {elapsed:.1f} s")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", type=int, default=100_000)
    parser.add_argument("--old-poses", type=int, default=10_000)
    parser.add_argument("--analyze-poses", type=int, default=100_000)
    args = parser.parse_args()
    stages(args.poses, args.old_poses)
    budget(args.poses)
    monte_carlo(args.poses // 10)
    analyze_total(args.analyze_poses)


if __name__ == "__main__":
    main()
