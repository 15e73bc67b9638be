"""The exact-path Monte Carlo on a local Dask cluster of 1 and 2 workers (run by hand:
python benchmarks/bench_distributed.py [POSES] [SAMPLES]).

An ABB IRB 2600 with five toleranced parameters (lengths and a twist), every (pose, sample)
solved exactly on the compiled serial kernels. Each cluster is started, warmed up (every
worker rebuilds the model once) and then timed on the whole Monte Carlo; the in-process
time is the baseline, and every distributed result is checked equal bit for bit to it.
The ratio 1 worker / 2 workers is the speed-up on two cores; the same chunks in 1 and 2
plain single-threaded processes (no Dask) give this machine's own ceiling, measured in the
same run (the machine may be shared: other processes take cores too). The in-process time
is not one core's: the serial kernels already run on a thread per core.
"""

from __future__ import annotations

import contextlib
import functools
import multiprocessing
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import fields

import numpy as np

import deltatol
from deltatol.analysis import distributed, statistics
from deltatol.analysis.chunks import pose_step
from deltatol.analysis.engine import error_model
from deltatol.analysis.statistics import Probability, probability
from deltatol.tolerance.spec import Tolerance, ToleranceSpec
from deltatol.tolerance.variants import monte_carlo

SPEC = ToleranceSpec(
    (
        Tolerance("a2", -50e-6, 50e-6),
        Tolerance("d4", -40e-6, 40e-6),
        Tolerance("twist_2", -1e-4, 1e-4),
        Tolerance("d1", -30e-6, 30e-6),
        Tolerance("a3", -20e-6, 20e-6),
    )
)
REQUIREMENT = 0.1e-3  # [m]


def _equal(a: Probability, b: Probability) -> bool:
    return all(np.array_equal(getattr(a, f.name), getattr(b, f.name)) for f in fields(a))


def main(poses: int = 4000, samples: int = 2000, repeats: int = 3) -> None:
    from distributed import get_task_stream

    robot = deltatol.load("abb_irb2600")
    q = np.random.default_rng(0).uniform(robot.lower, robot.upper, size=(poses, 6))
    model = error_model(robot, SPEC.names, (SPEC.centre, SPEC.half_width))[0]
    probability(model, q[:10], SPEC, REQUIREMENT, 10)  # compiled kernels loaded
    t0 = time.perf_counter()
    reference = probability(model, q, SPEC, REQUIREMENT, samples, seed=1)
    alone = time.perf_counter() - t0
    print(f"{poses} poses x {samples} samples = {poses * samples:.2e} exact solves; load {os.getloadavg()[0]:.1f}")
    print(f"  in process: {alone:.2f} s ({alone / (poses * samples) * 1e9:.0f} ns per solve)")
    times: dict[int, list[float]] = {1: [], 2: [], -1: [], -2: []}
    with contextlib.ExitStack() as stack:
        clusters = {}
        for workers in (1, 2):
            t0 = time.perf_counter()
            chunks = stack.enter_context(distributed.cluster(robot, SPEC, 0, workers=workers))
            assert chunks is not None
            probability(model, q[: 2 * workers], SPEC, REQUIREMENT, 10, map_chunks=chunks)  # each worker's model
            clusters[workers] = chunks
            print(f"  cluster of {workers}: started and warm in {time.perf_counter() - t0:.1f} s")
        for _ in range(repeats):  # alternated: both see the same load on a shared machine
            for workers, chunks in clusters.items():
                with get_task_stream(chunks.client) as stream:
                    t0 = time.perf_counter()
                    found = probability(model, q, SPEC, REQUIREMENT, samples, seed=1, map_chunks=chunks)
                    wall = time.perf_counter() - t0
                busy = sum(
                    s["stop"] - s["start"] for t in stream.data for s in t["startstops"] if s["action"] == "compute"
                )
                times[workers].append(wall)
                same = "equal bit for bit" if _equal(found, reference) else "DIFFERENT"
                print(
                    f"  {workers} worker(s): {wall:.2f} s, tasks busy {busy / wall:.2f} workers on average "
                    f"(load {os.getloadavg()[0]:.1f}); {same}"
                )
            plain = _plain_processes(robot, q, samples)
            times[-1].append(plain[1])
            times[-2].append(plain[2])
            print(f"  the same chunks in 1 / 2 plain processes (no Dask): {plain[1]:.2f} / {plain[2]:.2f} s")
    best = {w: min(t) for w, t in times.items()}
    print(
        f"  speed-up 2 workers / 1 worker: {best[1] / best[2]:.2f}x (best of {repeats}), "
        f"{np.median(times[1]) / np.median(times[2]):.2f}x (medians); 2 workers / in process: {alone / best[2]:.2f}x"
    )
    print(
        f"  this machine's own ceiling, 2 / 1 plain processes: {best[-1] / best[-2]:.2f}x (best of {repeats}), "
        f"{np.median(times[-1]) / np.median(times[-2]):.2f}x (medians)"
    )


def _warm(recipe: distributed.ModelRecipe) -> None:
    distributed._worker_model(recipe)


def _plain_processes(robot: deltatol.Robot, q: np.ndarray, samples: int) -> dict[int, float]:
    """Seconds of the Monte Carlo's chunks in 1 and 2 plain processes (each builds its model
    first, untimed): what two cores give without Dask."""
    recipe = distributed.ModelRecipe.of(robot, SPEC)
    deviations = monte_carlo(SPEC, samples, 1)
    fn = functools.partial(statistics._plain_chunk, deviations=deviations, requirement=REQUIREMENT)
    seconds = {}
    for workers in (1, 2):
        step = pose_step(len(q), 2_000_000 // samples, distributed.CHUNKS_PER_WORKER * workers)
        chunks = [q[s : s + step] for s in range(0, len(q), step)]
        context = multiprocessing.get_context("spawn")
        one_thread = {v: "1" for v in ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS")}
        saved = {v: os.environ.get(v) for v in one_thread}
        os.environ.update(one_thread)  # the children start with it (as Dask's workers do)
        try:
            pool = ProcessPoolExecutor(workers, mp_context=context, initializer=_warm, initargs=(recipe,))
            list(pool.map(_warm, [recipe] * workers))
        finally:
            for v, value in saved.items():
                if value is None:
                    os.environ.pop(v)
                else:
                    os.environ[v] = value
        with pool:
            t0 = time.perf_counter()
            list(pool.map(distributed._run_chunk, [recipe] * len(chunks), [fn] * len(chunks), chunks))
            seconds[workers] = time.perf_counter() - t0
    return seconds


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:4]))
