"""An analysis folder's figures and report.html, and ``view --study`` on it (refused for another
robot or geometry)."""

from __future__ import annotations

import base64
import io
import json
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import deltatol
from deltatol.analysis.engine import Analysis, analyze
from deltatol.cli import main
from deltatol.folders import analysis as analysis_files
from deltatol.folders import scenes
from deltatol.tolerance import workspace
from deltatol.tolerance.spec import Tolerance, ToleranceSpec


@pytest.fixture(scope="module")
def delta_analysis() -> Analysis:
    robot = deltatol.load("delta_revolute")
    spec = ToleranceSpec.parse(["upper_arm_?=30um", "lower_arm_?=30um"], robot.description)
    space = workspace.joint_grid(robot, counts=[5, 5, 5])
    return analyze(robot, spec, space.q[space.ok], requirement=0.25e-3, samples=40)


@pytest.fixture(scope="module")
def delta_folder(delta_analysis: Analysis, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return analysis_files.write(delta_analysis, tmp_path_factory.mktemp("analysis") / "delta")


@pytest.fixture(scope="module")
def serial_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A serial arm without Monte Carlo: the histogram layout, no probability figure."""
    robot = deltatol.load("abb_irb2600")
    spec = ToleranceSpec((Tolerance("a2", -50e-6, 50e-6), Tolerance("twist_2", -1e-4, 1e-4)))
    q = np.random.default_rng(1).uniform(robot.lower, robot.upper, size=(30, 6))
    result = analyze(robot, spec, q, requirement=0.1e-3)
    return analysis_files.write(result, tmp_path_factory.mktemp("analysis") / "abb", scene=False)


@pytest.mark.slow
def test_report_html_headline_spec_and_figures(delta_folder: Path, delta_analysis: Analysis) -> None:
    page = (delta_folder / "report.html").read_text()
    summary = json.loads((delta_folder / "summary.json").read_text())
    assert f"{summary['worst_error_um']:.2f} um" in page and "proven" in page  # digits that mean something, units
    text = re.sub(r"base64,[^']+", "", page)
    assert not re.search(r"\d\.\d{7,}", text)  # no raw floats such as 0.000356200312
    for name in delta_analysis.spec.names:  # the geometry, the spec and the contributions tables
        assert page.count(f"<td>{name}</td>") == 3
    assert "<td class='n'>-30 um</td>" in page and "<td class='n'>30 um</td>" in page
    low = summary["lowest_probability"]
    assert f"95 % interval {low['p_low']:.4f} - {low['p_high']:.4f}" in page
    # every figure is inlined as the PNG written beside it
    inlined = dict(re.findall(r"src='data:image/png;base64,([^']+)'[^>]*data-file='([^']+)'", page))
    files = {name: data for data, name in inlined.items()}
    assert sorted(files) == ["contributions.png", "probability.png", "worst_case.png"]
    for name, data in files.items():
        assert base64.b64decode(data) == (delta_folder / name).read_bytes()
    # the meshcat scene of the worst pose, inlined (its server closed again)
    assert (
        page.count("<iframe") == 1 and re.search(r'srcdoc="\s*&lt;!DOCTYPE html&gt;', page) and "&lt;/body&gt;" in page
    )


@pytest.mark.parametrize("folder", ["delta_folder", "serial_folder"])
def test_figures_are_pngs_of_a_reasonable_size(folder: str, request: pytest.FixtureRequest) -> None:
    out: Path = request.getfixturevalue(folder)
    names = sorted(p.name for p in out.glob("*.png"))
    if folder == "delta_folder":
        assert names == ["contributions.png", "probability.png", "worst_case.png"]
    else:
        assert names == ["contributions.png", "worst_case.png"]  # no probability without Monte Carlo
        page = (out / "report.html").read_text()
        assert "<h1>Tolerance analysis: abb_irb2600</h1>" in page and "<iframe" not in page  # scene=False
    for name in names:
        with Image.open(io.BytesIO((out / name).read_bytes())) as image:
            assert image.format == "PNG"
            width, height = image.size
            assert 600 <= width <= 4000 and 300 <= height <= 3000, (name, image.size)


def test_write_without_figures(delta_analysis: Analysis, tmp_path: Path) -> None:
    out = analysis_files.write(delta_analysis, tmp_path / "plain", figures=False)
    assert sorted(p.name for p in out.iterdir()) == [
        "contributions.csv",
        "statistics.csv",
        "summary.json",
        "worst_case.csv",
    ]


def test_view_refuses_an_analysis_of_another_geometry(
    delta_folder: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    html = tmp_path / "scene.html"
    argv = ["view", "delta_revolute", "--set", "upper_arm=0.41m", "--study", str(delta_folder), "--html", str(html)]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "upper_arm_1 = 0.4 m in the analysis, 0.41 m loaded" in err and "lower_arm" not in err
    assert not html.exists()
    assert main(["view", "abb_irb2600", "--study", str(delta_folder), "--html", str(html)]) == 2
    assert "analysed on robot 'delta_revolute', not on the loaded 'abb_irb2600'" in capsys.readouterr().err


def test_parameters_match_to_1e_12(delta_folder: Path) -> None:
    robot = deltatol.load("delta_revolute")
    meta = json.loads((delta_folder / "summary.json").read_text())
    scenes.check_analysis_robot(meta, robot, delta_folder)  # JSON round trip of the same values: accepted
    meta["parameters"]["base_radius_2"] += 5e-13
    scenes.check_analysis_robot(meta, robot, delta_folder)
    meta["parameters"]["base_radius_2"] += 1e-9
    with pytest.raises(scenes.StudyRobotMismatchError, match="base_radius_2"):
        scenes.check_analysis_robot(meta, robot, delta_folder)


def test_view_draws_the_analysis_of_the_same_robot(delta_folder: Path, tmp_path: Path) -> None:
    html = tmp_path / "scene.html"
    assert main(["view", "delta_revolute", "--study", str(delta_folder), "--html", str(html)]) == 0
    page = html.read_text()
    assert "worst-case position error [um]" in page and "<title>deltatol: delta_revolute</title>" in page
