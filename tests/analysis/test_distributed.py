"""The analysis on Dask: a real scheduler and two workers as separate processes (``dask
scheduler``, ``dask worker``), the same bits as in-process, a worker killed mid-run, Ctrl-C,
and no process left behind."""

from __future__ import annotations

import os
import pickle
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import fields
from pathlib import Path

import numpy as np
import psutil
import pytest
from distributed import Client

import deltatol
from deltatol.analysis import distributed
from deltatol.analysis.engine import Analysis, analyze
from deltatol.cli import main
from deltatol.errors import InvalidParameterError, ModelError
from deltatol.tolerance.spec import Tolerance, ToleranceSpec

DASK = str(Path(sys.executable).with_name("dask"))
#: two links' lengths and a twist, and two joint-origin-free parameters: 2^5 = 32 corners
SPEC = ToleranceSpec(
    (
        Tolerance("a2", -50e-6, 50e-6),
        Tolerance("d4", -40e-6, 40e-6),
        Tolerance("twist_2", -1e-4, 1e-4),
        Tolerance("d1", -30e-6, 30e-6),
        Tolerance("a3", -20e-6, 20e-6),
    )
)
TOL_FLAGS = ["--tol", "a2=50um", "--tol", "d4=40um", "--tol", "twist_2=0.0001rad", "--tol", "d1=30um"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _die_with_parent() -> None:
    """In the child before exec: Linux sends it SIGKILL when the test process ends, even killed
    (CI's time limit, Ctrl-C), so that no scheduler or worker outlives the test run."""
    import ctypes

    ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)  # PR_SET_PDEATHSIG


def _start(args: list[str], log: Path) -> subprocess.Popen[bytes]:
    """A process in its own session (its group is killed whole at the end) that dies with this
    process (``_die_with_parent``)."""
    with log.open("wb") as out:
        return subprocess.Popen(
            args, stdout=out, stderr=subprocess.STDOUT, start_new_session=True, preexec_fn=_die_with_parent
        )


def _gone(proc: subprocess.Popen[bytes]) -> bool:
    try:
        os.killpg(proc.pid, 0)
    except ProcessLookupError:
        return True
    return False


class Cluster:
    def __init__(self, address: str, scheduler: subprocess.Popen[bytes], workers: list[subprocess.Popen[bytes]]):
        self.address = address
        self.scheduler = scheduler
        self.workers = workers


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Cluster]:
    """``dask scheduler`` and two single-threaded ``dask worker`` processes (no nanny: a
    killed worker is gone, not restarted)."""
    logs = tmp_path_factory.mktemp("dask")
    address = f"tcp://127.0.0.1:{_free_port()}"
    procs: list[subprocess.Popen[bytes]] = []
    try:
        port = address.rsplit(":", 1)[1]
        scheduler = _start(
            [DASK, "scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard"], logs / "scheduler.log"
        )
        procs.append(scheduler)
        workers = [
            _start(
                [DASK, "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard", "--name", f"w{i}"],
                logs / f"worker{i}.log",
            )
            for i in range(2)
        ]
        procs += workers
        with Client(address, timeout=60) as client:
            client.wait_for_workers(2, timeout=60)
        yield Cluster(address, scheduler, workers)
    finally:
        for proc in procs:
            with_group = not _gone(proc)
            if with_group:
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=30)
        assert all(_gone(proc) for proc in procs), "a dask process is left"


@pytest.fixture(scope="module")
def robot() -> deltatol.Robot:
    return deltatol.load("abb_irb2600")


def _poses(robot: deltatol.Robot, n: int) -> np.ndarray:
    return np.random.default_rng(3).uniform(robot.lower, robot.upper, size=(n, 6))


def _assert_equal(a: Analysis, b: Analysis) -> None:
    """Every array of the worst cases and the Monte Carlo equal bit for bit."""
    assert a.probability is not None and b.probability is not None
    for left, right in ((a.worst, b.worst), (a.worst_rotation, b.worst_rotation), (a.probability, b.probability)):
        for f in fields(left):  # type: ignore[arg-type]
            x, y = getattr(left, f.name), getattr(right, f.name)
            assert np.array_equal(x, y, equal_nan=True), f.name


def _worker_models(address: str) -> list[int]:
    with Client(address, timeout=30) as client:
        return sorted(client.run(lambda: len(distributed._MODELS)).values())


@pytest.mark.slow
def test_scheduler_gives_the_in_process_bits(cluster: Cluster, robot: deltatol.Robot) -> None:
    q = _poses(robot, 200)
    local = analyze(robot, SPEC, q, 0.1e-3, samples=200, seed=5)
    with distributed.cluster(robot, SPEC, 0, scheduler=cluster.address) as chunks:
        assert isinstance(chunks, distributed.DaskChunks) and chunks.parts == 2 * distributed.CHUNKS_PER_WORKER
        remote = analyze(robot, SPEC, q, 0.1e-3, samples=200, seed=5, map_chunks=chunks)
    _assert_equal(local, remote)
    assert local.probability is not None and 0 < local.probability.p_within.mean() < 1  # a probability that can differ
    assert _worker_models(cluster.address) == [1, 1]  # both workers rebuilt the model and ran chunks


@pytest.mark.slow
def test_cli_through_scheduler_writes_the_in_process_files(cluster: Cluster, tmp_path: Path) -> None:
    common = ["analyze", "abb_irb2600", *TOL_FLAGS, "--workspace-samples", "150", "--samples", "200"]
    common += ["--require", "0.1mm", "--quiet"]
    assert main([*common, "--in-process", "--out", str(tmp_path / "here")]) == 0
    assert main([*common, "--scheduler", cluster.address, "--out", str(tmp_path / "there")]) == 0
    here = sorted(p.name for p in (tmp_path / "here").iterdir())
    assert "probabilities.csv" in here or any("prob" in n for n in here)
    for other in ("there",):
        assert sorted(p.name for p in (tmp_path / other).iterdir()) == here
        for name in here:
            if name.endswith((".csv", ".json")) and name != "summary.json":
                assert (tmp_path / other / name).read_bytes() == (tmp_path / "here" / name).read_bytes(), name


def _assert_same_design(a: object, b: object) -> None:
    """Every array and figure of two designs and their certificates equal bit for bit."""
    for f in fields(a):  # type: ignore[arg-type]
        x, y = getattr(a, f.name), getattr(b, f.name)
        if f.name == "certificate":
            _assert_same_design(x, y)
        elif isinstance(x, np.ndarray) or x is None:
            assert (x is None and y is None) or np.array_equal(x, y, equal_nan=True), f.name
        else:
            assert x == y or (x != x and y != y), f.name  # NaN scale of an unscaled design


@pytest.mark.slow
@pytest.mark.parametrize("probability", [None, 0.95])
def test_allocation_certificates_through_scheduler_are_the_in_process_ones(
    cluster: Cluster, robot: deltatol.Robot, probability: float | None
) -> None:
    from deltatol.analysis import allocation as al

    q = _poses(robot, 150)
    free = [al.FreeParameter(n, 2e-6, 300e-6) for n in ("a2", "d4", "d1")]
    free.append(al.FreeParameter("twist_2", 1e-6, 1e-3))
    kind = al.STATISTICAL if probability else al.WORST_CASE
    requirement = al.Requirement(limit=0.1e-3, kind=kind, probability=probability, samples=300, seed=2)
    local = al.allocate(robot, free, q, requirement, compare=False)
    loosest = ToleranceSpec(tuple(Tolerance(p.name, -p.loosest, p.loosest) for p in free))
    with distributed.cluster(robot, loosest, 0, scheduler=cluster.address) as chunks:
        remote = al.allocate(robot, free, q, requirement, compare=False, map_chunks=chunks)
    _assert_same_design(local.design, remote.design)
    cert = local.design.certificate
    if probability:  # Monte Carlo probabilities that could differ
        assert cert.p_within is not None and 0.9 < cert.p_within.min() < 1
    else:  # the certificate solved poses exactly
        assert cert.exact.sum() > 0


def test_allocate_command_through_scheduler_writes_the_in_process_files(cluster: Cluster, tmp_path: Path) -> None:
    common = ["allocate", "abb_irb2600", "--free", "a2=2um:300um", "--free", "d4=2um:300um"]
    common += ["--require", "0.1mm", "--workspace-samples", "120", "--no-figures", "--quiet"]
    assert main([*common, "--in-process", "--out", str(tmp_path / "here")]) == 0
    assert main([*common, "--scheduler", cluster.address, "--out", str(tmp_path / "there")]) == 0
    here = sorted(p.name for p in (tmp_path / "here").iterdir())
    assert "allocation.csv" in here and sorted(p.name for p in (tmp_path / "there").iterdir()) == here
    for name in here:
        if name.endswith(".csv"):
            assert (tmp_path / "there" / name).read_bytes() == (tmp_path / "here" / name).read_bytes(), name


def test_variants_through_scheduler_are_the_in_process_files(cluster: Cluster, tmp_path: Path) -> None:
    common = ["variants", "abb_irb2600", "--tol", "a2=50um", "--tol", "d4=40um", "--tol", "twist_2=0.0001rad"]
    common += ["--mode", "monte-carlo", "--count", "12", "--seed", "4"]
    assert main([*common, "--in-process", "--out", str(tmp_path / "here")]) == 0
    assert main([*common, "--scheduler", cluster.address, "--out", str(tmp_path / "there")]) == 0
    here = sorted(p.name for p in (tmp_path / "here").iterdir())
    assert len(here) == 13 and "index.csv" in here  # 12 URDFs and the index
    assert sorted(p.name for p in (tmp_path / "there").iterdir()) == here
    for name in here:
        assert (tmp_path / "there" / name).read_bytes() == (tmp_path / "here" / name).read_bytes(), name
    texts = {(tmp_path / "here" / n).read_text() for n in here if n.endswith(".urdf")}
    assert len(texts) == 12  # twelve different variants
    with Client(cluster.address, timeout=30) as client:
        read = client.run(lambda: len(distributed._DESCRIPTIONS))
    assert sorted(read.values()) == [1, 1]  # both workers read the description and expanded some


def test_design_sweep_through_scheduler_is_the_in_process_one(cluster: Cluster) -> None:
    """The sensitivity study's design sweep: its maps on two workers' own robots (rebuilt from
    the recipe, no spec) give the in-process curves bit for bit."""
    from deltatol.studies import sensitivity as ss

    delta = deltatol.load("delta_revolute")
    kwargs = {"steps": 3, "n": 6}
    local = ss.design_sweep(delta, **kwargs)
    with distributed.cluster(delta, None, 0, scheduler=cluster.address) as chunks:
        assert chunks is not None
        remote = ss.design_sweep(delta, **kwargs, map_chunks=chunks)
    assert np.isfinite(local.mean).all() and np.ptp(local.mean[0, 0]) > 0  # curves that can differ
    for field in ("factors", "std", "mean"):
        np.testing.assert_array_equal(getattr(remote, field), getattr(local, field))
    assert remote.links == local.links
    with Client(cluster.address, timeout=30) as client:
        built = client.run(lambda: len(distributed._ROBOTS))
    assert sorted(built.values()) == [1, 1]  # both workers built the robot and ran maps


@pytest.mark.slow
def test_sensitivity_study_through_scheduler_writes_the_in_process_files(cluster: Cluster, tmp_path: Path) -> None:
    common = ["study", "sensitivity", "delta_revolute", "--grid-plane", "6", "--quiet"]
    assert main([*common, "--in-process", "--out", str(tmp_path / "here")]) == 0
    assert main([*common, "--scheduler", cluster.address, "--out", str(tmp_path / "there")]) == 0
    for name in ("design_sweep.csv", "claims_by_direction_height.csv", "paper_claims.csv"):
        assert (tmp_path / "there" / name).read_bytes() == (tmp_path / "here" / name).read_bytes(), name


def test_scheduler_from_the_environment(
    cluster: Cluster, robot: deltatol.Robot, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv(distributed.SCHEDULER_VARIABLE, cluster.address)
    with distributed.cluster(robot, SPEC, 1) as chunks:  # a 1-solve job: still the named cluster
        assert isinstance(chunks, distributed.DaskChunks) and chunks.client.scheduler.address == cluster.address
    with distributed.cluster(robot, SPEC, 1, in_process=True) as chunks:  # --in-process wins
        assert chunks is None


def test_bad_scheduler_address_names_it(robot: deltatol.Robot, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(distributed, "CONNECT_TIMEOUT", 1.0)
    address = f"tcp://127.0.0.1:{_free_port()}"  # nothing listens there
    with (
        pytest.raises(InvalidParameterError, match="no Dask scheduler answers") as err,
        distributed.cluster(robot, SPEC, 0, scheduler=address),
    ):
        pass
    assert err.value.value == address


def _plain_urdf(robot: deltatol.Robot, folder: Path) -> deltatol.Robot:
    path = folder / "arm.urdf"
    path.write_text(robot.urdf)
    return deltatol.load(str(path))


def test_size_rule_and_flags(
    robot: deltatol.Robot, monkeypatch: pytest.MonkeyPatch, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.delenv(distributed.SCHEDULER_VARIABLE, raising=False)
    small = distributed.analysis_seconds(100, 100, 5)
    assert not distributed.distribute(small, None, False, None)
    # a serial arm's Monte Carlo is chunks; the size rule is left to test_scaling_rule.py
    big = distributed.analysis_work(10**4, 10**3, 5, closed_loop=False)
    assert big.chunks >= 10**7 * 3e-7 and big.stays < 0.2 * big.chunks
    assert distributed.variants_seconds(robot, 300) == pytest.approx(300 * distributed.EXPANSION_SECONDS)  # xacro
    assert not robot.description.origins  # a xacro with arguments; a plain URDF is edited, not expanded:
    assert distributed.variants_seconds(_plain_urdf(robot, tmp_path), 10**6) == 0.0
    assert distributed.distribute(small, 2, False, None) and distributed.distribute(small, None, False, "tcp://x:1")
    assert not distributed.distribute(10**12, None, True, None)
    # the sensitivity preset's sweeps: 22 weighted maps and 48 unweighted ones of 400 points
    from deltatol.studies import sensitivity as ss

    preset = ss.PRESETS["delta_revolute"]
    sweep = ss.sweep_seconds(deltatol.load("delta_revolute"), preset)
    assert sweep == pytest.approx(distributed.design_seconds(22, 400, 256) + distributed.design_seconds(48, 400, 0))
    assert not distributed.distribute(sweep, None, False, None)  # a few seconds: in this process
    assert main(["study", "delta-tolerance", "--workers", "2", "--out", str(tmp_path / "no")]) == 2  # not its option
    assert "delta-tolerance does not use --workers (it is for sensitivity)" in capsys.readouterr().err
    before = psutil.Process().children(recursive=True)
    with distributed.cluster(robot, SPEC, small) as chunks:  # small: no cluster is started
        assert chunks is None
        assert psutil.Process().children(recursive=True) == before
    with pytest.raises(InvalidParameterError, match="--workers"), distributed.cluster(robot, SPEC, small, workers=0):
        pass


def test_recipe_rebuilds_the_robot_and_refuses_another_file(robot: deltatol.Robot, tmp_path: Path) -> None:
    recipe = distributed.ModelRecipe.of(robot.variant(d1=0.446), SPEC)
    assert recipe.source == "abb_irb2600"  # bundled: found by name wherever deltatol is installed
    again = pickle.loads(pickle.dumps(recipe))
    assert again == recipe and hash(again) == hash(recipe)
    q = _poses(robot, 3)
    rebuilt = again.robot()
    assert np.array_equal(rebuilt.fk(q), robot.variant(d1=0.446).fk(q))
    copy = tmp_path / "arm.urdf"
    copy.write_text(robot.urdf)
    mine = distributed.ModelRecipe.of(deltatol.load(str(copy)), SPEC)
    assert mine.source == str(copy.resolve())
    copy.write_text(copy.read_text() + "\n<!-- edited -->\n")
    with pytest.raises(ModelError, match="differs"):
        mine.robot()


def test_recipe_keeps_the_xacro_arguments_and_the_base(tmp_path: Path) -> None:
    """A worker rebuilds the robot with the same xacro arguments and base link (else a third-party
    xacro would expand with its defaults, and an uncut mobile base be refused)."""
    path = tmp_path / "arm.urdf.xacro"
    path.write_text(
        '<robot name="arm" xmlns:xacro="http://www.ros.org/wiki/xacro"><xacro:arg name="reach" default="0.3"/>'
        '<link name="odom"/><link name="base_link"/><link name="l1"/><link name="tool0"/>'
        '<joint name="drive" type="planar"><parent link="odom"/><child link="base_link"/></joint>'
        '<joint name="j1" type="revolute"><parent link="base_link"/><child link="l1"/><axis xyz="0 0 1"/>'
        '<limit lower="-3" upper="3" effort="0" velocity="1"/></joint>'
        '<joint name="j2" type="revolute"><parent link="l1"/><child link="tool0"/><origin xyz="$(arg reach) 0 0"/>'
        '<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint></robot>'
    )
    robot = deltatol.load(path, xacro_args={"reach": "0.45"}, base="base_link")
    recipe = pickle.loads(pickle.dumps(distributed.ModelRecipe.of(robot, None)))
    assert recipe.xacro_args == (("reach", "0.45"),) and recipe.base == "base_link"
    rebuilt = recipe.robot()
    assert np.array_equal(rebuilt.fk([0.2, 0.3]), robot.fk([0.2, 0.3]))
    assert abs(rebuilt.fk([0.0, 0.0])[0] - 0.45) < 1e-15


def _children() -> set[int]:
    """This process's children, but multiprocessing's resource tracker (one per parent, not a worker)."""
    return {p.pid for p in psutil.Process().children(recursive=True) if "resource_tracker" not in " ".join(p.cmdline())}


@pytest.mark.slow
def test_ctrl_c_cancels_and_leaves_no_worker(robot: deltatol.Robot) -> None:
    before = _children()
    q = _poses(robot, 400)

    def interrupt(_count: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt), distributed.cluster(robot, SPEC, 0, workers=2) as chunks:
        assert chunks is not None and chunks.parts == 2 * distributed.CHUNKS_PER_WORKER
        analyze(robot, SPEC, q, 0.1e-3, samples=300, seed=1, progress=interrupt, map_chunks=chunks)
    assert not _children() - before  # the workers are gone when the context closes


@pytest.mark.slow
def test_ctrl_c_on_the_command_line_leaves_no_process_and_no_folder(tmp_path: Path) -> None:
    """A real SIGINT to ``deltatol analyze --workers 2`` while its workers solve."""
    out = tmp_path / "never"
    args = [str(Path(sys.executable).with_name("deltatol")), "analyze", "abb_irb2600", *TOL_FLAGS]
    args += ["--workspace-samples", "20000", "--samples", "3000", "--require", "0.1mm", "--quiet"]
    log = tmp_path / "stderr.txt"
    with log.open("wb") as err:
        proc = subprocess.Popen([*args, "--workers", "2", "--out", str(out)], stderr=err)
    try:
        parent = psutil.Process(proc.pid)
        deadline = time.monotonic() + 60
        workers: list[psutil.Process] = []
        while len(workers) < 2 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
            workers = [p for p in parent.children(recursive=True) if "spawn_main" in " ".join(p.cmdline())]
        assert len(workers) == 2, "the local cluster's two workers did not start"
        time.sleep(4.0)  # the workers are solving (the job takes tens of seconds)
        assert proc.poll() is None
        family = parent.children(recursive=True)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    _, alive = psutil.wait_procs(family, timeout=10)
    assert not alive, f"processes left: {alive}"
    assert proc.returncode == 130 and log.read_text().strip() == "deltatol: interrupted"  # one line, no traceback
    assert not out.exists()  # the folder is written whole or not at all


@pytest.mark.slow
def test_worker_killed_mid_run_gives_the_same_result(cluster: Cluster, robot: deltatol.Robot) -> None:
    """Runs last: it leaves one worker."""
    q = _poses(robot, 1200)
    local = analyze(robot, SPEC, q, 0.1e-3, samples=400, seed=2)
    victim = cluster.workers[1]
    killed: list[int] = []  # the victim's tasks running or results not yet fetched, when killed

    with distributed.cluster(robot, SPEC, 0, scheduler=cluster.address) as chunks:
        assert chunks is not None
        client = chunks.client
        address = next(a for a, w in client.scheduler_info()["workers"].items() if w["name"] == "w1")

        def kill_once(count: int) -> None:
            if not killed:  # after the first Monte Carlo chunk: 7 of 8 still out
                held = len(client.processing([address])[address]) + len(client.has_what([address])[address])
                os.kill(victim.pid, signal.SIGKILL)
                killed.append(held)

        remote = analyze(robot, SPEC, q, 0.1e-3, samples=400, seed=2, progress=kill_once, map_chunks=chunks)
    assert killed and killed[0] > 0  # work was lost with it, and recomputed
    assert victim.wait(timeout=10) == -signal.SIGKILL
    _assert_equal(local, remote)
    with Client(cluster.address, timeout=30) as client:
        assert len(client.nthreads()) == 1
