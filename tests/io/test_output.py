"""Output files and folders: whole or absent, locked against a second writer, leftovers cleaned."""

from __future__ import annotations

import fcntl
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from deltatol.io import folders as io_folders
from deltatol.io import output
from deltatol.io.output import OutputError, OutputLockedError, atomic_dir, clean_leftovers, lock_dir


def tree(path: Path) -> dict[str, bytes]:
    """Every file under ``path`` (relative name -> content); hidden names too."""
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


def hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def hold_lock_in_child(path: Path) -> subprocess.Popen[str]:
    """Another process holding ``path``'s lock (until its stdin closes)."""
    code = (
        "import sys\nfrom deltatol.io.output import lock_dir\n"
        f"with lock_dir({str(path)!r}):\n    print('held', flush=True)\n    sys.stdin.read()\n"
    )
    child = subprocess.Popen(
        [sys.executable, "-P", "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
    )
    assert child.stdout is not None and child.stdout.readline().strip() == "held"
    return child


def release(child: subprocess.Popen[str]) -> None:
    assert child.stdin is not None
    child.stdin.close()
    assert child.wait(timeout=30) == 0


def test_a_folder_is_swapped_in_whole_and_an_error_keeps_the_old_one(tmp_path: Path) -> None:
    out = tmp_path / "run"
    with atomic_dir(out) as build:
        assert build.parent == tmp_path and build.name.startswith(".run.") and build.name.endswith(".partial")
        (build / "a.csv").write_text("1\n")
        assert not out.exists()  # nothing shows before the end
    assert tree(out) == {"a.csv": b"1\n"}
    with pytest.raises(RuntimeError), atomic_dir(out) as build:
        (build / "b.csv").write_text("2\n")
        raise RuntimeError("the computation failed")
    assert tree(out) == {"a.csv": b"1\n"} and hidden(tmp_path) == []
    with atomic_dir(out) as build:  # a rerun that writes other files leaves none of the old ones
        (build / "c.csv").write_text("3\n")
    assert tree(out) == {"c.csv": b"3\n"} and hidden(tmp_path) == []


def test_the_swap_without_renameat2(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(io_folders, "_exchange", lambda a, b: False)
    out = tmp_path / "run"
    for text in ("old", "new"):
        with atomic_dir(out) as build:
            (build / "x.txt").write_text(text)
    assert tree(out) == {"x.txt": b"new"} and hidden(tmp_path) == []


def test_a_folder_moved_aside_by_a_kill_is_put_back(tmp_path: Path) -> None:
    """A kill between the two renames of the fallback swap: the next run restores the old folder."""
    aside = tmp_path / ".run.k1q2w3e4.old" / "previous"
    aside.mkdir(parents=True)
    (aside / "summary.json").write_text("{}")
    (tmp_path / ".run.z9x8c7v6.partial").mkdir()  # the new folder, never swapped in
    for made in (aside.parent, aside, tmp_path / ".run.z9x8c7v6.partial"):
        output.mark(made)  # deltatol's own: marked when it made them
    with lock_dir(tmp_path / "run"):
        assert tree(tmp_path / "run") == {"summary.json": b"{}"}
        assert hidden(tmp_path) == [".run.lock"]
    assert hidden(tmp_path) == []


def test_a_second_writer_is_refused_with_the_holders_pid(tmp_path: Path) -> None:
    out = tmp_path / "shared"
    child = hold_lock_in_child(out)
    try:
        with pytest.raises(OutputLockedError) as caught, atomic_dir(out):
            pass
        assert caught.value.pid == child.pid
        message = str(caught.value)
        assert str(out) in message and f"pid {child.pid}" in message
        assert not out.exists()
    finally:
        release(child)
    with atomic_dir(out) as build:  # free again once the holder has ended
        (build / "x").write_text("x")
    assert out.is_dir() and hidden(tmp_path) == []


def test_the_lock_is_reentrant_in_one_process(tmp_path: Path) -> None:
    out = tmp_path / "run"
    with lock_dir(out), lock_dir(out), atomic_dir(out) as build:
        (build / "x").write_text("x")
        assert (tmp_path / ".run.lock").read_text().strip() == str(os.getpid())
    assert hidden(tmp_path) == [] and tree(out) == {"x": b"x"}


def test_leftovers_of_killed_runs_go_and_those_of_live_writers_stay(tmp_path: Path) -> None:
    dead = [".run.a1b2c3d4.partial", ".run.e5f6g7h8.old", ".run.txt.i9j0k1l2.tmp"]
    for name in dead[:2]:
        (tmp_path / name).mkdir()
        (tmp_path / name / "half.csv").write_text("1,2")
    (tmp_path / dead[2]).write_text("half")
    busy = tmp_path / ".notes.txt.q7r8s9t0.tmp"  # a file being written: locked by its writer
    busy.write_text("being written")
    other = hold_lock_in_child(tmp_path / "other")
    (tmp_path / ".other.m3n4o5p6.partial").mkdir()  # another folder's build, its writer alive
    for made in [*dead, busy.name, ".other.m3n4o5p6.partial"]:
        output.mark(tmp_path / made)  # deltatol's own: marked when it made them
    try:
        code = f"import fcntl, os, sys\nfd = os.open({str(busy)!r}, os.O_RDONLY)\n"
        code += "fcntl.flock(fd, fcntl.LOCK_EX)\nprint('held', flush=True)\nsys.stdin.read()\n"
        writer = subprocess.Popen(
            [sys.executable, "-P", "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )
        assert writer.stdout is not None and writer.stdout.readline().strip() == "held"
        removed = clean_leftovers(tmp_path)
        assert sorted(p.name for p in removed) == sorted(dead)
        assert sorted(hidden(tmp_path)) == sorted([".other.lock", ".other.m3n4o5p6.partial", busy.name])
        release(writer)
    finally:
        release(other)
    assert sorted(p.name for p in clean_leftovers(tmp_path)) == sorted([".other.m3n4o5p6.partial", busy.name])
    assert hidden(tmp_path) == []


def test_a_file_being_written_is_locked(tmp_path: Path) -> None:
    with output.atomic_open(tmp_path / "a.txt") as handle:
        handle.write("x")
        (tmp,) = tmp_path.glob(".a.txt.*.tmp")
        fd = os.open(tmp, os.O_RDONLY)
        try:
            with pytest.raises(BlockingIOError):
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        finally:
            os.close(fd)
        assert clean_leftovers(tmp_path) == [] and tmp.exists()
    assert (tmp_path / "a.txt").read_text() == "x" and hidden(tmp_path) == []


def test_a_folder_of_other_files_is_not_replaced(tmp_path: Path) -> None:
    home = tmp_path / "home"
    home.mkdir()
    (home / "thesis.tex").write_text("years of work")
    with pytest.raises(OutputError, match=r"holds files but no summary\.json"), atomic_dir(home, "summary.json"):
        pass
    assert tree(home) == {"thesis.tex": b"years of work"} and hidden(tmp_path) == []
    with pytest.raises(OutputError, match="root"), atomic_dir("/"):
        pass
    (tmp_path / "file").write_text("x")
    with pytest.raises(OutputError, match="not a folder"), atomic_dir(tmp_path / "file"):
        pass


def test_the_current_folder_is_not_replaced(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    here = tmp_path / "run" / "sub"
    here.mkdir(parents=True)
    monkeypatch.chdir(here)
    for out in (".", str(tmp_path / "run")):
        with pytest.raises(OutputError, match="holds the current folder"), atomic_dir(out):
            pass
    assert here.is_dir() and hidden(tmp_path) == [] and hidden(here.parent) == []


def test_xlsx_streams_into_the_folder_not_tmp(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from openpyxl import load_workbook

    spool = tmp_path / "tmpdir"
    spool.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(spool))  # where /tmp files would go
    rows = [[i, i * 0.5, -i / 3.0] for i in range(1, 2001)]
    with atomic_dir(tmp_path / "out") as build:
        output.write_xlsx(build / "t.xlsx", "sheet", ["No.", "a", "b"], rows)
    assert list(spool.iterdir()) == []
    book = load_workbook(tmp_path / "out" / "t.xlsx", read_only=True)  # another library reads it back
    read = [list(r) for r in book["sheet"].iter_rows(values_only=True)]
    assert read[0] == ["No.", "a", "b"] and len(read) == len(rows) + 1
    # XlsxWriter writes 16 significant digits: within half a unit of the 16th digit, 5e-16 relatively
    assert read[1:] == [pytest.approx(r, rel=5e-16, abs=0) for r in rows]
    assert tree(tmp_path / "out").keys() == {"t.xlsx"} and hidden(tmp_path) == []
