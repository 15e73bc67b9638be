"""meshcat scenes: exported HTML drawn in a real (headless) browser, study folders, the report."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import deltatol
from deltatol import scenes, study_files
from deltatol.cli import main
from deltatol.scenes import StudyFolderError

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or shutil.which("google-chrome")
needs_browser = pytest.mark.skipif(
    CHROMIUM is None, reason="no Chromium on this machine (.ci/run installs Debian's chromium package)"
)


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("delta_study")
    from dataclasses import replace

    from deltatol.studies import delta_tolerance as dt

    study_files.write_delta_tolerance(
        dt.run(replace(dt.PRESET, grid=9, all_parameters_grid=3, reliability_samples=100)), out
    )
    return out


def screenshot(page: Path, out: Path, size: tuple[int, int] = (900, 700)) -> np.ndarray:
    assert CHROMIUM is not None
    cmd = [
        CHROMIUM,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--enable-unsafe-swiftshader",
        "--use-angle=swiftshader",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        f"--user-data-dir={out.parent / 'chromium-profile'}",
        f"--window-size={size[0]},{size[1]}",
        "--virtual-time-budget=8000",
        f"--screenshot={out}",
        page.resolve().as_uri(),
    ]
    subprocess.run(cmd, check=True, timeout=120, capture_output=True)
    return np.asarray(Image.open(out).convert("RGB")).astype(int)


@needs_browser
def test_exported_scene_draws_robot_and_cloud(tmp_path: Path, study_dir: Path) -> None:
    robot = deltatol.load("delta_revolute")
    scene = scenes.workspace_scene(robot, scenes.load_workspace_study(study_dir), animate=False)
    page = scene.save_html(tmp_path / "scene.html")
    scene.close()
    text = page.read_text()
    assert "deltatol-legends" in text and "worst-case position error" in text
    img = screenshot(page, tmp_path / "shot.png")
    h, w, _ = img.shape
    background = np.array([238, 240, 245])
    differs = np.abs(img - img[5, 5]).sum(axis=2) > 60
    # something is drawn in the middle of the view (robot and clouds), not just the background
    centre = differs[h // 4 : 3 * h // 4, w // 4 : 3 * w // 4]
    assert centre.mean() > 0.02, f"only {centre.mean():.3%} of the centre differs from the background"
    # the robot's orange links and the error cloud's plasma colours are both on screen
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    orange = (r > 200) & (g > 90) & (g < 190) & (b < 90)
    purple = (r > 60) & (r < 200) & (g < 60) & (b > 100)
    assert orange.sum() > 20 and purple.sum() > 50
    assert np.abs(img[h // 2, 5] - background).max() < 40  # the page background is the scene's near white


def test_cli_view_writes_html(tmp_path: Path, study_dir: Path) -> None:
    out = tmp_path / "abb.html"
    assert main(["view", "abb_irb2600", "--q", "10deg,-50deg,20deg,0,30deg,0", "--html", str(out)]) == 0
    assert out.read_text().startswith("<!DOCTYPE html>") or "<html" in out.read_text()[:200].lower()
    assert (
        main(
            [
                "view",
                "delta_revolute",
                "--study",
                str(study_dir),
                "--no-animation",
                "--html",
                str(tmp_path / "delta.html"),
            ]
        )
        == 0
    )


def test_study_folder_errors(tmp_path: Path, study_dir: Path) -> None:
    with pytest.raises(StudyFolderError, match=r"no summary\.json"):
        scenes.load_workspace_study(tmp_path / "nowhere")
    old = tmp_path / "old"
    shutil.copytree(study_dir, old)
    meta = json.loads((old / "summary.json").read_text())
    meta["format_version"] = 0
    (old / "summary.json").write_text(json.dumps(meta))
    with pytest.raises(StudyFolderError, match="another deltatol version"):
        scenes.load_workspace_study(old)
    assert main(["view", "delta_revolute", "--study", str(old), "--html", str(tmp_path / "x.html")]) == 2


def test_reproduce_quick_writes_the_report(tmp_path: Path) -> None:
    from deltatol import report

    index = report.reproduce(tmp_path, xlsx=False, progress=False, quick=True)
    page = index.read_text()
    for title in (
        "Table 1, position under tolerance",
        "Table 2 tolerances",
        "Table 3, first ten rows",
        "kinematic sensitivity claims",
        "Settings and timings",
    ):
        assert title in page
    assert (tmp_path / "report.md").read_text().startswith("# deltatol")
    assert "quick (small grids" in page  # the report says it is a smoke run
    # every study was run small, not only some
    summaries = [json.loads(p.read_text()) for p in tmp_path.glob("*/summary.json")]
    assert {s["study"] for s in summaries} >= {"delta-tolerance", "serial-links", "sensitivity"}
    for s in summaries:
        if s["study"] == "delta-tolerance":
            assert s["poses"] <= 7**3
        elif s["study"] == "serial-links":
            assert s["rows"] <= 6 * 4 * 101
        elif s["study"] == "sensitivity":
            assert s["grid"] <= 10 and s["design_sweep"]["steps"] <= 3 and s["redesign"]["max_evaluations"] <= 20
    assert (tmp_path / "scene_delta_workspace.html").is_file()
    # the report's Table 3 rows: our Pz against the paper's, to its printed four decimals
    rows = report.table3_rows()
    assert all(abs(r[-1]) < 6e-5 for r in rows)


def test_a_taken_port_moves_the_server_to_the_next_one() -> None:
    from deltatol.visualization import Scene

    robot = deltatol.load("kuka_kr6")
    first = Scene(robot)
    try:
        second = Scene(robot)  # the first holds meshcat's default ports
        try:
            assert first.url != second.url and "127.0.0.1" in second.url
        finally:
            second.close()
    finally:
        first.close()
