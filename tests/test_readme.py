"""The README's usage example runs as written."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np


def test_readme_example_runs() -> None:
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    code = re.search(r"```python\n(.*?)```", text, re.S)
    assert code is not None
    namespace: dict[str, object] = {}
    exec(compile(code.group(1), "README.md", "exec"), namespace)
    robot = namespace["robot"]
    assert np.allclose(robot.fk(np.radians([80.0, 80.0, 80.0])), [0, 0, -1.3684066], atol=1e-7)  # type: ignore[attr-defined]


def test_readme_analysis_example_runs(tmp_path: Path, monkeypatch: object) -> None:
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    block = next(b for b in re.findall(r"```python\n(.*?)```", text, re.S) if "analyze(" in b)
    monkeypatch.chdir(tmp_path)  # type: ignore[attr-defined]
    namespace: dict[str, object] = {"deltatol": __import__("deltatol")}
    exec(compile(block, "README.md", "exec"), namespace)
    result = namespace["result"]
    assert result.worst.proven.all()  # type: ignore[attr-defined]
    assert (tmp_path / "results" / "my_delta" / "summary.json").is_file()
