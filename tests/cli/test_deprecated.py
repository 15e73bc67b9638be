"""The old spellings of options, kept for one release: each still works, prints one
``deltatol: warning: OLD is deprecated; use NEW`` line however often it is given, and means
what the new spelling means."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from deltatol.cli import build_parser, main

D = "delta_revolute"
TOL = ["--tol", "upper_arm_?=30um"]
FREE_TOML = '[free]\n"upper_arm_?" = "5um:100um"\n'

#: (old command line, the same with the new spellings, the warning)
ALIASES = [
    (
        ["variants", D, *TOL, "--mode", "monte-carlo", "--n", "3", "--out", "o"],
        ["variants", D, *TOL, "--mode", "monte-carlo", "--count", "3", "--out", "o"],
        "--n is deprecated; use --count",
    ),
    (
        ["study", "serial-links", "--robot", "kuka_kr6", "--out", "o"],
        ["study", "serial-links", "kuka_kr6", "--out", "o"],
        "--robot is deprecated; use the positional ROBOT",
    ),
    (
        ["study", "serial-links", "kuka_kr6", "--samples", "11", "--out", "o"],
        ["study", "serial-links", "kuka_kr6", "--link-samples", "11", "--out", "o"],
        "--samples is deprecated; use --link-samples",
    ),
    (
        ["allocate", D, "--tol-file", "free.toml", "--require", "0.1mm", "--out", "o"],
        ["allocate", D, "--free-file", "free.toml", "--require", "0.1mm", "--out", "o"],
        "--tol-file is deprecated; use --free-file",
    ),
]


def _parsed(argv: list[str]) -> dict[str, object]:
    found = vars(build_parser().parse_args(argv))
    found.pop("deprecated_warned", None)
    if found.get("robot_option") is not None:  # study: the old --robot, taken as ROBOT when it runs
        found["robot"] = found.pop("robot_option")
    return found


@pytest.mark.parametrize(("old", "new", "warning"), ALIASES, ids=[a[2].split()[0] for a in ALIASES])
def test_an_old_spelling_means_the_new_one_and_warns_once(
    old: list[str], new: list[str], warning: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert _parsed(old) == _parsed(new)
    assert capsys.readouterr().err == f"deltatol: warning: {warning}\n"
    flag = warning.split()[0]
    value = old[old.index(flag) + 1]
    _parsed([*old, flag, value])  # given twice: still one line
    assert capsys.readouterr().err.count("is deprecated") == 1
    _parsed(new)
    assert capsys.readouterr().err == ""


@pytest.mark.slow
def test_variants_n_writes_what_count_writes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    common = ["variants", D, *TOL, "--mode", "monte-carlo", "--seed", "3", "--quiet"]
    assert main([*common, "--n", "3", "--out", str(tmp_path / "old")]) == 0
    assert capsys.readouterr().err == "deltatol: warning: --n is deprecated; use --count\n"
    assert main([*common, "--count", "3", "--out", str(tmp_path / "new")]) == 0
    assert capsys.readouterr().err == ""
    old, new = sorted((tmp_path / "old").iterdir()), sorted((tmp_path / "new").iterdir())
    assert [p.name for p in old] == [p.name for p in new] and len(old) > 3
    for a, b in zip(old, new, strict=True):
        if a.is_file() and not a.name.startswith("."):
            assert a.read_bytes() == b.read_bytes(), a.name


@pytest.mark.slow
def test_study_robot_refuses_what_robot_refuses(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = str(tmp_path / "o")
    assert main(["study", "serial-links", "--robot", D, "--out", out]) == 2
    old = capsys.readouterr().err.splitlines()
    assert main(["study", "serial-links", D, "--out", out]) == 2
    new = capsys.readouterr().err.splitlines()
    assert old == ["deltatol: warning: --robot is deprecated; use the positional ROBOT", *new]
    assert len(new) == 1 and "'delta_revolute'" in new[0]
    assert main(["study", "serial-links", "kuka_kr6", "--robot", "abb_irb2600", "--out", out]) == 2
    assert "two robots" in capsys.readouterr().err


@pytest.mark.slow
def test_allocate_tol_file_reads_the_free_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "free.toml").write_text(FREE_TOML)
    common = ["allocate", D, "--require", "0.5mm", "--grid", "2", "--no-figures", "--quiet", "--in-process"]
    assert main([*common, "--tol-file", str(tmp_path / "free.toml"), "--out", str(tmp_path / "old")]) == 0
    old = capsys.readouterr()
    assert old.err == "deltatol: warning: --tol-file is deprecated; use --free-file\n"
    assert main([*common, "--free-file", str(tmp_path / "free.toml"), "--out", str(tmp_path / "new")]) == 0
    new = capsys.readouterr()
    assert new.err == ""
    assert old.out.replace("old", "new") == new.out
    table = "allocation.csv"
    assert (tmp_path / "old" / table).read_bytes() == (tmp_path / "new" / table).read_bytes()


def test_every_command_takes_quiet() -> None:
    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    assert len(commands) == 10
    for name, sub in commands.items():
        assert any("--quiet" in a.option_strings for a in sub._actions), name
        for action in sub._actions:
            assert action.help, (name, action.dest)
