"""A killed run loses nothing: output folders are whole or absent, one writer at a time.

Runs ``python -m deltatol`` in subprocesses, SIGKILLs them at several moments (while starting,
computing and writing) and checks the folder against a hash of what it held before.
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import pytest

from deltatol.cli import main
from deltatol.errors import DeltatolError
from deltatol.folders import scenes
from deltatol.folders import studies as study_files

#: a small analysis (a few seconds of CPU): 3 tolerances on a serial arm over 2^6 poses
ANALYZE = ["analyze", "abb_irb2600", "--tol", "a?=40um", "--grid", "2", "--quiet"]
#: the rerun: another analysis into the same folder (4 tolerances), so old and new differ
RERUN = ["analyze", "abb_irb2600", "--tol", "a?=40um", "--tol", "d1=30um", "--grid", "2", "--quiet"]
ANALYSIS_FILES = {"worst_case.csv", "statistics.csv", "contributions.csv", "summary.json", "report.html"}


def tree_hash(path: Path) -> str | None:
    """A hash of every file name and content under ``path``; None if it does not exist."""
    if not path.exists():
        return None
    digest = hashlib.sha256()
    for p in sorted(path.rglob("*")):
        digest.update(str(p.relative_to(path)).encode() + b"\0")
        if p.is_file():
            digest.update(p.read_bytes())
    return digest.hexdigest()


def deltatol(*args: str) -> subprocess.Popen[str]:
    return subprocess.Popen(
        [sys.executable, "-P", "-m", "deltatol", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def finish(proc: subprocess.Popen[str], timeout: float = 600) -> tuple[int, str]:
    _, err = proc.communicate(timeout=timeout)
    return proc.returncode, err


def leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def check_whole_analysis(out: Path, tolerances: int) -> None:
    """``out`` is one run's analysis: every file, and tables that agree with its summary."""
    assert {p.name for p in out.iterdir()} >= ANALYSIS_FILES
    summary = json.loads((out / "summary.json").read_text())
    assert len(summary["tolerances"]) == tolerances
    rows = list(csv.DictReader((out / "worst_case.csv").open()))
    assert len(rows) == summary["poses"] == 64
    assert len([c for c in rows[0] if c.startswith("sign_")]) == tolerances
    assert len(list(csv.DictReader((out / "contributions.csv").open()))) == tolerances


def kill_when(proc: subprocess.Popen[str], ready: object, timeout: float = 300) -> bool:
    """SIGKILL ``proc`` once ``ready()`` is true (polled every 5 ms); False if it ended first."""
    deadline = time.monotonic() + timeout
    while proc.poll() is None and time.monotonic() < deadline:
        if ready():  # type: ignore[operator]
            proc.send_signal(signal.SIGKILL)
            proc.wait()
            return True
        time.sleep(0.005)
    return False


def after(seconds: float) -> object:
    """A moment: ``seconds`` after this call."""
    start = time.monotonic()
    return lambda: time.monotonic() - start >= seconds


@pytest.mark.slow
def test_a_killed_rerun_leaves_the_folder_as_it_was(tmp_path: Path) -> None:
    out = tmp_path / "analysis"
    code, err = finish(deltatol(*ANALYZE, "--out", str(out)))
    assert code == 0, err
    check_whole_analysis(out, 3)
    before = tree_hash(out)

    def writing() -> bool:  # the build folder holds a first file: killed in the middle of the write
        return any(p.is_dir() and any(p.iterdir()) for p in tmp_path.glob(".analysis.*.partial"))

    for moment in ("0.5", "1", "2", "while writing"):
        proc = deltatol(*RERUN, "--out", str(out))  # another analysis: its folder would differ
        ready = writing if moment == "while writing" else after(float(moment))
        assert kill_when(proc, ready), f"the rerun ended before the kill at {moment}"
        assert tree_hash(out) == before, f"killed at {moment}: the folder changed"
    assert [p for p in tmp_path.glob(".analysis.*.partial") if any(p.iterdir())]  # the half-built one
    code, err = finish(deltatol(*RERUN, "--out", str(out)))
    assert code == 0, err
    assert leftovers(tmp_path) == []  # the rerun removed the half-built folders and its lock
    check_whole_analysis(out, 4)


@pytest.mark.slow
def test_a_second_writer_is_refused_while_the_first_runs(tmp_path: Path) -> None:
    out = tmp_path / "shared"
    first = deltatol(*ANALYZE, "--out", str(out))
    lock = tmp_path / ".shared.lock"
    deadline = time.monotonic() + 120
    while not (lock.exists() and lock.read_text().strip()) and time.monotonic() < deadline:
        time.sleep(0.01)
    second = deltatol("study", "calibration", "--quiet", "--out", str(out))
    code, err = finish(second, timeout=120)
    assert code == 2
    assert f"cannot write {out}" in err and f"another deltatol run (pid {first.pid})" in err
    code, err = finish(first)
    assert code == 0, err
    check_whole_analysis(out, 3)  # the first writer's results, whole
    assert leftovers(tmp_path) == []


def test_variants_rerun_with_fewer_variants_leaves_no_stale_file(tmp_path: Path) -> None:
    out = tmp_path / "variants"
    tol = ["--tol", "upper_arm_1=50um", "--tol", "lower_arm_2=-20um:40um", "--tol", "upper_arm_3=10um"]
    for tolerances in (tol, tol[:2]):
        assert main(["variants", "delta_revolute", *tolerances, "--mode", "corners", "--out", str(out)]) == 0
        rows = list(csv.DictReader((out / "index.csv").open()))
        assert len(rows) == 2 ** (len(tolerances) // 2)  # every corner of the box
        assert {p.name for p in out.iterdir()} == {"index.csv", *(r["file"] for r in rows)}
    assert leftovers(tmp_path) == []


@pytest.fixture(scope="module")
def delta_study(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from deltatol.folders.reproduce import QUICK
    from deltatol.studies import delta_tolerance as dt

    out = tmp_path_factory.mktemp("faults") / "delta"
    study_files.write_delta_tolerance(dt.run(replace(dt.PRESET, **QUICK["delta"])), out)
    return out


def copy_of(folder: Path, dest: Path) -> Path:
    import shutil

    return Path(shutil.copytree(folder, dest))


@pytest.mark.slow
def test_view_refuses_a_study_folder_missing_a_file(
    delta_study: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    html = tmp_path / "scene.html"
    assert main(["view", "delta_revolute", "--study", str(delta_study), "--no-animation", "--html", str(html)]) == 0
    for missing in ("workspace.npz", "summary.json"):
        broken = copy_of(delta_study, tmp_path / f"without_{missing}")
        (broken / missing).unlink()
        with pytest.raises(DeltatolError, match=missing.replace(".", r"\.")):
            scenes.load_workspace_study(broken)
        assert main(["view", "delta_revolute", "--study", str(broken), "--html", str(tmp_path / "x.html")]) == 2
        assert missing in capsys.readouterr().err
    assert not (tmp_path / "x.html").exists()


def test_view_refuses_a_folder_mixing_two_runs(delta_study: Path, tmp_path: Path) -> None:
    """The tester's folder: the summary of one run beside the workspace arrays of another."""
    import numpy as np

    mixed = copy_of(delta_study, tmp_path / "mixed")
    with np.load(mixed / "workspace.npz") as data:
        arrays = {k: data[k] for k in data.files}
    np.savez_compressed(mixed / "workspace.npz", **{k: v[: len(v) // 2] for k, v in arrays.items()})
    poses = json.loads((mixed / "summary.json").read_text())["poses"]
    with pytest.raises(DeltatolError, match=f"summary.json is for {poses} poses, workspace.npz holds {poses // 2}"):
        scenes.load_workspace_study(mixed)


@pytest.mark.slow
def test_a_killed_variants_run_keeps_the_old_folder(tmp_path: Path) -> None:
    """Killed while writing URDFs (the build folder holds some): the old variants stay, whole."""
    out = tmp_path / "v"
    assert (
        main(["variants", "delta_revolute", "--tol", "upper_arm_1=50um", "--mode", "corners", "--out", str(out)]) == 0
    )
    before = tree_hash(out)
    tols = [a for n in range(1, 4) for a in ("--tol", f"upper_arm_{n}=50um")]
    proc = deltatol("variants", "delta_revolute", *tols, "--tol", "lower_arm_1a=5um", "--out", str(out))

    def some_written() -> bool:
        return any(len(list(b.glob("*.urdf"))) >= 2 for b in tmp_path.glob(".v.*.partial"))

    assert kill_when(proc, some_written), "the variants run ended before the kill"
    assert tree_hash(out) == before
    assert main(["variants", "delta_revolute", *tols, "--mode", "corners", "--out", str(out)]) == 0
    assert len(list(out.glob("*.urdf"))) == 8 and leftovers(tmp_path) == []


def test_reproduce_output_is_locked_and_cleaned(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A reproduce folder: leftovers of killed study writes inside it go when the next run starts."""
    from deltatol.folders import reproduce as report

    results = tmp_path / "results"
    (results / ".delta_tolerance.a1b2c3d4.partial").mkdir(parents=True)
    (results / ".index.html.e5f6g7h8.tmp").write_text("<html>half")
    from deltatol.io.output import mark

    for made in (".delta_tolerance.a1b2c3d4.partial", ".index.html.e5f6g7h8.tmp"):
        mark(results / made)  # deltatol's own: marked when it made them
    seen: list[list[str]] = []

    def first_study(out: Path, *args: object) -> Path:
        seen.append(leftovers(out))  # what the studies start from
        seen.append(leftovers(out.parent))
        raise KeyboardInterrupt  # stands in for a kill as the first study starts

    monkeypatch.setattr(report, "_reproduce", first_study)
    with pytest.raises(KeyboardInterrupt):
        report.reproduce(results, xlsx=False, progress=False, quick=True)
    assert seen == [[], [".results.lock"]]  # the folder is locked while the studies run
    assert leftovers(results) == [] and leftovers(tmp_path) == []


def test_a_kill_during_the_xlsx_leaves_nothing_in_tmp(tmp_path: Path) -> None:
    """openpyxl spooled the 720,072-row workbook to /tmp: a kill left hundreds of MB there. Now
    the spool is inside the folder being built, which the next run removes."""
    from deltatol.io.output import lock_dir

    spool = tmp_path / "tmpdir"
    spool.mkdir()
    out = tmp_path / "study"
    code = (
        "from deltatol.io.output import atomic_dir, write_xlsx\n"
        f"with atomic_dir({str(out)!r}) as build:\n"
        "    rows = ([i, i * 0.25, i / 3.0, -i] for i in range(10**7))\n"
        "    write_xlsx(build / 'deviations.xlsx', 'deviations', ['No.', 'a', 'b', 'c'], rows)\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-P", "-c", code], env={**os.environ, "TMPDIR": str(spool)}, stderr=subprocess.PIPE, text=True
    )

    def spooling() -> bool:  # XlsxWriter's row data has reached the disk
        return any(p.stat().st_size > 100_000 for p in tmp_path.glob(".study.*.partial/.deviations.xlsx.*.tmp/*"))

    assert kill_when(proc, spooling), f"the writer ended before the kill: {proc.stderr.read() if proc.stderr else ''}"
    assert list(spool.iterdir()) == []  # nothing in TMPDIR
    assert not out.exists() and [p.name for p in tmp_path.glob(".study.*.partial")]
    with lock_dir(out):  # the next run on the folder
        assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == [".study.lock"]
    assert leftovers(tmp_path) == []
