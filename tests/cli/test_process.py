"""Processes that end cleanly and sizes refused up front: SIGINT / SIGTERM on real commands,
the size rule of every batched entry point, worker counts, people's network addresses, and no
process left behind by a killed parent."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import tracemalloc
from pathlib import Path

import numpy as np
import psutil
import pytest

import deltatol
from deltatol import limits
from deltatol.analysis import distributed
from deltatol.cli import main
from deltatol.errors import InvalidParameterError, TooLargeError
from deltatol.io import output
from deltatol.kinematics import closed_form
from deltatol.tolerance.spec import Tolerance, ToleranceSpec

TESTS = Path(__file__).resolve().parents[1]  # tests/
GiB = 2**30

# --------------------------------------------------------------------------- signals

#: commands that run for minutes in this process (so a signal lands mid-run)
LONG = {
    "analyze": ["analyze", "abb_irb2600", "--tol", "a2=50um", "--tol", "d4=40um", "--workspace-samples", "20000",
                "--samples", "3000", "--require", "0.1mm", "--quiet", "--in-process"],
    "allocate": ["allocate", "delta_revolute", "--free", "upper_arm_?=2um:300um", "--free", "lower_arm_?=2um:300um",
                 "--require", "0.1mm", "--grid", "70", "--quiet", "--in-process"],
    "compensate": ["compensate", "delta_revolute", "--as-built-set", "upper_arm_1=400.05mm", "--quiet"],
}  # fmt: skip
MARKERS = {"analyze": "summary.json", "allocate": "summary.json", "compensate": "summary.json"}


def _previous_output(folder: Path, marker: str) -> dict[str, bytes]:
    """A folder as a previous run of the command left it (its marker file and another)."""
    folder.mkdir()
    output.mark(folder)
    for name, text in ((marker, json.dumps({"previous": True})), ("result.csv", "a,b\n1,2\n")):
        (folder / name).write_text(text)
        output.mark(folder / name)
    return {p.name: p.read_bytes() for p in folder.iterdir()}


def _run_until_busy(args: list[str], cpu_seconds: float, log: Path) -> tuple[subprocess.Popen[bytes], psutil.Process]:
    """``python -m deltatol ARGS`` once it has spent ``cpu_seconds`` of CPU (imports, the robot,
    then the work itself)."""
    with log.open("wb") as err:
        proc = subprocess.Popen([sys.executable, "-P", "-m", "deltatol", *args], stdout=subprocess.DEVNULL, stderr=err)
    process = psutil.Process(proc.pid)
    deadline = time.monotonic() + 180
    while time.monotonic() < deadline and proc.poll() is None:
        times = process.cpu_times()
        if times.user + times.system >= cpu_seconds:
            break
        time.sleep(0.2)
    assert proc.poll() is None, f"the command ended before the signal: {log.read_text()[-2000:]}"
    return proc, process


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("command", sorted(LONG))
def test_a_signal_mid_run_ends_with_one_line_and_the_previous_output_whole(
    tmp_path: Path, command: str, signum: int
) -> None:
    out = tmp_path / "out"
    before = _previous_output(out, MARKERS[command])
    log = tmp_path / "stderr.txt"
    proc, process = _run_until_busy([*LONG[command], "--out", str(out)], 12.0, log)
    try:
        proc.send_signal(signum)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 128 + signum, log.read_text()[-3000:]
    assert log.read_text().strip() == "deltatol: interrupted"  # one line, no traceback
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # the previous result, whole
    assert not [p for p in tmp_path.iterdir() if p.name.endswith((".partial", ".old"))]  # no half-built sibling
    assert not process.is_running()


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_closes_the_local_cluster(tmp_path: Path, signum: int) -> None:
    """``--workers 2``: the signal comes while the workers solve; they are gone with the command."""
    out = tmp_path / "never"
    args = [*LONG["analyze"][:-1], "--workers", "2", "--out", str(out)]
    log = tmp_path / "stderr.txt"
    with log.open("wb") as err:
        proc = subprocess.Popen([sys.executable, "-P", "-m", "deltatol", *args], stdout=subprocess.DEVNULL, stderr=err)
    parent = psutil.Process(proc.pid)
    try:
        deadline = time.monotonic() + 120
        workers: list[psutil.Process] = []
        while len(workers) < 2 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
            workers = [p for p in parent.children(recursive=True) if "spawn_main" in " ".join(p.cmdline())]
        assert len(workers) == 2, log.read_text()[-2000:]
        time.sleep(5.0)  # the workers have started and solve
        family = parent.children(recursive=True)
        proc.send_signal(signum)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    _, alive = psutil.wait_procs(family, timeout=10)
    assert not alive, f"processes left: {alive}"
    assert proc.returncode == 128 + signum and log.read_text().strip() == "deltatol: interrupted"
    assert not out.exists()


@pytest.mark.slow
@pytest.mark.parametrize("moment", ["spawned", "solving"])
def test_a_terminal_ctrl_c_reaches_the_workers_too_and_none_prints(tmp_path: Path, moment: str) -> None:
    """A terminal's Ctrl-C is SIGINT to the whole process group: the command and its workers,
    as soon as they are spawned (still importing) or while they solve. One line, exit 130."""
    out = tmp_path / "never"
    args = [*LONG["analyze"][:-1], "--workers", "2", "--out", str(out)]
    log = tmp_path / "stderr.txt"
    with log.open("wb") as err:
        proc = subprocess.Popen(
            [sys.executable, "-P", "-m", "deltatol", *args],
            stdout=subprocess.DEVNULL,
            stderr=err,
            start_new_session=True,
        )
    parent = psutil.Process(proc.pid)
    try:
        deadline = time.monotonic() + 120
        workers: list[psutil.Process] = []
        while len(workers) < 2 and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.05)
            with contextlib.suppress(psutil.Error):
                workers = [p for p in parent.children(recursive=True) if "spawn_main" in " ".join(p.cmdline())]
        assert len(workers) == 2, log.read_text()[-2000:]
        if moment == "solving":
            time.sleep(8.0)
        family = parent.children(recursive=True)
        os.killpg(proc.pid, signal.SIGINT)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    _, alive = psutil.wait_procs(family, timeout=10)
    assert not alive, f"processes left: {alive}"
    assert proc.returncode == 130 and log.read_text().strip() == "deltatol: interrupted", log.read_text()[-3000:]


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_ends_the_viewer_like_every_command(tmp_path: Path, signum: int) -> None:
    """``deltatol view`` serving a scene: the signal stops it with its status and one line, and
    its meshcat server is gone."""
    proc = subprocess.Popen(
        [sys.executable, "-P", "-m", "deltatol", "view", "kuka_kr6", "--q", "0,-60deg,30deg,0,0,0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env={**os.environ, "BROWSER": "true"},  # no browser is opened
    )
    try:
        assert proc.stdout is not None and proc.stderr is not None
        line = ""
        while not line.startswith("meshcat scene at"):
            line = proc.stdout.readline().decode()
            assert line, "the viewer ended before serving"
        servers = psutil.Process(proc.pid).children(recursive=True)
        assert servers
        proc.send_signal(signum)
        proc.wait(timeout=30)
        err = proc.stderr.read().decode()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 128 + signum and err.strip() == "deltatol: interrupted", err[-2000:]
    _, alive = psutil.wait_procs(servers, timeout=10)
    assert not alive


# --------------------------------------------------------------------------- size rule


@pytest.fixture
def memory(monkeypatch: pytest.MonkeyPatch) -> int:
    """8 GiB available: the memory limit is 4 GiB whatever the machine."""
    monkeypatch.setattr(limits, "available_memory", lambda: 8 * GiB)
    return 8 * GiB


def _rows(n: int, width: int = 3) -> np.ndarray:
    """``n`` rows of zeros without their memory (a read-only broadcast view)."""
    return np.broadcast_to(np.zeros(width), (n, width))


@pytest.mark.parametrize("function", ["forward", "inverse", "jacobian", "inverse_jacobian", "parameter_jacobian"])
def test_closed_form_refuses_rows_past_the_memory_limit(
    delta_revolute: deltatol.Robot, memory: int, function: str
) -> None:
    geom = delta_revolute.closed_form()
    start = time.perf_counter()
    with pytest.raises(TooLargeError, match=r"50,000,000 rows.*bytes.*the limit is 4\.29e\+09 bytes") as info:
        getattr(closed_form, function)(geom, _rows(50_000_000))
    assert time.perf_counter() - start < 2.0  # refused before any work
    assert info.value.args[0].startswith(f"closed_form.{function}'s")


def test_closed_form_memory_estimate_bounds_the_measured_peak(delta_revolute: deltatol.Robot) -> None:
    """The per-row figures the rule uses are at least numpy's peak as traced over 20,000 rows."""
    geom = delta_revolute.closed_form()
    n = 20_000
    q = np.random.default_rng(1).uniform(delta_revolute.lower, delta_revolute.upper, (n, 3))
    for function, floats in closed_form._ROW_FLOATS.items():
        if function == "perturbed":
            continue
        tracemalloc.start()
        getattr(closed_form, function)(geom, q)
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        assert peak <= n * limits.FLOAT * floats, (function, peak / n)


def test_a_batch_under_the_limits_runs(delta_revolute: deltatol.Robot, memory: int) -> None:
    geom = delta_revolute.closed_form()
    p, ok = closed_form.forward(geom, np.zeros((1000, 3)))
    assert ok.all() and np.allclose(p, p[0])
    assert delta_revolute.fk(np.zeros((2, 3))).shape == (2, 3)


@pytest.mark.parametrize(
    ("method", "width"),
    [("fk", 3), ("solve_fk", 3), ("jacobian", 3), ("configurations", 3), ("pose", 3), ("ik", 3), ("solve_ik", 3)],
)
def test_robot_batches_past_the_time_limit_are_refused_with_the_estimate(
    delta_revolute: deltatol.Robot, method: str, width: int
) -> None:
    """10^6 Delta rows: about 1 ms (FK) to 3 ms (IK) each row by row, so minutes: refused at once."""
    start = time.perf_counter()
    with pytest.raises(TooLargeError, match=r"1,000,000 rows .* would take about .* s; the limit is 600 s"):
        getattr(delta_revolute, method)(_rows(10**6, width))
    assert time.perf_counter() - start < 2.0


def test_a_serial_arm_forward_kinematics_of_many_rows_is_not_refused(memory: int) -> None:
    """A serial arm's FK is microseconds a row: 10^6 rows are within the time limit (only checked,
    not run: the rule passes and the limit check is the first thing that would refuse)."""
    arm = deltatol.load("abb_irb2600")
    arm._rows(_rows(10**6, 6), 6, "q", "fk")  # no TooLargeError


# --------------------------------------------------------------------------- workers

TOL = ["--tol", "upper_arm_?=30um"]


def test_too_many_workers_are_refused_before_any_process(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    before = {p.pid for p in psutil.Process().children(recursive=True)}
    code = main(["analyze", "delta_revolute", *TOL, "--workers", "500", "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and err.startswith("deltatol: error:") and "\n" not in err
    assert "500" in err and f"{os.cpu_count()} cores" in err and "memory" in err
    assert {p.pid for p in psutil.Process().children(recursive=True)} == before
    assert not (tmp_path / "x").exists()


def test_the_api_refuses_too_many_workers(delta_revolute: deltatol.Robot) -> None:
    spec = ToleranceSpec((Tolerance("upper_arm_1", -30e-6, 30e-6),))
    limit = limits.max_workers()
    with (
        pytest.raises(TooLargeError, match=f"at most {limit}"),
        distributed.cluster(delta_revolute, spec, 0, workers=500),
    ):
        pass
    # the limit follows from the memory: 400 MiB workers in half of 2 GiB are 2
    assert limits.max_workers() >= 1


def test_the_worker_limit_follows_cores_and_memory(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(os, "cpu_count", lambda: 64)
    monkeypatch.setattr(limits, "available_memory", lambda: 2 * GiB)
    assert limits.max_workers() == (GiB // limits.WORKER_BYTES)  # memory-bound: 2 of 400 MiB in 1 GiB
    monkeypatch.setattr(limits, "available_memory", lambda: 1024 * GiB)
    assert limits.max_workers() == 64 * limits.WORKERS_PER_CORE  # core-bound


# --------------------------------------------------------------------------- addresses


@pytest.mark.parametrize("host", ["localhost ", " 127.0.0.1", "local host", "", "a..b", "[nohost]", "1.2.3"])
def test_a_host_with_junk_is_refused_where_it_is_read(host: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["view", "delta_revolute", "--host", host]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("deltatol: error:") and "'--host'" in err and repr(host) in err and "127.0.0.1" in err


def test_the_api_checks_the_host_too() -> None:
    from deltatol.view.visualization import start_server

    with pytest.raises(InvalidParameterError, match=r"'localhost '.*parameter 'host'.*host name"):
        start_server("localhost ")


@pytest.mark.parametrize("address", ["garbage", "tcp://localhost :8786", "tcp://h:99999", "http://h:80", "tcp://h"])
def test_a_scheduler_from_the_environment_is_named_as_such(
    address: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv(distributed.SCHEDULER_VARIABLE, address)
    assert main(["analyze", "delta_revolute", *TOL, "--grid", "3", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "DELTATOL_SCHEDULER (environment variable)" in err and "--scheduler" not in err
    assert repr(address) in err and "tcp://HOST:PORT" in err
    assert main(["analyze", "delta_revolute", *TOL, "--scheduler", address, "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "'--scheduler'" in err and "DELTATOL_SCHEDULER" not in err and "tcp://HOST:PORT" in err


def test_good_addresses_pass() -> None:
    from deltatol._addresses import check_host, check_scheduler

    for host in ["localhost", "127.0.0.1", "::1", "[::1]", "0.0.0.0", "my-pc.local"]:
        assert check_host(host, "--host") == host
    for address in ["tcp://127.0.0.1:8786", "tls://sched.example.org:8786", "tcp://[::1]:8786", "localhost:8786"]:
        assert check_scheduler(address, "--scheduler") == address


# --------------------------------------------------------------------------- no process left


def _grandchildren_die_with(script: str, tmp_path: Path, count: int) -> None:
    """Run ``script`` in a child Python that prints the pids it started (one line, space
    separated) and then sleeps; SIGKILL the child; its processes must be gone within 10 s."""
    child = subprocess.Popen(
        [sys.executable, "-P", "-c", textwrap.dedent(script)],
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        cwd=tmp_path,
        env={
            **os.environ,
            "PYTHONPATH": os.pathsep.join([str(TESTS), str(TESTS / "analysis")]),
        },  # deltatol: the installed one
    )
    try:
        assert child.stdout is not None
        line = child.stdout.readline().decode()
        pids = [int(p) for p in line.split()]
        assert len(pids) == count, line
        grandchildren = [psutil.Process(p) for p in pids]
        assert all(p.is_running() for p in grandchildren)
    finally:
        child.kill()
        child.wait()
    _, alive = psutil.wait_procs(grandchildren, timeout=10)
    for p in alive:  # not to leak them from this test either
        p.kill()
    assert not alive, f"left running: {alive}"


@pytest.mark.slow
def test_the_distributed_fixtures_processes_die_with_the_test_process(tmp_path: Path) -> None:
    script = """
        import sys, time
        from pathlib import Path
        import test_distributed as t
        port = str(t._free_port())
        s = t._start([t.DASK, "scheduler", "--host", "127.0.0.1", "--port", port, "--no-dashboard"], Path("s.log"))
        w = t._start([t.DASK, "worker", "tcp://127.0.0.1:" + port, "--nthreads", "1", "--no-nanny"], Path("w.log"))
        print(s.pid, w.pid, flush=True)
        time.sleep(600)
    """
    _grandchildren_die_with(script, tmp_path, 2)


@pytest.mark.slow
def test_a_meshcat_server_dies_with_a_killed_deltatol(tmp_path: Path) -> None:
    script = """
        import time
        from deltatol.view.visualization import start_server
        proc, _, _ = start_server()
        print(proc.pid, flush=True)
        time.sleep(600)
    """
    _grandchildren_die_with(script, tmp_path, 1)


@pytest.mark.slow
def test_a_local_cluster_dies_with_a_killed_deltatol(tmp_path: Path) -> None:
    script = """
        import time, psutil, deltatol
        from deltatol.analysis import distributed
        robot = deltatol.load("abb_irb2600")
        with distributed.cluster(robot, None, 0, workers=2) as chunks:
            kids = psutil.Process().children(recursive=True)
            print(" ".join(str(p.pid) for p in kids if "spawn_main" in " ".join(p.cmdline())), flush=True)
            time.sleep(600)
    """
    _grandchildren_die_with(script, tmp_path, 2)


# --------------------------------------------------------------------------- stdout that fails


@pytest.mark.slow
def test_a_reader_that_goes_away_ends_the_command_quietly(tmp_path: Path) -> None:
    """``deltatol info | true``: the reader is gone before deltatol writes (its imports take longer);
    no traceback, nothing on stderr, exit 141 (128 + SIGPIPE)."""
    script = f"{sys.executable} -m deltatol info delta_revolute 2>err | true; echo ${{PIPESTATUS[0]}}"
    done = subprocess.run(["bash", "-c", script], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert done.stdout.strip() == "141" and (tmp_path / "err").read_text() == ""


@pytest.mark.slow
@pytest.mark.parametrize("argv", [["info", "delta_revolute"], ["--help"]], ids=["info", "help"])
def test_a_full_stdout_is_one_error_line(argv: list[str], tmp_path: Path) -> None:
    with open("/dev/full", "w") as full:
        done = subprocess.run(
            [sys.executable, "-P", "-m", "deltatol", *argv], stdout=full, stderr=subprocess.PIPE, text=True, timeout=120
        )
    assert done.returncode == 2
    assert done.stderr.splitlines() == ["deltatol: error: cannot write the standard output: No space left on device"]


# --------------------------------------------------------------------------- a local cluster's scratch


@pytest.mark.slow
@pytest.mark.parametrize("interrupt", [False, True], ids=["end", "SIGINT"])
def test_a_local_cluster_leaves_no_scratch_folder(interrupt: bool, tmp_path: Path) -> None:
    """The cluster's scratch folder is its own (not TMPDIR's dask-scratch-space) and goes when it closes."""
    scratch = tmp_path / "tmp"
    scratch.mkdir()
    args = ["analyze", "delta_revolute", "--grid", "3", "--tol", "upper_arm_?=30um", "--samples", "100"]
    args += ["--require", "0.2mm", "--out", str(tmp_path / "o"), "--quiet", "--workers", "2"]
    env = {**os.environ, "TMPDIR": str(scratch)}
    proc = subprocess.Popen([sys.executable, "-P", "-m", "deltatol", *args], env=env, stderr=subprocess.PIPE)
    if interrupt:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None and not list(scratch.glob("deltatol-dask-*")):
            time.sleep(0.1)
        time.sleep(1.0)  # the cluster up (its start defers the signal), its workers at work
        proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=180)
    assert proc.returncode == (130 if interrupt else 0), err.decode()[-2000:]
    assert list(scratch.iterdir()) == []


# --------------------------------------------------------------------------- signals where Python swallows them

_GC_SIGNAL = """
import gc, os, signal, time
from deltatol import _signals
_signals.install()
def callback(phase, info):
    if phase == "start" and not hasattr(callback, "done"):
        callback.done = True
        os.kill(os.getpid(), signal.SIGTERM)  # its handler runs inside this callback: "Exception ignored"
        time.sleep(0.01)
gc.callbacks.append(callback)
try:
    gc.collect()
    for _ in range(300):
        time.sleep(0.01)
    print("not interrupted")
except KeyboardInterrupt as exc:
    print("interrupted", exc.signum)
"""


def test_a_signal_raised_inside_a_gc_callback_is_delivered_again() -> None:
    """Python ignores an exception raised in a garbage-collector callback (Dask runs one): the
    signal must still end the command, without an 'Exception ignored' traceback."""
    proc = subprocess.run([sys.executable, "-P", "-c", _GC_SIGNAL], capture_output=True, text=True, timeout=60)
    assert proc.stdout.strip() == f"interrupted {int(signal.SIGTERM)}", proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr and "ignored" not in proc.stderr


def test_an_interrupt_behind_a_system_error_is_an_interrupt(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A handler that raises while a compiled (numba) function returns surfaces as a SystemError
    whose cause is the interrupt: the command ends as interrupted (143), in one line."""
    from deltatol import _signals
    from deltatol.cli import info as info_command

    def compiled(args: object) -> None:
        try:
            raise _signals.Interrupted(int(signal.SIGTERM))
        except KeyboardInterrupt as exc:
            raise SystemError("CPUDispatcher(<function kernel>) returned a result with an exception set") from exc

    monkeypatch.setattr(info_command, "run", compiled)  # the parser is built per call: it takes this one
    assert main(["info", "delta_revolute"]) == 143
    assert capsys.readouterr().err.strip() == _signals.MESSAGE
    assert _signals.interrupt_in(ValueError("x")) is None  # any other error is no interrupt


def test_an_error_c_code_makes_of_the_signal_is_the_signal() -> None:
    """matplotlib's Agg renderer, interrupted mid-draw, raises "Invalid bounding box" with no link
    to the interrupt: after the handler has raised, any error is the signal's; restore() forgets it."""
    from deltatol import _signals

    previous = _signals.install()
    try:
        with contextlib.suppress(KeyboardInterrupt):  # swallowed by the C code
            _signals._raise(int(signal.SIGINT), None)
        found = _signals.interrupt_in(ValueError("Invalid bounding box"))
        assert isinstance(found, _signals.Interrupted) and found.signum == signal.SIGINT
    finally:
        _signals.restore(previous)
    assert _signals.interrupt_in(ValueError("Invalid bounding box")) is None


_ENDS_HERE = """
import atexit, sys
atexit.register(lambda: print("exit hook ran", flush=True))
sys.argv = ["deltatol", "info", "delta_revolute"]
from deltatol.cli import main
main()
print("after main")
"""


@pytest.mark.slow
def test_the_command_line_ends_the_process_after_its_exit_hooks() -> None:
    """``main()`` on the process's own command line ends the process with the command's status
    once the exit hooks have run (no second of module teardown under Python's default handlers,
    where a late SIGTERM killed the process silently)."""
    proc = subprocess.run([sys.executable, "-P", "-c", _ENDS_HERE], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "tool frame: tool0" in proc.stdout and proc.stdout.rstrip().endswith("exit hook ran")
    assert "after main" not in proc.stdout
