"""The analyze report a person reads: the robot and every setting at the top (a ``--set`` value
marked as changed), poses named by their joint values, the Delta map without overlap and a legible
worst-pose marker, and the page as a real browser draws it."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from matplotlib.collections import PathCollection, QuadMesh
from PIL import Image

import deltatol
from deltatol.analysis.engine import Analysis, analyze
from deltatol.folders import analysis as analysis_files
from deltatol.tolerance import workspace
from deltatol.tolerance.spec import ToleranceSpec
from deltatol.view import analysis_plots

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
needs_browser = pytest.mark.skipif(
    CHROMIUM is None, reason="no Chromium on this machine (.ci/run installs Debian's chromium package)"
)


def _analysis(**overrides: str) -> Analysis:
    robot = deltatol.load("delta_revolute")
    if overrides:
        robot = robot.variant(**overrides)
    spec = ToleranceSpec.parse(["upper_arm_?=30um", "lower_arm_?=30um"], robot.description)
    space = workspace.joint_grid(robot, counts=[6, 6, 6])
    return analyze(robot, spec, space.q[space.ok], requirement=0.2e-3)


@pytest.fixture(scope="module")
def changed() -> Analysis:
    return _analysis(upper_arm="0.35m")


@pytest.fixture(scope="module")
def changed_folder(changed: Analysis, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return analysis_files.write(changed, tmp_path_factory.mktemp("report") / "delta", scene=False)


def _text(folder: Path) -> str:
    """The page without its inlined images."""
    return re.sub(r"base64,[^']+", "", (folder / "report.html").read_text())


def test_the_set_value_is_shown_and_marked_changed(changed_folder: Path) -> None:
    page = _text(changed_folder)
    top = page[: page.index("<h2>Results</h2>")]  # all of it before the results
    assert "bundled with deltatol" in top and "4 values changed" in top
    assert "<tr class='changed'><td>--set</td><td>upper_arm=350 mm</td></tr>" in top
    row = "<tr class='changed'><td>upper_arm</td><td>length</td><td class='n'>350 mm</td><td class='n'>400 mm</td>"
    assert row + "<td>changed (--set)</td></tr>" in top
    for k in (1, 2, 3):  # the arms that follow it are changed too, and say why
        assert f"<td>upper_arm_{k}</td><td>length</td><td class='n'>350 mm</td>" in top
        assert "changed (follows upper_arm)" in top
    assert "<tr><td>lower_arm</td><td>length</td><td class='n'>1000 mm</td><td class='n'>1000 mm</td><td></td>" in top
    assert page.count("<tr class='changed'>") == 5  # the --set row and the four lengths
    for setting in ("xacro arguments", "base link", "locked joints", "package folders", "tool frame"):
        assert f"<td>{setting}</td>" in top
    assert "<td class='n'>-30 um</td>" in top and "Requirement on the position error: 200 um" in top
    assert "a grid of joint values (6 x 6 x 6" in top


def test_the_bundled_geometry_is_not_marked(tmp_path: Path) -> None:
    folder = analysis_files.write(_analysis(), tmp_path / "nominal", scene=False)
    page = _text(folder)
    assert "nominal geometry, as the description gives it" in page and "class='changed'" not in page
    assert "<div class='robot'>" in page and "<div class='robot own'>" not in page


def test_poses_are_named_by_their_joint_values(changed_folder: Path) -> None:
    page = _text(changed_folder)
    assert not re.search(r"pose \d", page)  # no "pose 9260"
    joints = json.loads((changed_folder / "summary.json").read_text())["worst_pose_joints"]
    name = ", ".join(f"{n} = {np.degrees(v):.1f} deg" for n, v in joints.items())
    assert f"at {name};" in page and f"Worst pose: {name};" in page


def test_the_map_takes_the_largest_error_over_y_and_marks_the_worst_pose_white(changed: Analysis) -> None:
    fig = analysis_plots.worst_case_figure(changed)
    ax = fig.axes[1]
    (mesh,) = [c for c in ax.collections if isinstance(c, QuadMesh)]
    cells = np.ma.masked_invalid(np.asarray(mesh.get_array(), dtype=float))
    err = changed.worst.error * 1e6
    # each cell holds the largest error of the points in it: the largest cell is the worst pose
    # and the cells together keep every pose's cell (none hidden behind another y)
    assert cells.max() == pytest.approx(err.max(), rel=1e-12)
    assert cells.min() >= err.min() - 1e-9
    p = changed.points * 1e3
    bins = analysis_plots.map_cells(len(p))
    x_cell = np.minimum(((p[:, 0] - p[:, 0].min()) / np.ptp(p[:, 0]) * bins).astype(int), bins - 1)
    z_cell = np.minimum(((p[:, 2] - p[:, 2].min()) / np.ptp(p[:, 2]) * bins).astype(int), bins - 1)
    expected = {}
    for xc, zc, v in zip(x_cell, z_cell, err, strict=True):
        expected[(zc, xc)] = max(expected.get((zc, xc), -1.0), v)
    grid = cells.reshape(bins, bins)
    for (zc, xc), v in expected.items():
        assert grid[zc, xc] == pytest.approx(v, rel=1e-12)
    assert int((~np.ma.getmaskarray(grid)).sum()) == len(expected)
    stars = [c for c in ax.collections if isinstance(c, PathCollection) and c.get_label().startswith("worst pose")]
    assert len(stars) == 1
    assert tuple(stars[0].get_facecolor()[0][:3]) == (1.0, 1.0, 1.0)
    assert tuple(stars[0].get_edgecolor()[0][:3]) == (0.0, 0.0, 0.0)
    assert any(t.get_text().startswith("worst pose:") for t in ax.texts)  # labelled beside the star


@needs_browser
def test_chromium_draws_the_report(changed_folder: Path, tmp_path: Path) -> None:
    assert CHROMIUM is not None
    shot = tmp_path / "report.png"
    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--hide-scrollbars",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={tmp_path / 'chromium-profile'}",
        "--window-size=1200,1800",
        f"--screenshot={shot}",
        (changed_folder / "report.html").resolve().as_uri(),
    ]
    subprocess.run(cmd, check=True, timeout=120, capture_output=True)
    img = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    assert img.shape[:2] == (1800, 1200)
    ink = np.abs(img - 255).sum(axis=2) > 60  # not the white page
    assert 0.03 < ink.mean() < 0.6, ink.mean()
    # the amber frame of a changed robot is drawn in the first screen
    amber = (np.abs(img - np.array([217, 119, 6])).sum(axis=2) < 40)[:600]
    assert amber.sum() > 500
    # the page is drawn top to bottom, not a blank band under a heading
    rows = ink.mean(axis=1)
    assert (rows[:900] > 0).mean() > 0.3 and (rows[900:] > 0).mean() > 0.3


def test_a_large_cloud_is_thinned_and_its_points_kept_small() -> None:
    from deltatol.folders import scenes

    rng = np.random.default_rng(2)
    points = rng.uniform(-1.6, 1.6, size=(10_000, 3))  # a serial arm's reach [m]
    values = rng.uniform(0.0, 1.0, size=10_000)
    shown = scenes._cloud_subset(points, values)
    assert len(shown) <= scenes.SCENE_POINTS and len(np.unique(shown)) == len(shown)
    assert set(np.argsort(-values)[:100]) <= set(shown.tolist())  # the worst are always drawn
    assert 0.003 <= scenes._point_size(points[shown]) <= 0.012  # a centimetre at most beside the robot
    small = rng.uniform(-0.1, 0.1, size=(50, 3))
    assert np.array_equal(scenes._cloud_subset(small, values[:50]), np.arange(50))
