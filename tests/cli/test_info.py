"""``deltatol info``: what it prints of a robot's joints."""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers import TWO_LINK_URDF

from deltatol.cli import main


def test_a_continuous_joint_is_shown_as_one_not_as_a_huge_range(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "wheel_arm.urdf"
    path.write_text(
        TWO_LINK_URDF.replace('<joint name="j2" type="revolute">', '<joint name="j2" type="continuous">').replace(
            '<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="0" velocity="1"/></joint>\n</robot>',
            '<axis xyz="0 0 1"/></joint>\n</robot>',
        )
    )
    main(["info", str(path)])
    lines = {line.split()[0]: line for line in capsys.readouterr().out.splitlines() if line.startswith("    j")}
    assert "continuous (any angle)" in lines["j2"]
    assert "[ -171.887,   171.887] deg" in lines["j1"]  # 3 rad, a bounded joint as before
