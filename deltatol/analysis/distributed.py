"""The analysis's chunks of poses on Dask (``dask.distributed``): all cores, or a cluster.

``cluster(...)`` is a context manager that yields what runs the chunks: ``None`` (this
process) for small jobs, else a :class:`DaskChunks` on a ``LocalCluster`` with one
single-threaded worker process per core (started and stopped here), or on an existing
cluster (``scheduler="tcp://HOST:PORT"`` or the ``DELTATOL_SCHEDULER`` variable).

Workers get a :class:`ModelRecipe` (the description's path or bundled name, overrides, tool,
locked joints, package paths, toleranced parameters and box): pure, picklable inputs from
which each worker process rebuilds the error model once and keeps it (``_MODELS``), never a
pickled Pinocchio model. A chunk's result depends only on the recipe and the chunk's arrays
(the Monte Carlo deviations are the common-random-number set drawn once from the seed), so
the result is the same bit for bit whatever the number of workers, and a chunk lost with a
worker is recomputed by the scheduler. Ctrl-C cancels the futures and closes the local
cluster (no worker process is left).

The size rule (``distribute``), one for every job, a pure function of estimates: a job goes
to a local cluster only when its time in this process is over ``MARGIN`` times what it would take
with a cluster: the cluster's start (``CLUSTER_START_SECONDS``: scheduler, workers, their imports
and each one's error model), the work that stays in this process whoever runs the chunks, and the
chunks' work at the cluster's speed-up over this process (``speedup``: the in-process kernels
already run a thread per core, so workers gain little; measured on 2 cores). A job's work is a
:class:`Work` (the chunks' part and the part that stays); a bare number of seconds is all
chunks. An analysis (``analysis_work``): the worst cases' chunks, and a serial arm's Monte Carlo
(a Delta decides its Monte Carlo in this process by its remainder bound: that stays, and never
starts a cluster); URDF variants at ``EXPANSION_SECONDS`` per xacro expansion
(``variants_seconds``), an allocation's certificates as ``CERTIFICATES`` analyses
(``allocation_seconds``), a design sweep's sensitivity maps per plane point and Sobol sample
(``design_seconds``). ``--workers N`` and ``--in-process`` force the choice, and a scheduler
address always uses its cluster.
"""

from __future__ import annotations

import contextlib
import hashlib
import logging
import os
import shutil
import tempfile
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from deltatol._addresses import check_scheduler
from deltatol._environment import dask_start_error
from deltatol._signals import deferred
from deltatol.analysis.chunks import ChunkFunction
from deltatol.analysis.error_model import ErrorModel
from deltatol.arrays import check_count
from deltatol.description.bundled import bundled_robots, robots_dir
from deltatol.errors import InvalidParameterError, ModelError
from deltatol.kinematics.robot import Robot
from deltatol.limits import check_workers, max_workers
from deltatol.tolerance.spec import ToleranceSpec

if TYPE_CHECKING:
    from deltatol.description.models import Description

#: the environment variable naming a scheduler (``tcp://HOST:PORT``) to send the work to
SCHEDULER_VARIABLE = "DELTATOL_SCHEDULER"
#: [s] a local cluster's start on this 2-core machine: the scheduler and a worker per core up,
#: each worker's imports and error model (benchmarks/bench_distributed.py: 6-7 s, loaded)
CLUSTER_START_SECONDS = 6.6
#: the cluster's speed-up over this process, per core beyond the first (2 workers gave
#: 1.15-1.31x one worker, and one worker is about this process: its kernels use a thread per core)
GAIN_PER_CORE = 0.2
#: a cluster starts only when this process would take this many times longer than the cluster
MARGIN = 1.25
#: rough cost of one xacro expansion (a URDF variant of a xacro description) [s]
EXPANSION_SECONDS = 0.1
#: rough cost of one plane point of a sensitivity map, and of each Saltelli base sample of its
#: Sobol weights [s] (a design sweep's maps)
MAP_POINT_SECONDS = 2e-5
SOBOL_SAMPLE_SECONDS = 8e-7
#: certificates an allocation solves, roughly (the final one and those of its shrinking rounds)
CERTIFICATES = 4
#: chunks per worker: small enough to balance the load and lose little with a worker
CHUNKS_PER_WORKER = 4
#: seconds to wait for a scheduler to answer
CONNECT_TIMEOUT = 10.0
#: seconds a local cluster's worker may take to start and to reach its scheduler
START_TIMEOUT = 60.0


@dataclass(frozen=True)
class ModelRecipe:
    """What a worker needs to rebuild an error model: pure, picklable, hashable inputs.

    Attributes:
        source: a bundled robot's name, or the description file's absolute path.
        digest: SHA-256 of the description file's text (a worker whose file differs refuses it).
        package_paths: folders searched for ROS packages.
        overrides: (parameter, value [m or rad]) pairs of the robot.
        tool: the tool frame's name.
        lock: (joint, value [rad or m, or a string with a unit]) pairs of held joints.
        names: the toleranced parameters.
        centre, half_width: the tolerance box [m or rad] (a hint some models take).
        xacro_args: (name, text) xacro arguments of the description; base: the link it is cut at.
    """

    source: str
    digest: str
    package_paths: tuple[str, ...]
    overrides: tuple[tuple[str, float], ...]
    tool: str
    lock: tuple[tuple[str, float | str], ...]
    names: tuple[str, ...]
    centre: tuple[float, ...]
    half_width: tuple[float, ...]
    xacro_args: tuple[tuple[str, str], ...] = ()
    base: str | None = None

    @classmethod
    def of(cls, robot: Robot, spec: ToleranceSpec | None) -> ModelRecipe:
        """The recipe of ``robot``'s error model for the parameters of ``spec`` (None: of the
        robot alone, for tasks that take the robot, such as design sweeps)."""
        path = Path(robot.description.path).resolve()
        bundled = {(robots_dir() / n / f"{n}.urdf.xacro").resolve(): n for n in bundled_robots()}
        return cls(
            source=bundled.get(path, str(path)),
            digest=_digest(path),
            package_paths=tuple(str(p) for p in robot.description.package_paths),
            overrides=tuple(sorted((k, float(v)) for k, v in robot.overrides.items())),
            tool=robot.tool_name,
            lock=tuple(sorted(robot.lock.items())),
            names=() if spec is None else tuple(spec.names),
            centre=() if spec is None else tuple(float(v) for v in spec.centre),
            half_width=() if spec is None else tuple(float(v) for v in spec.half_width),
            xacro_args=robot.description.xacro_args,
            base=robot.description.base,
        )

    def description(self) -> Description:
        """The description, read again (here: a worker's); refused if the file differs."""
        from deltatol.description.models import describe, resolve

        path = resolve(self.source)
        if _digest(path) != self.digest:
            raise ModelError(
                f"{path}: this worker's description file differs from the one the analysis was started "
                "with; give every worker the same file (or a bundled robot)"
            )
        return describe(path, self.package_paths, xacro_args=dict(self.xacro_args), base=self.base)

    def robot(self) -> Robot:
        """The robot, rebuilt from its description (here: a worker's)."""
        return Robot(self.description(), dict(self.overrides), self.tool, dict(self.lock))

    def model(self) -> ErrorModel:
        """The error model ``analyze`` chooses for this robot and these parameters."""
        from deltatol.analysis.engine import error_model

        box = (np.array(self.centre), np.array(self.half_width))
        return error_model(self.robot(), list(self.names), box)[0]


def _digest(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


T = TypeVar("T")
#: how many of each kind of thing a worker process keeps (its last few)
_KEPT = 4
#: each worker process's error models (by recipe), descriptions (by source, digest and package
#: paths) and robots (by description, overrides, tool and held joints)
_MODELS: dict[ModelRecipe, ErrorModel] = {}
_DESCRIPTIONS: dict[tuple[object, ...], Description] = {}
_ROBOTS: dict[tuple[object, ...], Robot] = {}


def _kept(cache: dict[Any, T], key: object, build: Callable[[], T]) -> T:
    """``cache[key]``, built on first use; the oldest entry is dropped past ``_KEPT``."""
    if key not in cache:
        while len(cache) >= _KEPT:
            cache.pop(next(iter(cache)))
        cache[key] = build()
    return cache[key]


def _worker_model(recipe: ModelRecipe) -> ErrorModel:
    """This process's error model of ``recipe``."""
    return _kept(_MODELS, recipe, recipe.model)


def _worker_description(recipe: ModelRecipe) -> Description:
    """This process's description of ``recipe``."""
    return _kept(_DESCRIPTIONS, (recipe.source, recipe.digest, recipe.package_paths), recipe.description)


def _worker_robot(recipe: ModelRecipe) -> Robot:
    """This process's robot of ``recipe``."""
    key = (recipe.source, recipe.digest, recipe.package_paths, recipe.overrides, recipe.tool, recipe.lock)
    return _kept(_ROBOTS, key, recipe.robot)


def _run_on_robot(recipe: ModelRecipe, fn: Callable[[Robot, Any], Any], chunk: Any) -> Any:
    """A worker's task: ``fn`` on one chunk, on the recipe's robot (one thread, as ``_run_chunk``)."""
    import numba

    numba.set_num_threads(1)
    return fn(_worker_robot(recipe), chunk)


def _urdf_chunk(description: Description, overrides: list[dict[str, float]]) -> list[str]:
    """The URDF texts of ``description`` with each of ``overrides`` [m or rad]."""
    return [description.urdf(o) for o in overrides]


def _run_on_description(recipe: ModelRecipe, fn: Callable[[Description, Any], Any], chunk: Any) -> Any:
    """A worker's task: ``fn`` on one chunk, on the recipe's description."""
    return fn(_worker_description(recipe), chunk)


def urdf_texts(
    description: Description, overrides: Sequence[dict[str, float]], chunks: DaskChunks | None = None
) -> Iterator[tuple[int, str]]:
    """``(index, URDF text)`` of each of ``overrides`` (full parameter overrides [m or rad]), in
    this process (in order) or on ``chunks``' cluster (as chunks finish)."""
    if chunks is None:
        for i, o in enumerate(overrides):
            yield i, description.urdf(o)
        return
    step = max(1, -(-len(overrides) // chunks.parts))
    starts = range(0, len(overrides), step)
    batches = [list(overrides[s : s + step]) for s in starts]
    for b, texts in chunks.on_description(_urdf_chunk, batches):
        for k, text in enumerate(texts):
            yield starts[b] + k, text


def _run_chunk(recipe: ModelRecipe, fn: ChunkFunction, chunk: Any) -> Any:
    """A worker's task: ``fn`` on one chunk, on the recipe's error model, on one thread (a
    worker is one core; the compiled kernels would otherwise start a thread per core of the
    machine; each pose is computed alone, so the bits do not depend on it)."""
    import numba

    numba.set_num_threads(1)
    return fn(_worker_model(recipe), chunk)


class DaskChunks:
    """Runs chunk functions as Dask futures on ``client``'s cluster, on the model of ``recipe``."""

    def __init__(self, client: Any, recipe: ModelRecipe) -> None:
        self.client = client
        self.recipe = recipe
        workers = max(1, len(client.nthreads()))
        self.parts = CHUNKS_PER_WORKER * workers

    def __call__(self, fn: ChunkFunction, chunks: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        """``fn(model, chunk)`` for every chunk, on the workers' error models (``_map``)."""
        return self._map(_run_chunk, fn, chunks)

    def on_description(self, fn: Callable[[Description, Any], Any], chunks: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        """``fn(description, chunk)`` for every chunk, on the workers' descriptions (``_map``)."""
        return self._map(_run_on_description, fn, chunks)

    def on_robot(self, fn: Callable[[Robot, Any], Any], chunks: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        """``fn(robot, chunk)`` for every chunk, on the workers' robots (``_map``)."""
        return self._map(_run_on_robot, fn, chunks)

    def _map(
        self, task: Callable[..., Any], fn: Callable[..., Any], chunks: Sequence[Any]
    ) -> Iterator[tuple[int, Any]]:
        """Submit every chunk, then yield ``(index, result)`` as they complete; on any exit
        before the end (an error, Ctrl-C), the remaining futures are cancelled."""
        from distributed import as_completed

        n = len(chunks)
        futures = self.client.map(task, [self.recipe] * n, [fn] * n, list(chunks), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        done = False
        try:
            for future in as_completed(futures):
                yield index[future.key], future.result()
            done = True
        finally:
            if not done:
                self.client.cancel(futures, force=True)


@dataclass(frozen=True)
class Work:
    """A job's rough time in this process [s]: ``chunks`` the part its chunks carry (a cluster can
    take it), ``stays`` the part that runs in this process whoever runs the chunks."""

    chunks: float
    stays: float = 0.0

    @property
    def seconds(self) -> float:
        """[s] the whole job in this process."""
        return self.chunks + self.stays


def speedup(cores: int) -> float:
    """A local cluster's speed over this process on ``cores`` cores (``GAIN_PER_CORE``)."""
    return 1.0 + GAIN_PER_CORE * max(0, cores - 1)


def cluster_seconds(work: Work, cores: int) -> float:
    """[s] the job with a local cluster: its start, the work that stays, the chunks sped up."""
    return CLUSTER_START_SECONDS + work.stays + work.chunks / speedup(cores)


def distribute(
    work: Work | float, workers: int | None, in_process: bool, scheduler: str | None, cores: int | None = None
) -> bool:
    """Whether a job runs on a cluster (the module's size rule): forced by ``in_process``,
    ``workers`` or ``scheduler``; else only when this process would take ``MARGIN`` times the
    cluster's time (``cluster_seconds`` on ``cores``, default this machine's). A bare number is
    seconds of chunks."""
    if in_process:
        return False
    if scheduler or workers:
        return True
    work = work if isinstance(work, Work) else Work(float(work))
    cores = (os.cpu_count() or 1) if cores is None else cores
    if cores < 2 or work.chunks <= 0.0:
        return False  # nothing a cluster would take
    return work.seconds > MARGIN * cluster_seconds(work, cores)


def analysis_work(poses: int, samples: int, parameters: int, closed_loop: bool) -> Work:
    """Rough time of an analysis in this process, split (``engine``'s rates): the first order
    stays, the worst cases (point, and a serial arm's rotation) are chunks; the Monte Carlo is
    chunks on a serial arm, and stays on a Delta (decided in this process by its remainder bound)."""
    from deltatol.analysis import engine

    first = poses * (engine.POSE_SECONDS + parameters * engine.FIRST_ORDER_SECONDS)
    worst = (1 if closed_loop else 2) * poses * parameters * engine.WORST_CASE_SECONDS
    carlo = poses * samples * engine.SAMPLE_SECONDS[closed_loop]
    return Work(chunks=worst + (0.0 if closed_loop else carlo), stays=first + (carlo if closed_loop else 0.0))


def analysis_seconds(poses: int, samples: int, parameters: int, closed_loop: bool = False) -> float:
    """Rough time [s] of an analysis in this process (``analysis_work``'s sum)."""
    return analysis_work(poses, samples, parameters, closed_loop).seconds


#: rough cost of one exact solve (pose, variant) on the serial kernels [s] (an allocation's)
SOLVE_SECONDS = 1e-6


def allocation_seconds(poses: int, samples: int, parameters: int) -> float:
    """Rough time [s] of an allocation's certificates in this process: ``CERTIFICATES`` times
    the exact solves of the tool point's worst cases (and Monte Carlo) at every pose (each
    certificate solves only the poses its bound cannot clear: an upper estimate)."""
    return CERTIFICATES * poses * (samples + min(2**parameters, 16)) * SOLVE_SECONDS


def design_seconds(maps: int, points: int, base_samples: int) -> float:
    """Rough time [s] in this process of ``maps`` sensitivity maps of ``points`` plane points each,
    with Sobol weights of ``base_samples`` Saltelli base samples (0: unweighted maps)."""
    return maps * points * (MAP_POINT_SECONDS + base_samples * SOBOL_SAMPLE_SECONDS)


def variants_seconds(robot: Robot, count: int) -> float:
    """Rough time [s] of writing ``count`` URDF variants in this process (a plain URDF's joint
    origins are edited in its text: no expansion)."""
    return 0.0 if robot.description.origins else count * EXPANSION_SECONDS


@contextlib.contextmanager
def _spawned_ignore_interrupt() -> Iterator[None]:
    """Processes that ``multiprocessing`` spawns meanwhile (a local cluster's workers) start with
    SIGINT ignored, from their first instruction: a terminal's Ctrl-C goes to the whole process
    group, and a worker still importing would print a traceback; this process closes them.

    The spawn executable is, meanwhile, a shell wrapper (``trap '' INT``, then ``exec`` Python:
    an ignored signal stays ignored through ``exec`` and Python keeps it so) in a private
    temporary folder. POSIX only; elsewhere nothing changes.
    """
    if os.name != "posix" or not os.path.exists("/bin/sh"):
        yield
        return
    import multiprocessing.spawn
    import shlex
    import shutil
    import tempfile

    previous = multiprocessing.spawn.get_executable()
    folder = tempfile.mkdtemp(prefix="deltatol-spawn-")
    try:
        wrapper = Path(folder) / "python"
        wrapper.write_text(f"#!/bin/sh\ntrap '' INT\nexec {shlex.quote(os.fsdecode(previous))} \"$@\"\n")
        wrapper.chmod(0o700)
        multiprocessing.spawn.set_executable(str(wrapper))
        yield
    finally:
        multiprocessing.spawn.set_executable(previous)
        shutil.rmtree(folder, ignore_errors=True)


@contextlib.contextmanager
def cluster(
    robot: Robot,
    spec: ToleranceSpec | None,
    seconds: Work | float,
    workers: int | None = None,
    in_process: bool = False,
    scheduler: str | None = None,
) -> Iterator[DaskChunks | None]:
    """What runs the analysis's chunks: ``None`` (this process) or a :class:`DaskChunks`.

    Args:
        robot, spec: the analysis's robot and tolerances (the workers rebuild their model; no
            spec for tasks on the robot alone).
        seconds: the job's rough time in this process, for the size rule: a :class:`Work`
            (``analysis_work``) or seconds of chunks (``allocation_seconds``, ``variants_seconds``,
            ``design_seconds``).
        workers: worker processes of a local cluster (default: one per core).
        in_process: no cluster, whatever the size.
        scheduler: address of an existing cluster's scheduler (default: ``DELTATOL_SCHEDULER``).
    """
    if workers is not None:
        workers = check_count(workers, "--workers")
        check_workers(workers, "--workers")  # before any process starts
    if in_process and (workers or scheduler):
        raise InvalidParameterError("--in-process", True, "choose one of --in-process, --workers N, --scheduler")
    source = "--scheduler"
    if scheduler is not None:
        check_scheduler(scheduler, source)
    elif workers is None and not in_process:
        scheduler = os.environ.get(SCHEDULER_VARIABLE) or None
        source = f"{SCHEDULER_VARIABLE} (environment variable)"
        if scheduler is not None:
            check_scheduler(scheduler, source)  # where it is read, named as such
    if not distribute(seconds, workers, in_process, scheduler):
        yield None
        return
    import dask.config
    from distributed import Client, LocalCluster

    recipe = ModelRecipe.of(robot, spec)
    local = None
    client = None
    scratch: str | None = None
    settings = contextlib.ExitStack()
    try:
        if scheduler:
            try:
                client = Client(scheduler, timeout=CONNECT_TIMEOUT)
            except (OSError, TimeoutError, ValueError) as exc:
                raise InvalidParameterError(
                    source,
                    scheduler,
                    f"no Dask scheduler answers there ({exc}); start one with `dask scheduler`",
                ) from None
        else:
            # a signal cuts no start in the middle: it is delivered once the cluster is up, and the
            # finally below closes it
            with deferred(), _spawned_ignore_interrupt():
                # the cluster's own scratch folder (its workers' dask-scratch-space), removed when it
                # closes: nothing is left in TMPDIR, after Ctrl-C too
                scratch = tempfile.mkdtemp(prefix="deltatol-dask-")
                settings.enter_context(dask.config.set({"temporary-directory": scratch}))  # scheduler, nannies
                try:
                    local = LocalCluster(
                        local_directory=scratch,
                        n_workers=workers or min(os.cpu_count() or 1, max_workers()),
                        threads_per_worker=1,
                        processes=True,
                        host="127.0.0.1",
                        dashboard_address=None,  # no dashboard; its small HTTP server on any free port:
                        scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                        silence_logs=logging.CRITICAL,  # a closing worker's heartbeat errors are no news
                        # bounds a worker's start (else a worker that cannot start is waited for without
                        # end) and makes a worker whose scheduler has gone close itself
                        death_timeout=START_TIMEOUT,
                    )
                except Exception as exc:  # Dask's message names no setting: name the DASK_ variables
                    raise dask_start_error(exc) from None
                client = Client(local)
        yield DaskChunks(client, recipe)
    finally:
        # whole, even when a signal comes meanwhile: a close cut in the middle leaves workers
        # that Dask's own exit hook then fails to close, with a traceback
        with deferred():
            if client is not None:
                client.close()
            if local is not None:
                local.close()
            settings.close()
            if scratch is not None:
                shutil.rmtree(scratch, ignore_errors=True)
