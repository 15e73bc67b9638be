"""Wall time of ``deltatol --help`` against the interpreter's own start-up (run by hand).

Runs ``deltatol --help`` and ``python -c pass`` (the baseline: what no command line can go
below) alternately in subprocesses, so a load on the machine falls on both alike, and prints
each one's median; then the cumulative ``-X importtime`` of ``deltatol.cli``, which is less
noisy than wall time on a loaded machine.

    python benchmarks/bench_startup.py [--runs 10]
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path


def deltatol_command() -> list[str]:
    """The ``deltatol`` console script of this interpreter's environment (else ``python -m deltatol.cli``)."""
    script = Path(sys.executable).parent / "deltatol"
    if script.is_file():
        return [str(script)]
    found = shutil.which("deltatol")
    return [found] if found else [sys.executable, "-m", "deltatol.cli"]


def wall(command: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def importtime_us(module: str) -> int:
    """Cumulative import time [us] of ``module`` in a fresh interpreter."""
    result = subprocess.run(
        [sys.executable, "-X", "importtime", "-c", f"import {module}"], capture_output=True, text=True, check=True
    )
    for line in result.stderr.splitlines():
        fields = line.removeprefix("import time:").split("|")
        if len(fields) == 3 and fields[2].strip() == module:
            return int(fields[1])
    raise RuntimeError(f"no import time line for {module}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10, help="runs of each command (default: 10)")
    args = parser.parse_args()
    help_cmd = [*deltatol_command(), "--help"]
    baseline_cmd = [sys.executable, "-c", "pass"]
    wall(help_cmd)  # warm the file cache and write the .pyc files
    helps, baselines = [], []
    for _ in range(args.runs):
        baselines.append(wall(baseline_cmd))
        helps.append(wall(help_cmd))
    median_help, median_base = statistics.median(helps), statistics.median(baselines)
    print(f"{' '.join(help_cmd)}: median {median_help * 1e3:.0f} ms over {args.runs} runs")
    print(f"python -c pass (baseline): median {median_base * 1e3:.0f} ms")
    print(f"deltatol --help beyond the interpreter's start-up: {(median_help - median_base) * 1e3:.0f} ms")
    times = sorted(importtime_us("deltatol.cli") for _ in range(5))
    print(f"-X importtime cumulative of deltatol.cli: median {times[2] / 1e3:.1f} ms (of 5)")


if __name__ == "__main__":
    main()
