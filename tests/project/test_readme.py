"""The README's code runs as written: every Python block, and every deltatol command line parses."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import numpy as np
import pytest

from deltatol.cli import build_parser

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"


def fenced_blocks(text: str, language: str) -> list[str]:
    """The bodies of the fenced code blocks of ``language`` in Markdown ``text``, in order."""
    return re.findall(rf"^```{language}\n(.*?)^```", text, re.S | re.M)


def command_lines(text: str) -> list[str]:
    """Every ``deltatol ...`` command of the bash blocks (continuation lines joined, ``&&`` chains split)."""
    lines: list[str] = []
    for block in fenced_blocks(text, "bash"):
        joined = re.sub(r"\\\n\s*", " ", block)
        for line in joined.splitlines():
            lines += [part.strip() for part in line.split("&&") if part.strip().startswith("deltatol ")]
    return lines


def parse_command(line: str) -> None:
    """Parse one command line with the CLI's own parser (nothing runs); fail naming the line."""
    words = shlex.split(line, comments=True)[1:]
    try:
        build_parser().parse_args(words)
    except SystemExit as exc:  # argparse's way of refusing
        pytest.fail(f"the documented command does not parse (exit {exc.code}): {line}")


def run_python_blocks(text: str, where: str) -> dict[str, object]:
    """Run every Python block of ``text`` in order, in one namespace; return the namespace."""
    blocks = fenced_blocks(text, "python")
    assert blocks, f"no Python block in {where}"
    namespace: dict[str, object] = {}
    for number, block in enumerate(blocks, 1):
        exec(compile(block, f"{where} (Python block {number})", "exec"), namespace)
    return namespace


def test_readme_keeps_the_two_commands() -> None:
    text = README.read_text()
    bash = fenced_blocks(text, "bash")
    assert 'pip install -e ".[dev]" && deltatol reproduce --out results' in bash[0]
    assert bash[1].strip() == "python -P -m pytest -q"  # CI runs exactly this
    assert len(text.splitlines()) <= 250


@pytest.mark.slow
def test_readme_python_blocks_run(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)  # the own-robot example reads scripts/my_delta/ from the repository
    namespace = run_python_blocks(README.read_text(), "README.md")
    robot = namespace["robot"]
    assert np.allclose(robot.fk(np.radians([80.0, 80.0, 80.0])), [0, 0, -1.3684066], atol=1e-7)  # type: ignore[attr-defined]
    result = namespace["result"]
    assert result.worst.proven.all()  # type: ignore[attr-defined]
    low = result.probability.p_low  # type: ignore[attr-defined]
    assert np.all((low >= 0) & (low <= result.probability.p_within))  # type: ignore[attr-defined]
    assert sorted(result.contributions.rank) == list(range(1, len(result.spec.tolerances) + 1))  # type: ignore[attr-defined]
    assert 0 < namespace["mine"].parameters["upper_arm_1"] == 0.35  # type: ignore[attr-defined]


def test_readme_commands_parse() -> None:
    lines = command_lines(README.read_text())
    commands = {shlex.split(line, comments=True)[1] for line in lines}
    assert {"reproduce", "check", "info", "analyze", "view"} <= commands
    for line in lines:
        parse_command(line)
