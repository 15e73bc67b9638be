"""Output never destroys a user's files (issue 20): what deltatol did not make is never replaced,
rewritten or removed; a symbolic link is never written through; a full disk is one error line.

The mark is read here with ``os.getxattr`` (not with deltatol's own check); file contents are
compared byte for byte with what the test wrote.
"""

from __future__ import annotations

import contextlib
import errno
import os
import shutil
import stat
import subprocess
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

import deltatol
from deltatol.cli import main
from deltatol.cli import process as cli_process
from deltatol.folders import reproduce as report
from deltatol.folders import scenes
from deltatol.io import folders as io_folders
from deltatol.io import output
from deltatol.io.output import OutputError, atomic_dir, clean_leftovers, lock_dir, open_dir, write_text

D = "delta_revolute"
TOL = ["--tol", "upper_arm_?=30um"]
MARK = ("user.deltatol", b"made by deltatol")


def tree(path: Path) -> dict[str, bytes]:
    """Every file under ``path`` (relative name -> content), hidden names too; links as their target's name."""
    found: dict[str, bytes] = {}
    for p in sorted(path.rglob("*")):
        name = str(p.relative_to(path))
        if p.is_symlink():
            found[name] = b"-> " + os.readlink(p).encode()
        elif p.is_file():
            found[name] = p.read_bytes()
    return found


def hidden(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


def marked(path: Path) -> bool:
    try:
        return os.getxattr(path, MARK[0], follow_symlinks=False) == MARK[1]
    except OSError:
        return False


def user_folder(path: Path) -> Path:
    path.mkdir(parents=True)
    (path / "thesis.tex").write_text("years of work")
    return path


@pytest.fixture(scope="module")
def measurements(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Tool positions of an as-built Delta (upper_arm_1 +50 um) at 27 poses, as a measurement file."""
    robot = deltatol.load(D)
    grid = np.radians([[a, b, c] for a in (0, 30, 60) for b in (10, 40, 70) for c in (5, 35, 65)])
    as_built = robot.variant(upper_arm_1=robot.parameters["upper_arm_1"] + 50e-6)
    points = as_built.fk(grid) * 1e3
    path = tmp_path_factory.mktemp("edge_output") / "measured.csv"
    lines = ["motor_1_deg,motor_2_deg,motor_3_deg,x_mm,y_mm,z_mm"]
    lines += [",".join(f"{v:.9f}" for v in (*q, *p)) for q, p in zip(np.degrees(grid), points, strict=True)]
    path.write_text("\n".join(lines) + "\n")
    return path


def command(name: str, measured: Path) -> list[str]:
    """A small run of every command that writes a folder (without --out)."""
    return {
        "variants": ["variants", D, *TOL, "--mode", "corners"],
        "analyze": ["analyze", D, *TOL, "--grid", "3", "--quiet"],
        "allocate": [
            "allocate", D, "--free", "upper_arm_1=5um:50um", "--require", "0.1mm", "--grid", "3", "--quiet",
            "--no-figures",
        ],
        "compensate": ["compensate", D, "--as-built-set", "upper_arm_1=0.4001m", "--grid", "3"],
        "study": ["study", "delta-tolerance", "--grid", "3", "--quiet"],
        "calibrate": ["calibrate", D, "--measurements", str(measured), "--parameters", "upper_arm_1,upper_arm_2"],
        "reproduce": ["reproduce", "--quick", "--quiet", "--no-xlsx"],
    }[name]  # fmt: skip


COMMANDS = ["variants", "analyze", "allocate", "compensate", "study", "calibrate", "reproduce"]


# --------------------------------------------------------------------------- 1. user data lost


@pytest.mark.parametrize("name", COMMANDS)
def test_every_command_refuses_a_folder_it_did_not_make(
    name: str, measurements: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    home = user_folder(tmp_path / "home")
    assert main([*command(name, measurements), "--out", str(home)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("deltatol: error: ") and "Traceback" not in err
    assert str(home) in err and "no mark that deltatol made it" in err and "remove it" in err
    assert tree(home) == {"thesis.tex": b"years of work"} and hidden(tmp_path) == []


@pytest.mark.slow
@pytest.mark.parametrize("name", [c for c in COMMANDS if c != "reproduce"])
def test_every_writer_refuses_it_without_the_clis_early_check(
    name: str, measurements: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """The rule is the writers' (output.atomic_dir), not only the command line's: with the early
    check gone, each command computes and its writer refuses the folder."""
    monkeypatch.setattr(cli_process, "check_paths", lambda args: None)
    home = user_folder(tmp_path / "home")
    assert main([*command(name, measurements), "--out", str(home)]) == 2
    err = capsys.readouterr().err
    assert f"cannot write {home}" in err and "no mark that deltatol made it" in err
    assert tree(home) == {"thesis.tex": b"years of work"} and hidden(tmp_path) == []


@pytest.mark.slow
@pytest.mark.parametrize("name", [c for c in COMMANDS if c != "reproduce"])
def test_every_command_marks_its_folder_and_replaces_it(
    name: str, measurements: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    for _ in range(2):  # the second run replaces the folder the first one made
        assert main([*command(name, measurements), "--out", str(out)]) == 0, capsys.readouterr().err
        assert marked(out) and any(out.iterdir())
        assert hidden(tmp_path) == []
    capsys.readouterr()


def test_an_empty_folder_is_used_and_marked(tmp_path: Path) -> None:
    out = tmp_path / "empty"
    out.mkdir()
    with atomic_dir(out) as build:
        (build / "a.csv").write_text("1\n")
    assert marked(out) and tree(out) == {"a.csv": b"1\n"} and hidden(tmp_path) == []


def test_a_folder_of_another_kind_is_not_replaced(tmp_path: Path) -> None:
    """deltatol's own variants folder (no summary.json) is not replaced by an analysis."""
    out = tmp_path / "variants"
    with atomic_dir(out, "index.csv") as build:
        (build / "index.csv").write_text("variant,file\n")
    with pytest.raises(OutputError, match="a deltatol folder of another kind"), atomic_dir(out, "summary.json"):
        pass
    assert tree(out) == {"index.csv": b"variant,file\n"}


def test_reproduce_refuses_a_users_report_files(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    ran: list[Path] = []

    def studies(out: Path, *args: object) -> Path:  # stands in for the studies (minutes)
        ran.append(out)
        return out / "index.html"

    monkeypatch.setattr(report, "_reproduce", studies)
    users = tmp_path / "mine"
    users.mkdir()
    (users / "index.html").write_text("<html>my page</html>")
    (users / "report.md").write_text("# my report")
    with pytest.raises(OutputError, match="no mark that deltatol made it"):
        report.reproduce(users, progress=False)
    assert tree(users) == {"index.html": b"<html>my page</html>", "report.md": b"# my report"}
    # deltatol's own results folder, into which a user's file was put: refused before any study runs
    results = tmp_path / "results"
    report.reproduce(results, progress=False)
    assert marked(results) and ran == [results]
    (results / "report.md").write_text("# my notes")
    with pytest.raises(OutputError, match=r"report\.md: it is a file that deltatol did not write"):
        report.reproduce(results, progress=False)
    assert ran == [results] and (results / "report.md").read_text() == "# my notes"
    assert hidden(tmp_path) == []


def scene_html(path: Path) -> int:
    return main(["view", D, "--html", str(path)])


def test_view_html_replaces_only_its_own_page(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    page = tmp_path / "scene.html"
    page.write_text("<html>a user's page</html>")
    assert scene_html(page) == 2
    assert "did not write" in capsys.readouterr().err and page.read_text() == "<html>a user's page</html>"
    page.unlink()
    assert scene_html(page) == 0 and marked(page)
    assert scene_html(page) == 0  # its own page: replaced
    copy = tmp_path / "copy.html"
    shutil.copyfile(page, copy)  # a copy that kept no attributes: the page's generator tag still names deltatol
    assert not marked(copy)
    assert scene_html(copy) == 0
    assert hidden(tmp_path) == []


def test_view_html_never_writes_a_link_a_device_a_fifo_or_a_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    theirs = tmp_path / "theirs.html"
    theirs.write_text("keep")
    link = tmp_path / "link.html"
    link.symlink_to(theirs)
    fifo = tmp_path / "pipe.html"
    os.mkfifo(fifo)
    for path, named in ((link, "symbolic link"), (fifo, "FIFO"), (Path("/dev/null"), "device")):
        assert scene_html(path) == 2  # a FIFO is refused, not opened (opening one would block)
        err = capsys.readouterr().err
        assert str(path) in err and named in err and "Traceback" not in err
    assert theirs.read_text() == "keep" and link.is_symlink() and stat.S_ISFIFO(os.lstat(fifo).st_mode)
    # a link to one of deltatol's own pages is not followed either, and a page is not written into a link
    assert scene_html(tmp_path / "own.html") == 0
    link.unlink()
    link.symlink_to(tmp_path / "own.html")
    scene = scenes.robot_scene(D, serve=False)
    try:
        with pytest.raises(OutputError, match="symbolic link"):
            scene.save_html(link)
    finally:
        scene.close()
    assert link.is_symlink() and sorted(hidden(tmp_path)) == []


def test_a_file_is_written_only_over_its_own(tmp_path: Path) -> None:
    mine = tmp_path / "notes.csv"
    mine.write_text("mine")
    with pytest.raises(OutputError, match="did not write"):
        write_text(mine, "x")
    assert mine.read_text() == "mine" and hidden(tmp_path) == []
    ours = write_text(tmp_path / "ours.csv", "1")
    assert marked(ours)
    write_text(ours, "2")
    assert ours.read_text() == "2"


# --------------------------------------------------------------------------- 2. locks and leftovers


def test_a_link_at_the_locks_name_is_not_followed(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    (tmp_path / ".out.lock").symlink_to(victim)
    with pytest.raises(OutputError, match=r"\.out\.lock is a symbolic link"), lock_dir(tmp_path / "out"):
        pass
    assert main(["analyze", D, *TOL, "--grid", "3", "--quiet", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert ".out.lock is a symbolic link" in err and "Traceback" not in err
    assert victim.read_text() == "precious" and (tmp_path / ".out.lock").is_symlink()
    assert not (tmp_path / "out").exists()


def test_a_lock_that_is_not_deltatols_is_refused(tmp_path: Path) -> None:
    victim = tmp_path / "victim.txt"
    victim.write_text("precious")
    cases = {
        "fifo": (lambda p: os.mkfifo(p), "FIFO"),
        "folder": (lambda p: p.mkdir(), "folder"),
        "hardlink": (lambda p: os.link(victim, p), "other names"),
        "text": (lambda p: p.write_text("a user's file\n"), "did not write"),
    }
    for name, (make, named) in cases.items():
        lock = tmp_path / f".{name}.lock"
        make(lock)
        with pytest.raises(OutputError, match=named), lock_dir(tmp_path / name):  # no hang on the FIFO
            pass
        assert os.path.lexists(lock)
    assert victim.read_text() == "precious" and (tmp_path / ".text.lock").read_text() == "a user's file\n"
    # a lock a kill left behind (a pid, deltatol's) is taken
    (tmp_path / ".run.lock").write_text("12345\n")
    with lock_dir(tmp_path / "run"):
        assert (tmp_path / ".run.lock").read_text().strip() == str(os.getpid())
    assert not (tmp_path / ".run.lock").exists()


def test_names_like_leftovers_are_removed_only_if_deltatol_made_them(tmp_path: Path) -> None:
    victim = tmp_path / "victim"
    user_folder(victim)
    (tmp_path / ".run.a1.partial").mkdir()
    (tmp_path / ".run.a1.partial" / "data.csv").write_text("a user's")
    (tmp_path / ".run.b2.old").mkdir()
    (tmp_path / ".run.b2.old" / "previous").mkdir()
    (tmp_path / ".run.c3.tmp").write_text("a user's")
    (tmp_path / ".run.d4.partial").symlink_to(victim)
    (tmp_path / ".run.e5.tmp").symlink_to(victim / "thesis.tex")
    os.mkfifo(tmp_path / ".run.f6.tmp")
    made = tmp_path / ".run.g7.partial"  # deltatol's: goes
    made.mkdir()
    output.mark(made)
    before = tree(tmp_path)
    with atomic_dir(tmp_path / "run") as build:
        (build / "x").write_text("x")
    after = tree(tmp_path)
    assert not made.exists() and marked(tmp_path / "run")
    del after["run/x"]
    assert after == before and not (tmp_path / "run" / "thesis.tex").exists()
    assert tree(victim) == {"thesis.tex": b"years of work"}
    assert clean_leftovers(tmp_path) == []  # the cleanup over every name leaves them too


def test_a_link_in_a_folder_moved_aside_is_not_put_back_or_followed(tmp_path: Path) -> None:
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    output.mark(elsewhere)
    (elsewhere / "summary.json").write_text("{}")
    aside = tmp_path / ".run.k1.old"
    aside.mkdir()
    output.mark(aside)
    (aside / "previous").symlink_to(elsewhere)
    with lock_dir(tmp_path / "run"):
        assert not os.path.lexists(tmp_path / "run")
    # the folder aside is deltatol's and goes; the link in it goes, not what it points to
    assert not os.path.lexists(aside) and tree(elsewhere) == {"summary.json": b"{}"}


def test_without_user_attributes_a_folder_carries_a_mark_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A file system that keeps no user attributes: the folder's mark is a ``.deltatol`` file."""

    def unsupported(*args: object, **kwargs: object) -> None:
        raise OSError(errno.ENOTSUP, os.strerror(errno.ENOTSUP))

    monkeypatch.setattr(os, "setxattr", unsupported)
    monkeypatch.setattr(os, "getxattr", unsupported)
    out = tmp_path / "run"
    for text in ("old", "new"):
        with atomic_dir(out) as build:
            (build / "x.txt").write_text(text)
        assert (out / "x.txt").read_text() == text and (out / ".deltatol").is_file()
    write_text(out / "page.csv", "1")
    write_text(out / "page.csv", "2")  # in a folder of deltatol's: its file
    home = user_folder(tmp_path / "home")
    with pytest.raises(OutputError, match="no mark"), atomic_dir(home):
        pass
    assert hidden(tmp_path) == []


# --------------------------------------------------------------------------- 3. leak


def test_an_output_that_is_a_link_is_refused_and_nothing_is_left(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    real = tmp_path / "real"
    with atomic_dir(real) as build:  # even a folder of deltatol's is not replaced through a link
        (build / "summary.json").write_text("{}")
    link = tmp_path / "link"
    link.symlink_to(real)
    before = tree(tmp_path)
    assert main(["analyze", D, *TOL, "--grid", "3", "--quiet", "--out", str(link)]) == 2
    err = capsys.readouterr().err
    assert str(link) in err and "symbolic link" in err
    with pytest.raises(OutputError, match="symbolic link"), atomic_dir(link, "summary.json"):
        pass
    with pytest.raises(OutputError, match="symbolic link"):
        open_dir(link)
    assert tree(tmp_path) == before and hidden(tmp_path) == [] and link.is_symlink()


# --------------------------------------------------------------------------- 4. full disk


@contextlib.contextmanager
def failing_writes(monkeypatch: pytest.MonkeyPatch, code: int) -> Iterator[None]:
    """Every write to a file that deltatol's output module opens fails with ``code``, as the OS would."""
    real = os.fdopen

    def fdopen(fd: int, *args: object, **kwargs: object) -> object:
        handle = real(fd, *args, **kwargs)  # type: ignore[call-overload]

        def write(data: object) -> int:
            raise OSError(code, os.strerror(code))

        handle.write = write
        return handle

    with monkeypatch.context() as patch:
        patch.setattr(os, "fdopen", fdopen)
        yield


@pytest.mark.slow
@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EDQUOT, errno.EIO])
def test_a_failed_write_is_one_error_and_the_old_output_stays(
    code: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "analysis"
    argv = ["analyze", D, *TOL, "--grid", "3", "--quiet", "--out", str(out)]
    assert main(argv) == 0
    before = tree(out)
    capsys.readouterr()
    with failing_writes(monkeypatch, code):
        assert main(argv) == 2
        page = tmp_path / "scene.html"
        assert scene_html(page) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("deltatol: error: ") == 2
    assert f"cannot write {out}" in err and f"cannot write {page}" in err and os.strerror(code) in err
    assert tree(out) == before and not page.exists() and hidden(tmp_path) == []


def test_a_lock_that_cannot_be_written_is_one_error(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = os.write
    pid = f"{os.getpid()}\n".encode()

    def write(fd: int, data: bytes) -> int:
        if data == pid:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return real(fd, data)

    monkeypatch.setattr(os, "write", write)
    with pytest.raises(OutputError, match=r"cannot write its lock .*No space left on device"), lock_dir(tmp_path / "x"):
        pass
    monkeypatch.undo()
    assert hidden(tmp_path) == [] and not (tmp_path / "x").exists()


@pytest.fixture
def tiny_disk(tmp_path: Path) -> Iterator[Path]:
    """A 4 MB tmpfs (skipped where it cannot be mounted): room for one analysis, then filled."""
    disk = tmp_path / "disk"
    disk.mkdir()
    done = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=4m", "tmpfs", str(disk)], capture_output=True)
    if done.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {done.stderr.decode().strip()}")
    try:
        yield disk
    finally:
        subprocess.run(["umount", "-l", str(disk)], check=False)


def fill(disk: Path, leave: int) -> None:
    """Fill ``disk`` up to ``leave`` bytes of free space."""
    with open(disk / "filler", "wb") as handle:
        while True:
            free = os.statvfs(disk).f_bavail * os.statvfs(disk).f_frsize
            if free <= leave:
                return
            try:
                handle.write(b"\0" * min(4096, free - leave))
                handle.flush()
            except OSError:
                return


@pytest.mark.slow
def test_a_full_disk_for_real(tiny_disk: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tiny_disk / "analysis"
    argv = ["analyze", D, *TOL, "--grid", "3", "--quiet", "--out", str(out)]
    assert main(argv) == 0, capsys.readouterr().err
    before = tree(out)
    fill(tiny_disk, 0)
    capsys.readouterr()
    assert main(argv) == 2  # the lock or a report file: no space
    assert scene_html(tiny_disk / "scene.html") == 2  # a page of ~1 MB on a full disk
    (tiny_disk / "lockless").mkdir()
    assert main([*argv[:-1], str(tiny_disk / "lockless" / "x")]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.count("deltatol: error: ") == 3
    assert err.count("No space left on device") == 3
    assert tree(out) == before
    assert hidden(tiny_disk) == [] and not (tiny_disk / "scene.html").exists()


def test_reproduce_writes_into_the_current_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A folder written into (not replaced) may be the current one: empty, it is adopted and marked."""
    monkeypatch.setattr(report, "_reproduce", lambda out, *args: out / "index.html")
    here = tmp_path / "here"
    here.mkdir()
    monkeypatch.chdir(here)
    assert report.reproduce(".", progress=False) == here / "index.html"
    assert marked(here) and hidden(tmp_path) == []


# ----------------------------------------------------------------- 4. a user's file inside a folder of deltatol's


@pytest.mark.slow
@pytest.mark.parametrize("name", ["analyze", "variants"])
def test_a_users_file_saved_into_an_output_folder_is_not_removed_by_a_rerun(
    name: str, measurements: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Nothing deltatol did not make is removed: a rerun refuses the folder and names the file."""
    out = tmp_path / "out"
    argv = [*command(name, measurements), "--out", str(out)]
    assert main(argv) == 0, capsys.readouterr().err
    (out / "notes.txt").write_text("my notes")
    before = tree(out)
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "deltatol: error:" in err and "notes.txt" in err and "did not write" in err and "move them" in err
    assert tree(out) == before and hidden(tmp_path) == []
    (out / "notes.txt").unlink()  # moved out: the folder is deltatol's alone again, and replaced
    assert main(argv) == 0, capsys.readouterr().err


def test_a_foreign_entry_anywhere_in_the_folder_is_named_and_kept(tmp_path: Path) -> None:
    out = tmp_path / "run"
    with atomic_dir(out, "summary.json") as build:
        (build / "summary.json").write_text("{}")
        (build / "figures").mkdir()
        (build / "figures" / "a.png").write_bytes(b"png")
    with atomic_dir(out, "summary.json") as build:  # deltatol's alone: replaced
        (build / "summary.json").write_text('{"run": 2}')
        (build / "figures").mkdir()
        (build / "figures" / "a.png").write_bytes(b"png")
    (out / "figures" / "mine.png").write_bytes(b"a user's figure")  # deep inside
    (out / "drafts").mkdir()  # a user's folder: named once, not entered
    for i in range(7):
        (out / "drafts" / f"d{i}.txt").write_text("draft")
    before = tree(out)
    with pytest.raises(OutputError) as caught, atomic_dir(out, "summary.json"):
        pass
    text = str(caught.value)
    assert str(out) in text and "drafts" in text and "figures/mine.png" in text and "d0.txt" not in text
    assert tree(out) == before and hidden(tmp_path) == []


def test_a_file_of_deltatols_rewritten_by_a_user_is_theirs(tmp_path: Path) -> None:
    """An editor that saves a new file in the old one's place: the new file carries no mark."""
    out = tmp_path / "run"
    with atomic_dir(out) as build:
        (build / "summary.json").write_text("{}")
    (out / "edited.json").write_text('{"mine": 1}')
    os.replace(out / "edited.json", out / "summary.json")
    with pytest.raises(OutputError, match=r"summary\.json"), atomic_dir(out):
        pass
    assert tree(out) == {"summary.json": b'{"mine": 1}'}


def test_a_link_saved_into_an_output_folder_is_foreign(tmp_path: Path) -> None:
    out = tmp_path / "run"
    with atomic_dir(out) as build:
        (build / "a.csv").write_text("1\n")
    (out / "link").symlink_to(tmp_path)
    with pytest.raises(OutputError, match="link"), atomic_dir(out):
        pass
    assert (out / "link").is_symlink()


def test_without_user_attributes_the_mark_file_lists_the_folder(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def unsupported(*args: object, **kwargs: object) -> None:
        raise OSError(errno.ENOTSUP, os.strerror(errno.ENOTSUP))

    monkeypatch.setattr(os, "setxattr", unsupported)
    monkeypatch.setattr(os, "getxattr", unsupported)
    out = tmp_path / "run"
    for _ in range(2):  # deltatol's alone: replaced
        with atomic_dir(out) as build:
            (build / "x.txt").write_text("x")
            (build / "sub").mkdir()
            (build / "sub" / "y.txt").write_text("y")
    (out / "sub" / "notes.txt").write_text("mine")
    with pytest.raises(OutputError, match=r"sub/notes\.txt"), atomic_dir(out):
        pass
    (out / "sub" / "notes.txt").unlink()
    (out / ".deltatol").write_text("made by deltatol\n")  # an older deltatol's mark: no list
    with pytest.raises(OutputError, match="older deltatol"), atomic_dir(out):
        pass
    assert tree(out) == {".deltatol": b"made by deltatol\n", "x.txt": b"x", "sub/y.txt": b"y"}


# --------------------------------------------------------------------------- 5. standard JSON


def test_every_json_file_is_standard_json(tmp_path: Path) -> None:
    """A number that is not finite is null (bare NaN / Infinity is not JSON), numpy values included."""
    import json

    data = {
        "nan": float("nan"),
        "inf": [1.5, float("inf"), -float("inf")],
        "np": np.float32("nan"),
        "array": np.array([[1.0, np.nan], [2.0, 3.0]]),
        "nested": ({"k": np.float64("inf"), "i": np.int64(3), "b": np.bool_(True)},),
        "text": "NaN",
    }
    path = output.write_json(tmp_path / "s.json", data)

    def refuse(constant: str) -> None:
        raise AssertionError(f"{constant} is not JSON")

    assert json.loads(path.read_text(), parse_constant=refuse) == {
        "nan": None,
        "inf": [1.5, None, None],
        "np": None,
        "array": [[1.0, None], [2.0, 3.0]],
        "nested": [{"k": None, "i": 3, "b": True}],
        "text": "NaN",
    }
    assert marked(path)


def test_no_json_is_written_past_the_one_writer() -> None:
    """Every JSON file goes through output.write_json: no module of deltatol but io/files.py calls json.dump
    (json.dumps for a quoted label in a message or a TOML line is not a file)."""
    import re

    root = Path(deltatol.__file__).parent
    found = []
    for source in sorted(root.rglob("*.py")):
        for number, line in enumerate(source.read_text().splitlines(), 1):
            if re.search(r"json\.dump\(|json\.dumps\((?!key\)|tol\.)", line) and source != root / "io" / "files.py":
                found.append(f"{source.relative_to(root)}:{number}: {line.strip()}")
    assert found == []


# --------------------------------------------------------------------------- 6. a folder that cannot be replaced


@pytest.mark.parametrize("step", [0, 1], ids=["moving-the-old-aside", "moving-the-new-in"])
def test_a_folder_that_cannot_be_moved_is_one_error_and_nothing_is_left(
    step: int, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Either move of the swap refused (an immutable folder: EPERM): the old folder whole in its
    place, no .old or .partial beside it, one OutputError naming the folder and the cause."""
    out = tmp_path / "run"
    with atomic_dir(out) as build:
        (build / "a.csv").write_text("old\n")
    before = tree(out)
    real = os.replace
    moves: list[int] = []

    def refusing(src: object, dst: object) -> None:
        moves.append(1)
        if len(moves) == step + 1:
            raise PermissionError(errno.EPERM, os.strerror(errno.EPERM), str(src))
        real(src, dst)  # type: ignore[arg-type]

    monkeypatch.setattr(io_folders, "_exchange", lambda a, b: False)  # the swap in three moves
    with pytest.raises(OutputError) as caught, atomic_dir(out) as build:
        (build / "a.csv").write_text("new\n")
        monkeypatch.setattr(os, "replace", refusing)  # after the files of the build are written
    monkeypatch.setattr(os, "replace", real)
    assert str(out) in str(caught.value) and "Operation not permitted" in str(caught.value)
    assert tree(out) == before and hidden(tmp_path) == []


def test_an_immutable_folder_for_real(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "v"
    argv = ["variants", D, *TOL, "--mode", "corners", "--out", str(out)]
    assert main(argv) == 0, capsys.readouterr().err
    before = tree(out)
    if subprocess.run(["chattr", "+i", str(out)], capture_output=True).returncode != 0:
        pytest.skip("chattr +i is not available here")
    try:
        capsys.readouterr()
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert f"cannot write {out}" in err and "Traceback" not in err
        assert tree(out) == before and hidden(tmp_path) == []
    finally:
        subprocess.run(["chattr", "-i", str(out)], check=True)


@pytest.mark.parametrize(
    "argv",
    [
        ["view", D, "--html", ""],
        ["view", D, "--html", "  "],
        ["analyze", D, *TOL, "--out", ""],
        ["reproduce", "--out", " "],
    ],
    ids=["html-empty", "html-blank", "out-empty", "out-blank"],
)
def test_an_empty_output_path_is_refused(
    argv: list[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """'' is no file name: refused before any work (view --html '' started a live server)."""
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("deltatol: error: ") and "an empty path" in err and "--" in err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.slow
@pytest.mark.parametrize("option", ["--out", "--html"])
def test_a_name_too_long_for_the_siblings_is_refused_and_nothing_is_left(
    tmp_path: Path, option: str, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A name that fits the file system (255 bytes) but not with the hidden siblings deltatol
    writes beside it (``.NAME.XXXXXXXX.partial``) is one error line, before any work (it was
    ENAMETOOLONG from the lock's creation); a name 18 bytes shorter works."""
    monkeypatch.chdir(tmp_path)
    longest = os.pathconf(tmp_path, "PC_NAME_MAX")
    name = "x" * (longest - 15)
    argv = (
        ["view", "delta_revolute", "--html", name]
        if option == "--html"
        else ["analyze", "delta_revolute", "--grid", "3", *TOL, "--out", name, "--quiet"]
    )
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("deltatol: error:") and "\n" not in err and f"at most {longest - 18} bytes" in err
    assert os.listdir(tmp_path) == []
    if option == "--out":
        assert main([*argv[:-2], "x" * (longest - 18), "--quiet"]) == 0


def test_a_csv_cell_without_a_value_is_empty(tmp_path: Path) -> None:
    """NaN and infinities (poses not solved, whose row says why) are written as empty cells, not
    as 'nan', which no CSV reader of deltatol's (nor a spreadsheet) takes for a number."""
    path = output.write_csv(
        tmp_path / "t.csv",
        ["a", "b", "c", "status"],
        [[1.5, float("nan"), np.float32("inf"), "not solved"], [np.float64("-inf"), 2, np.float64(0.25), "ok"]],
    )
    assert path.read_text().splitlines() == ["a,b,c,status", "1.5,,,not solved", ",2,0.25,ok"]
