"""Size limits: how much memory and disk space one command may take before it is refused.

The limits live here, with their reasons, so that every guard (workspace grids, Monte Carlo,
variant files, the studies) refuses with the same figures:

- **memory**: half of the memory available now (``MemAvailable`` of ``/proc/meminfo``, else
  ``os.sysconf``'s available pages, else 4 GiB), or ``MEMORY_LIMIT`` [bytes] when set. The
  machines deltatol runs on are shared and numpy needs headroom for temporaries; beyond half of
  what is free a run swaps or is killed part-way, after minutes of work, which is worse than a refusal up front.
- **disk**: half of the free space of the output folder's file system, so that a run never
  fills a disk (other processes, the atomic rename's temporary copy, the user's own files).
- **time**: ``TIME_LIMIT`` (10 min) for one call of the Python API that works row by row (a
  robot's FK or IK of many poses): planned from a rough cost per row, so that a call which would
  run silently for a quarter of an hour or more (10^6 Delta poses) is refused with its estimate
  instead of looking like a hang, while the papers' grids (31^3 Delta poses, about a minute of
  IK) and a few times more run. Raise it (``deltatol.limits.TIME_LIMIT``)
  to run such a call anyway.
- **files per folder**: ``MAX_FILES`` (2^16). The variant writer takes about 3 ms per URDF, so
  2^16 files are about 3 min and 1 GB for a Delta; 2^20 (a corner set of 20 parameters) were
  45 min and 16 GB. Exact worst cases over many parameters are ``deltatol analyze``'s job (its
  corner search proves them up to 62 parameters without writing a file per corner).

Estimates are upper bounds of the big arrays only (8 bytes per float), stated in the errors.
A job that is cut into chunks (an analysis's poses) is planned with :func:`plan_chunks`: the
arrays it holds whole plus one chunk's working arrays must fit; the chunk shrinks until they
do, and only a job whose held arrays alone (with one unit of work) exceed the limit is refused.
"""

from __future__ import annotations

import os
import shutil
from dataclasses import dataclass
from pathlib import Path

from deltatol.errors import TooLargeError

#: fraction of the available memory one command may plan to use
MEMORY_FRACTION = 0.5
#: fraction of the output file system's free space one command may plan to write
DISK_FRACTION = 0.5
#: files one command may write into one folder
MAX_FILES = 2**16
#: [bytes] the memory limit itself, when set (a test's small limit, a batch system's quota);
#: None: ``MEMORY_FRACTION`` of the memory available now
MEMORY_LIMIT: int | None = None
#: [bytes] assumed available when the system does not say
FALLBACK_MEMORY = 4 * 2**30
#: [bytes] one float64
FLOAT = 8
#: [s] the longest one call may plan to take in this process
TIME_LIMIT = 600.0
#: [bytes] one worker process of a local Dask cluster: the interpreter with numpy, Pinocchio,
#: numba and distributed imported, and one error model (its chunk's arrays come on top)
WORKER_BYTES = 400 * 2**20
#: local worker processes per core at most (single-threaded workers: more only wait for a core)
WORKERS_PER_CORE = 4


def available_memory() -> int:
    """Memory available to new allocations now [bytes] (``/proc/meminfo``, else ``os.sysconf``)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as handle:
            for line in handle:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, OSError, ValueError):
        return FALLBACK_MEMORY


def memory_limit() -> int:
    """[bytes] the most memory one command may plan to use: ``MEMORY_FRACTION`` of what is available
    (``MEMORY_LIMIT`` instead when set)."""
    if MEMORY_LIMIT is not None:
        return int(MEMORY_LIMIT)
    return int(MEMORY_FRACTION * available_memory())


def _limit_text(limit: int) -> str:
    """Where the memory limit comes from, for messages."""
    if MEMORY_LIMIT is not None:
        return f"{amount(limit)} (deltatol.limits.MEMORY_LIMIT)"
    return f"{amount(limit)} ({MEMORY_FRACTION:.0%} of the memory available now)"


@dataclass(frozen=True)
class Estimate:
    """A job's size, estimated before it runs.

    Attributes:
        what: the job in words ("an analysis of 10,000 poses, 15 parameters").
        units: how many units of work (poses) the job has.
        held: [bytes] the arrays held whole for the whole job (results per unit, shared inputs).
        per_unit: [bytes] the working arrays of one unit of a chunk (upper estimate).
        chunk: the units per chunk the job would use unconstrained.
        seconds: [s] rough time in this process.
    """

    what: str
    units: int
    held: float
    per_unit: float
    chunk: int
    seconds: float

    @property
    def peak(self) -> float:
        """[bytes] the estimated peak: the held arrays and one unconstrained chunk's."""
        return self.held + self.per_unit * min(self.units, self.chunk)

    def text(self) -> str:
        """One line for people: the estimate of memory and time."""
        return (
            f"{self.what}: about {amount(self.peak)} of memory ({amount(self.held)} held, "
            f"{amount(self.per_unit)} per unit in chunks of {min(self.units, self.chunk):,}) "
            f"and roughly {self.seconds:.2g} s"
        )


def plan_chunks(estimate: Estimate, advice: str) -> int:
    """Units per chunk that keep ``estimate`` within :func:`memory_limit`: its own chunk when the
    peak fits, else fewer; refused (:class:`TooLargeError`, with the estimate and ``advice``)
    when the held arrays and a chunk of one unit do not fit."""
    limit = memory_limit()
    chunk = max(1, min(estimate.units, estimate.chunk))
    if estimate.peak <= limit:
        return chunk
    room = limit - estimate.held
    fitting = int(room // estimate.per_unit) if estimate.per_unit > 0 else chunk
    if fitting < 1:
        need = estimate.held + estimate.per_unit
        raise TooLargeError(
            f"{estimate.text()}; even in chunks of one it needs {amount(need)}, over the limit of "
            f"{_limit_text(limit)}; {advice}",
            need,
            limit,
            "bytes",
        )
    return min(chunk, fitting)


def disk_limit(folder: str | Path) -> int:
    """[bytes] the most one command may write under ``folder``: ``DISK_FRACTION`` of the free space
    of its file system (the nearest existing parent is asked)."""
    path = Path(folder).absolute()
    while not path.exists() and path != path.parent:
        path = path.parent
    try:
        return int(DISK_FRACTION * shutil.disk_usage(path).free)
    except OSError:
        return int(DISK_FRACTION * 2**40)  # cannot ask: the write itself will say


def amount(nbytes: float) -> str:
    """``2.4e+16 bytes (22 PB)``-style text for messages."""
    units = [("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)]
    for name, size in units:
        if nbytes >= size:
            return f"{nbytes:.3g} bytes ({nbytes / size:.3g} {name})"
    return f"{nbytes:.3g} bytes"


def check_memory(nbytes: float, what: str, advice: str) -> None:
    """Refuse (:class:`TooLargeError`) work whose arrays would take ``nbytes`` when that is over
    :func:`memory_limit`; ``what`` says what the work is, ``advice`` what to do instead."""
    limit = memory_limit()
    if nbytes > limit:
        raise TooLargeError(
            f"{what} needs about {amount(nbytes)} of memory; the limit is {_limit_text(limit)}; {advice}",
            nbytes,
            limit,
            "bytes",
        )


def check_time(seconds: float, what: str, advice: str) -> None:
    """Refuse (:class:`TooLargeError`) work planned to take ``seconds`` in this process when that is
    over :data:`TIME_LIMIT`; ``what`` says what the work is, ``advice`` what to do instead."""
    if seconds > TIME_LIMIT:
        raise TooLargeError(
            f"{what} would take about {seconds:.3g} s; the limit is {TIME_LIMIT:g} s "
            f"(deltatol.limits.TIME_LIMIT); {advice}",
            seconds,
            TIME_LIMIT,
            "s",
        )


def check_rows(rows: int, what: str, row_bytes: float, row_seconds: float = 0.0) -> None:
    """Refuse (:class:`TooLargeError`) a batch call on ``rows`` rows whose arrays would take
    ``row_bytes`` [bytes] per row over :func:`memory_limit`, or whose work ``row_seconds`` [s] per
    row over :data:`TIME_LIMIT`: the one size rule of every batched entry point."""
    advice = "give fewer rows (poses) per call, or raise deltatol.limits.TIME_LIMIT / free memory"
    check_memory(float(rows) * row_bytes, f"{what} of {rows:,} rows ({row_bytes:.3g} bytes per row)", advice)
    check_time(float(rows) * row_seconds, f"{what} of {rows:,} rows ({row_seconds:.3g} s per row)", advice)


def max_workers() -> int:
    """The most worker processes a local cluster may start: as many as fit in :func:`memory_limit`
    at :data:`WORKER_BYTES` each, and at most 4 per core (more only queue for the cores)."""
    cores = os.cpu_count() or 1
    return max(1, min(WORKERS_PER_CORE * cores, memory_limit() // WORKER_BYTES))


def check_workers(workers: int, what: str) -> None:
    """Refuse (:class:`TooLargeError`) ``workers`` worker processes past :func:`max_workers`, naming
    the machine's cores and memory."""
    limit = max_workers()
    if workers > limit:
        cores = os.cpu_count() or 1
        raise TooLargeError(
            f"{what} = {workers:,} worker processes do not fit this machine: {cores} cores and "
            f"{amount(available_memory())} of memory available, {amount(WORKER_BYTES)} per worker within "
            f"{MEMORY_FRACTION:.0%} of it and at most {WORKERS_PER_CORE} per core: at most {limit}",
            workers,
            limit,
            "workers",
        )


def check_output(files: int, nbytes: float, folder: str | Path, what: str, advice: str) -> None:
    """Refuse (:class:`TooLargeError`) writing ``files`` files of ``nbytes`` in all into ``folder``
    when over :data:`MAX_FILES` or :func:`disk_limit`."""
    if files > MAX_FILES:
        raise TooLargeError(
            f"{what} would write {files:,} files; the limit is {MAX_FILES:,} files per folder "
            f"(about 3 ms each: {MAX_FILES:,} take minutes); {advice}",
            files,
            MAX_FILES,
            "files",
        )
    limit = disk_limit(folder)
    if nbytes > limit:
        raise TooLargeError(
            f"{what} would write about {amount(nbytes)}; the limit is {amount(limit)} "
            f"({DISK_FRACTION:.0%} of the free space at {folder}); {advice}",
            nbytes,
            limit,
            "bytes",
        )


def check_deviations(rows: int, k: int, what: str) -> None:
    """Refuse a deviation table of ``rows`` x ``k`` floats (``deltatol.tolerance.variants``) that would not
    fit: three copies are counted (the columns, the stacked table, the caller's overrides)."""
    check_memory(
        3.0 * FLOAT * float(rows) * max(k, 1),
        f"{what} ({rows:,} rows x {k} parameters)",
        "use fewer samples (--n) or fewer toleranced parameters",
    )


#: (pose, sample) cases the Monte Carlo holds at once (``analysis.statistics.probability``'s chunk)
MONTE_CARLO_CHUNK = 2_000_000


def analysis_bytes(poses: int, k: int, samples: int, chunk: int = MONTE_CARLO_CHUNK) -> float:
    """[bytes] upper estimate of ``analysis.engine.analyze``'s big arrays: per pose the first-order
    error (6 x k), the worst corner, the contributions and moments (about 10 k + 40 floats); with
    Monte Carlo the shared deviations (3 copies of samples x k), and one chunk of (pose, sample)
    cases (``chunk``, at least one pose's samples) solved exactly, about k + 20 floats each."""
    total = FLOAT * float(poses) * (10 * k + 40)
    if samples:
        cases = min(float(poses) * samples, max(float(samples), chunk))
        total += FLOAT * float(samples) * (3 * k + 2) + FLOAT * cases * (k + 20)
    return total
