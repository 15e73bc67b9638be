"""Whole ``deltatol analyze`` processes, cold (empty numba cache) and warm, against a baseline (run by hand).

Each job runs in fresh processes: cold with ``NUMBA_CACHE_DIR`` set to an empty folder (every
kernel the job needs is compiled), then warm with the same folder (every kernel loaded from it).
Each figure is printed with the job's stages from its ``summary.json`` (``timings_s``: setup,
first order, worst case, Monte Carlo), the compile time the first run reports, and the ratio to
a baseline run in the same benchmark, interleaved with the jobs so that a load falls on both:
a fresh ``python`` process computing the Delta's worst case by plain numpy brute force over the
64 corners of its six arm lengths, the poses' sines and cosines computed once (the equal-rod
closed form, three-sphere intersection).

    python -P benchmarks/bench_first_run.py [--grid 11] [--samples 300] [--warm 2] [--no-cold]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

#: the Delta's six arm lengths (the issue's "user's Delta": 30 um each)
ARMS = [f"upper_arm_{i}" for i in (1, 2, 3)] + [f"lower_arm_{i}" for i in (1, 2, 3)]
TOL = 30e-6

BASELINE = r"""
import sys, time, itertools
import numpy as np
t0 = time.perf_counter()
data = np.load(sys.argv[1])
q, base, plat, phi, up, low = (data[k] for k in ("q", "base", "plat", "phi", "up", "low"))
tol = float(sys.argv[2])
signs = np.array(list(itertools.product((-1.0, 1.0), repeat=6)))
ups = np.vstack([up, up + tol * signs[:, :3]])[:, None, :]  # (65, 1, 3), row 0 nominal
lows = np.vstack([low, low + tol * signs[:, 3:]])[:, None, :]
cq, sq = np.cos(q)[None], np.sin(q)[None]  # hoisted: once per pose, not per corner
cphi, sphi = np.cos(phi), np.sin(phi)
reach = (base - plat) + ups * cq  # (65, n, 3): the three sphere centres
c = np.stack([reach * cphi, reach * sphi, -ups * sq], axis=-1)  # (65, n, 3 legs, xyz)
a, b, cc = c[..., 0, :], c[..., 1, :], c[..., 2, :]
ex = b - a
d = np.linalg.norm(ex, axis=-1, keepdims=True)
ex = ex / d
v = cc - a
i = np.sum(ex * v, axis=-1, keepdims=True)
ey = v - i * ex
j = np.linalg.norm(ey, axis=-1, keepdims=True)
ey = ey / j
ez = np.cross(ex, ey)
r0, r1, r2 = lows[..., 0:1], lows[..., 1:2], lows[..., 2:3]
x = (r0**2 - r1**2 + d * d) / (2 * d)
y = (r0**2 - r2**2 + i * i + j * j - 2 * i * x) / (2 * j)
z = np.sqrt(np.maximum(r0**2 - x * x - y * y, 0.0)) * np.where(ez[..., 2:3] > 0, -1.0, 1.0)
p = a + x * ex + y * ey + z * ez
worst = np.linalg.norm(p[1:] - p[0], axis=-1).max(axis=0)
print(f"{worst.max():.9e} {time.perf_counter() - t0:.3f}")
"""


def deltatol_command() -> list[str]:
    """This interpreter's ``deltatol`` (``-P``: the installed package, not the current folder)."""
    return [sys.executable, "-P", "-m", "deltatol"]


def jobs(grid: int, samples: int) -> dict[str, list[str]]:
    """The two jobs of the issue: a Delta's six arm lengths on a grid, and a serial arm's two lengths."""
    delta = ["delta_revolute", "--tol", "upper_arm_?=30um", "--tol", "lower_arm_?=30um", "--grid", str(grid)]
    serial = ["abb_irb2600", "--tol", "d1=50um", "--tol", "a2=50um", "--workspace-samples", str(samples)]
    return {f"delta {grid}^3": delta, f"irb2600 {samples}": serial}


def run_job(args: list[str], cache: Path, out: Path, source: str | None = None) -> dict[str, object]:
    """One fresh ``deltatol analyze`` process: its wall time [s], stages [s] and compile time [s].

    ``source``: a folder holding another checkout's ``deltatol`` package, run instead of the
    installed one (``PYTHONPATH``), e.g. a worktree of the commit before a change.
    """
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache)}
    if source is not None:
        env["PYTHONPATH"] = source
    start, before = time.perf_counter(), resource.getrusage(resource.RUSAGE_CHILDREN)
    done = subprocess.run(
        [*deltatol_command(), "analyze", *args, "--out", str(out)], env=env, capture_output=True, text=True
    )
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime  # less noisy than wall under load
    if done.returncode:
        raise SystemExit(f"deltatol analyze {' '.join(args)} failed:\n{done.stderr[-3000:]}")
    stages = json.loads((out / "summary.json").read_text())["timings_s"]
    found = re.search(r"compiled (\d+) numba kernels in (\d+) s", done.stderr)
    return {"wall": wall, "cpu": cpu, "stages": stages, "compile": float(found.group(2)) if found else 0.0}


def write_delta_poses(grid: int, path: Path) -> None:
    """The Delta job's poses and equal-rod geometry, for the baseline process."""
    import deltatol
    from deltatol.tolerance import workspace

    robot = deltatol.load("delta_revolute")
    q = workspace.joint_grid(robot, counts=grid).q
    geom = robot.closed_form()
    np.savez(
        path,
        q=q,
        base=geom.base_radius,
        plat=geom.platform_radius,
        phi=geom.leg_angle,
        up=geom.upper_arm,
        low=geom.lower_arm,
    )


def run_baseline(poses: Path) -> tuple[float, float, float]:
    """The baseline in a fresh process: (wall [s], compute [s], worst [m])."""
    start = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-P", "-c", BASELINE, str(poses), str(TOL)], capture_output=True, text=True, check=True
    )
    wall = time.perf_counter() - start
    worst, compute = (float(v) for v in done.stdout.split())
    return wall, compute, worst


def _stages(row: dict[str, object]) -> str:
    stages = row["stages"]
    assert isinstance(stages, dict)
    text = ", ".join(f"{k} {v:.2f}" for k, v in stages.items())
    return f"{text}; compiling {row['compile']:.0f} s" if row["compile"] else text


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--grid", type=int, default=11, help="Delta grid points per joint (default 11; 31 is the issue's)"
    )
    parser.add_argument("--samples", type=int, default=300, help="serial arm's workspace samples (default 300)")
    parser.add_argument("--warm", type=int, default=2, help="warm runs of each job (default 2)")
    parser.add_argument("--no-cold", action="store_true", help="skip the cold runs (a warm cache is built first)")
    parser.add_argument("--compare", metavar="FOLDER", help="another checkout to run alternately (its root folder)")
    parser.add_argument("--jobs", default="delta,irb2600", help="which jobs, by name prefix (default: both)")
    args = parser.parse_args()
    sources: dict[str, str | None] = {"this": None}
    if args.compare:
        sources["other"] = str(Path(args.compare).resolve())
    with tempfile.TemporaryDirectory(prefix="bench_first_run_") as tmp:
        root = Path(tmp)
        poses = root / "poses.npz"
        write_delta_poses(args.grid, poses)
        run_baseline(poses)  # the file cache, numpy's .pyc
        print(
            f"{'job':<16} {'code':<5} {'run':<5} {'wall s':>7} {'cpu s':>6} {'baseline s':>10} {'ratio':>6}  stages [s]"
        )
        wanted = [w.strip() for w in args.jobs.split(",")]
        for name, job in jobs(args.grid, args.samples).items():
            if not any(name.startswith(w) for w in wanted):
                continue
            caches = {code: root / f"cache_{code}_{name.split()[0]}" for code in sources}
            runs = ["warm"] * args.warm
            for code, cache in caches.items():
                cache.mkdir()
                if args.no_cold:
                    run_job(job, cache, root / "out_prime", sources[code])
            if not args.no_cold:
                runs.insert(0, "cold")
            walls: dict[str, list[float]] = {code: [] for code in sources}
            for k, kind in enumerate(runs):
                for code, source in sources.items():  # A, B, A, B: the same load on each
                    base_wall, base_compute, worst = run_baseline(poses)
                    row = run_job(job, caches[code], root / f"out_{k}_{code}", source)
                    wall = float(row["wall"])  # type: ignore[arg-type]
                    if kind == "warm":
                        walls[code].append(wall)
                    print(
                        f"{name:<16} {code:<5} {kind:<5} {wall:7.2f} {row['cpu']:6.1f} {base_wall:10.2f} "
                        f"{wall / base_wall:6.1f}  "
                        f"{_stages(row)}",
                        flush=True,
                    )
            for code, values in walls.items():
                if values:
                    print(f"{name:<16} {code:<5} warm median {statistics.median(values):.2f} s")
        print(
            f"baseline: numpy brute force, 64 corners of 6 arm lengths over the Delta's poses, "
            f"worst {worst * 1e6:.2f} um"
        )
        print(f"(compute alone {base_compute:.2f} s of its {base_wall:.2f} s process)")


if __name__ == "__main__":
    main()
