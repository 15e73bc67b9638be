"""The robot options every command that reads a robot takes: ``--arg NAME:=VALUE``, ``--base``,
``--srdf`` / ``--group``; bad values are one ``deltatol: error:`` line naming them, never a
traceback. In-process through ``deltatol.cli.main``; one through ``python -P -m deltatol``."""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
from pathlib import Path

import pytest

from deltatol.cli import main
from deltatol.cli.parser import build_parser

NS = "http://www.ros.org/wiki/xacro"
ARM = f"""<?xml version="1.0"?>
<robot name="arm" xmlns:xacro="{NS}">
  <xacro:arg name="model" default="small"/>
  <xacro:arg name="dof" default="2"/>
  <xacro:property name="reach" value="0.3"/>
  <xacro:if value="${{'$(arg model)' == 'big'}}"><xacro:property name="reach" value="0.5"/></xacro:if>
  <link name="world"/><link name="base_link"/><link name="l1"/><link name="tool0"/>
  <joint name="slide" type="prismatic"><parent link="world"/><child link="base_link"/>
    <axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="0" velocity="1"/></joint>
  <joint name="j1" type="revolute"><parent link="base_link"/><child link="l1"/>
    <origin xyz="0 0 0.1"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="tool0"/>
    <origin xyz="${{reach}} 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint>
</robot>
"""
SRDF = '<robot name="arm"><group name="arm"><chain base_link="base_link" tip_link="tool0"/></group></robot>'


@pytest.fixture
def files(tmp_path: Path) -> Path:
    (tmp_path / "arm.urdf.xacro").write_text(ARM)
    (tmp_path / "arm.srdf").write_text(SRDF)
    (tmp_path / "plain.urdf").write_text(ARM.replace(f' xmlns:xacro="{NS}"', "").split("<xacro:arg")[0] + "</robot>")
    os.mkfifo(tmp_path / "pipe.srdf")
    return tmp_path


def _commands_reading_a_robot() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    # ``study`` takes a bundled study robot by name only (choices), no description
    return {
        name: p for name, p in sub.choices.items() if any(a.dest == "robot" and a.choices is None for a in p._actions)
    }


def test_every_command_that_reads_a_robot_takes_the_robot_options() -> None:
    commands = _commands_reading_a_robot()
    assert {"info", "analyze", "view", "calibrate", "compensate", "variants", "allocate"} <= set(commands)
    for name, parser in commands.items():
        options = {o for a in parser._actions for o in a.option_strings}
        assert {"--arg", "--base", "--srdf", "--group"} <= options, name
        assert "NAME:=VALUE" in parser.format_help(), name


def test_info_shows_the_arguments_and_the_cut(files: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert (
        main(["info", str(files / "arm.urdf.xacro"), "--arg", "model:=big", "--arg", "dof:=3", "--base", "base_link"])
        == 0
    )
    out = capsys.readouterr().out
    assert "xacro arguments: dof:=3 model:=big" in out
    assert "base: base_link (joints cut away: slide)" in out
    assert "actuated joints: j1, j2" in out
    assert "j2.x" in out and "500.0000 mm" in out  # the big model's reach, a joint-origin parameter
    assert main(["info", str(files / "arm.urdf.xacro"), "--srdf", str(files / "arm.srdf"), "--group", "arm"]) == 0
    out = capsys.readouterr().out
    assert "actuated joints: j1, j2" in out and "base: base_link" in out


@pytest.mark.parametrize(
    ("argv", "named"),
    [
        (["{x}", "--arg", "model=big"], "write NAME:=VALUE (xacro's syntax)"),
        (["{x}", "--arg", ":=big"], "write NAME:=VALUE"),
        (["{x}", "--arg", ""], "write NAME:=VALUE"),
        (["{x}", "--arg", "model:=big", "--arg", "model:=small"], "'model' is given twice"),
        (["{x}", "--arg", "modle:=big"], "declares no argument 'modle'; its arguments are dof, model"),
        (["{x}", "--arg", "model:=" + "x" * 5000], "longer than 4096 characters"),
        (["{u}", "--arg", "model:=big"], "plain.urdf is a plain URDF: it takes no xacro arguments"),
        (
            ["{x}", "--set", "dof=3m"],
            "'dof' is an argument of the xacro arm.urdf.xacro, not a parameter: give it with --arg",
        ),
        (["{x}", "--set", "model:=big"], "NAME:=VALUE is for xacro arguments (--arg)"),
        (["{x}", "--base", "bse_link"], "no link 'bse_link' to cut the model at (--base); close matches: base_link"),
        (["{x}", "--base", ""], "an empty name names nothing"),
        (["{x}", "--srdf", "{d}/arm.srdf"], "give --group NAME too"),
        (["{x}", "--group", "arm"], "give --srdf FILE too"),
        (["{x}", "--srdf", "{d}/arm.srdf", "--group", "leg"], "no group 'leg'; its groups are arm"),
        (["{x}", "--srdf", "{d}/pipe.srdf", "--group", "arm"], "pipe.srdf"),
        (["{x}", "--srdf", "{d}/none.srdf", "--group", "arm"], "none.srdf"),
        (["{x}", "--srdf", "{d}", "--group", "arm"], "SRDF file"),
        (
            ["{x}", "--srdf", "{d}/arm.srdf", "--group", "arm", "--tool", "l1x"],
            "not a link on the chain of group 'arm'",
        ),
        (["no_pkg/urdf/arm.urdf"], "ROS package 'no_pkg' not found"),
        (["package://no_pkg/urdf/arm.urdf"], "ROS package 'no_pkg' not found"),
    ],
)
def test_bad_robot_options_are_one_error_line(
    files: Path, capsys: pytest.CaptureFixture[str], argv: list[str], named: str
) -> None:
    args = [a.format(x=files / "arm.urdf.xacro", u=files / "plain.urdf", d=files) for a in argv]
    code = main(["info", *args])
    captured = capsys.readouterr()
    assert code == 2, captured.out + captured.err
    assert "Traceback" not in captured.err
    assert "deltatol: error: " in captured.err and named in captured.err, captured.err


def test_an_undecodable_argument_as_a_user_runs_it(files: Path) -> None:
    """Bytes that are not UTF-8 on the command line (Python passes them as surrogates)."""
    argv = [b"info", os.fsencode(files / "arm.urdf.xacro"), b"--arg", b"model:=\xff\xfe"]
    done = subprocess.run([sys.executable, "-P", "-m", "deltatol", *argv], capture_output=True, timeout=120, cwd=files)
    err = done.stderr.decode("utf-8", "replace")
    assert done.returncode == 2 and "Traceback" not in err and "not valid UTF-8" in err, err
