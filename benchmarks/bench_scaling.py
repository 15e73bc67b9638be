"""Time and peak memory of ``analyze`` as parameters and poses grow: no cliff (run by hand).

    python -P benchmarks/bench_scaling.py [--poses 1000,10000,100000] [--million]
        [--robots ur5,delta] [--parameters 6,10,15,20,30,50] [--baseline DIR]

Every case runs in a fresh process (``python -P``), which analyses 20 poses first (numba's
kernels compiled or loaded from their cache, the imports paid) and then times ``analyze`` of the
case: the worst case of the tool point (and of a serial arm's rotation) with first-order moments,
in this process (no Dask). The parent reads the child's peak resident memory from
``os.wait4`` (``ru_maxrss``: the whole process, the interpreter and its imports included) and
prints, per case, the seconds of ``analyze``, the peak, the share of poses proven, and the
memory estimate ``analyze`` makes before the job runs (``Analysis.estimate``: held arrays and
one chunk's, an upper estimate of the arrays, not of the interpreter).

- UR5 (example-robot-data): the first k of the joint origins' x, y, z (shoulder to wrist 3,
  +-20 um), then their roll, pitch, yaw (+-0.01 deg); random poses in [-pi, pi]^6 (seed 0).
- Revolute Delta (bundled): its independent lengths (+-30 um), at most 16 (base and platform
  radii, arms, rods, rod spacing); random motor angles within the limits (seed 0). Larger k are
  printed as not applicable.

``--baseline DIR`` runs every case also against the deltatol source tree ``DIR`` (a
``git worktree`` of an older commit: its package first on ``PYTHONPATH``), interleaved
(baseline, this tree, baseline, ...) so that the machine's load falls on both alike, and prints
the ratio.
"""

from __future__ import annotations

import argparse
import importlib.metadata
import json
import os
import subprocess
import sys
import time

import numpy as np

UR5 = str(
    importlib.metadata.distribution("example-robot-data").locate_file(
        "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"
    )
)
DELTA_LENGTHS = (
    [f"upper_arm_{i}" for i in (1, 2, 3)]
    + [f"lower_arm_{i}{s}" for i in (1, 2, 3) for s in "ab"]
    + [f"base_radius_{i}" for i in (1, 2, 3)]
    + [f"platform_radius_{i}" for i in (1, 2, 3)]
    + ["rod_spacing"]
)
WARM_POSES = 20


def case(robot_name: str, k: int, poses: int) -> dict[str, object]:
    """Run one case in this process: its figures (JSON-ready)."""
    import deltatol
    from deltatol.analysis.engine import analyze
    from deltatol.tolerance.spec import ToleranceSpec

    rng = np.random.default_rng(0)
    if robot_name == "ur5":
        robot = deltatol.load(UR5)
        joints = list(robot.actuated)
        names = [f"{j}.{a}" for a in ("x", "y", "z") for j in joints]
        names += [f"{j}.{a}" for a in ("roll", "pitch", "yaw") for j in joints]
        names += [f"wrist_3_link-tool0_fixed_joint.{a}" for a in ("x", "y", "z", "roll", "pitch", "yaw")]
        names = names[:k]
        bounds = {n: np.deg2rad(0.01) if robot.description.kind(n) == "angle" else 20e-6 for n in names}
        q = rng.uniform(-np.pi, np.pi, size=(poses, 6))
    else:
        robot = deltatol.load("delta_revolute")
        bounds = {n: 30e-6 for n in DELTA_LENGTHS[:k]}
        q = rng.uniform(robot.lower, robot.upper, size=(poses, 3))
    spec = ToleranceSpec.symmetric(bounds)
    analyze(robot, spec, q[:WARM_POSES])
    t0 = time.perf_counter()
    result = analyze(robot, spec, q)
    elapsed = time.perf_counter() - t0
    estimate = getattr(result, "estimate", None)  # None: a baseline tree that made none
    return {
        "seconds": elapsed,
        "proven": float(result.worst.proven.mean()),
        "estimate_bytes": estimate.peak if estimate is not None else float("nan"),
        "timings": result.timings,
    }


def run_child(robot: str, k: int, poses: int, source: str | None) -> dict[str, object]:
    """One case in a fresh process; its figures and its peak memory [bytes]."""
    env = dict(os.environ)
    if source is not None:
        env["PYTHONPATH"] = source + os.pathsep + env.get("PYTHONPATH", "")
    command = [sys.executable, "-P", "-W", "ignore", __file__, "--child", f"{robot},{k},{poses}"]
    child = subprocess.Popen(command, stdout=subprocess.PIPE, text=True, env=env)
    assert child.stdout is not None
    out = child.stdout.read()
    _, status, usage = os.wait4(child.pid, 0)  # the child's own rusage (Popen has not reaped it)
    child.returncode = os.waitstatus_to_exitcode(status)
    if child.returncode != 0:
        return {"failed": child.returncode}
    figures: dict[str, object] = json.loads(out.strip().splitlines()[-1])
    figures["peak_bytes"] = usage.ru_maxrss * 1024  # kB on Linux
    return figures


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--poses", default="1000,10000,100000", help="pose counts (comma-separated)")
    parser.add_argument("--million", action="store_true", help="also 10^6 poses")
    parser.add_argument("--robots", default="ur5,delta", help="ur5, delta (comma-separated)")
    parser.add_argument("--parameters", default="6,10,15,20,30,50", help="parameter counts (comma-separated)")
    parser.add_argument("--baseline", default=None, help="a deltatol source tree to compare with (interleaved)")
    parser.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        robot, k, poses = args.child.split(",")
        print(json.dumps(case(robot, int(k), int(poses))))
        return
    poses = [int(p) for p in args.poses.split(",")] + ([1_000_000] if args.million else [])
    print("| robot | parameters | poses | seconds | peak memory | proven | estimate (arrays) |", end="")
    print(" baseline seconds | baseline peak | ratio |" if args.baseline else "")
    print("|---" * (10 if args.baseline else 7) + "|")
    for robot in args.robots.split(","):
        for k in (int(p) for p in args.parameters.split(",")):
            for n in poses:
                if robot == "delta" and k > len(DELTA_LENGTHS):
                    print(f"| {robot} | {k} | {n:,} | n/a (the Delta has {len(DELTA_LENGTHS)} lengths) |")
                    continue
                base = run_child(robot, k, n, args.baseline) if args.baseline else None
                new = run_child(robot, k, n, None)
                print(f"| {robot} | {k} | {n:,} | {_cells(new)} |", end="")
                if base is not None:
                    ratio = (
                        f"{float(base['seconds']) / float(new['seconds']):.2f}"  # type: ignore[arg-type]
                        if "seconds" in base and "seconds" in new
                        else "-"
                    )
                    print(f" {_cells(base, short=True)} | {ratio} |", flush=True)
                else:
                    print("", flush=True)


def _cells(figures: dict[str, object], short: bool = False) -> str:
    if "failed" in figures:
        return f"failed ({figures['failed']})" + (" | -" if short else " | - | - | -")
    seconds = f"{float(figures['seconds']):.2f}"  # type: ignore[arg-type]
    peak = f"{float(figures['peak_bytes']) / 2**20:.0f} MiB"  # type: ignore[arg-type]
    if short:
        return f"{seconds} | {peak}"
    estimate = f"{float(figures['estimate_bytes']) / 2**20:.0f} MiB"  # type: ignore[arg-type]
    return f"{seconds} | {peak} | {float(figures['proven']):.1%} | {estimate}"  # type: ignore[arg-type]


if __name__ == "__main__":
    main()
