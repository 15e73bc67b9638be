"""The documentation site builds with ``mkdocs build --strict``, its pages exist, its CLI reference
lists every sub-command and option of the parser, and its code runs as written."""

from __future__ import annotations

import argparse
import html
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from test_readme import command_lines, parse_command, run_python_blocks

from deltatol.cli import build_parser

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
PAGES = [
    "index",
    "tutorial",
    "own-robot",
    "tolerance-files",
    "methods",
    "studies",
    "limits",
    "security",
    "speed",
    "api",
    "cli",
]

pytestmark = pytest.mark.skipif(
    not (DOCS.is_dir() and (ROOT / "mkdocs.yml").is_file()), reason="no docs/ beside the tests (an installed run)"
)


def subcommands() -> dict[str, argparse.ArgumentParser]:
    """Every sub-command of ``build_parser()`` by name."""
    parser = build_parser()
    found: dict[str, argparse.ArgumentParser] = {}
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            found.update(action.choices)
    return found


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("site")
    done = subprocess.run(
        [sys.executable, "-P", "-m", "mkdocs", "build", "--strict", "-f", "mkdocs.yml", "-d", str(out)],
        cwd=ROOT,
        env={**os.environ, "NO_MKDOCS_2_WARNING": "1"},  # Material's notice about a future MkDocs
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return out


def page_text(site: Path, name: str) -> str:
    path = site / "index.html" if name == "index" else site / name / "index.html"
    return html.unescape(re.sub(r"<[^>]+>", "", path.read_text()))


@pytest.mark.slow
def test_every_page_is_built(site: Path) -> None:
    for name in PAGES:
        assert (DOCS / f"{name}.md").is_file(), name
        assert len(page_text(site, name)) > 1000, name
    assert not (site / "hooks").exists()  # the hook is code, not a page


@pytest.mark.slow
def test_cli_page_lists_every_subcommand_and_option(site: Path) -> None:
    text = page_text(site, "cli")
    commands = subcommands()
    assert len(commands) >= 10
    for name, sub in commands.items():
        assert f"deltatol {name}" in text, name
        for action in sub._actions:
            for option in action.option_strings:
                assert option in text, (name, option)


@pytest.mark.slow
def test_api_page_documents_the_public_api(site: Path) -> None:
    text = page_text(site, "api")
    for name in ("load", "analyze", "allocate", "compensate", "identify", "joint_grid", "ToleranceSpec"):
        assert f"deltatol.{name}" in text, name
    for field in ("worst", "moments", "probability", "contributions", "p_low"):  # the result types' fields
        assert field in text, field


@pytest.mark.slow
@pytest.mark.parametrize("name", ["tutorial", "own-robot"])
def test_page_python_runs(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)  # the own-robot example reads scripts/my_delta/ from the repository
    namespace = run_python_blocks((DOCS / f"{name}.md").read_text(), f"docs/{name}.md")
    if name == "tutorial":
        assert namespace["result"].worst.proven.all()  # type: ignore[attr-defined]
        allocation = namespace["allocation"]
        assert allocation.design.certificate.worst <= 0.1e-3  # type: ignore[attr-defined]
        assert namespace["fixed"].ok.all()  # type: ignore[attr-defined]
        assert namespace["fixed"].largest_residual < 1e-9  # type: ignore[attr-defined]
        assert namespace["identified"].rank == 9  # type: ignore[attr-defined]
    else:
        assert namespace["mine_result"].worst.error.max() > 0  # type: ignore[attr-defined]


def test_docs_commands_parse() -> None:
    seen: set[str] = set()
    for path in sorted(DOCS.glob("*.md")):
        for line in command_lines(path.read_text()):
            parse_command(line)
            seen.add(line.split()[1])
    assert set(subcommands()) <= seen  # every sub-command is shown at least once


def test_tolerance_file_example_reads(tmp_path: Path) -> None:
    text = (DOCS / "tolerance-files.md").read_text()
    example = re.findall(r"^```toml\n(.*?)^```", text, re.S | re.M)[0]
    (tmp_path / "tolerances.toml").write_text(example)
    import deltatol

    robot = deltatol.load("delta_revolute")
    spec = deltatol.ToleranceSpec.from_toml(tmp_path / "tolerances.toml", robot.description)
    assert len(spec.tolerances) == 12  # 3 base radii, 3 upper arms, 6 rods
