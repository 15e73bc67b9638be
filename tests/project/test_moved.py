"""The module paths of 0.1 still import, as the module at its new path, with a DeprecationWarning."""

from __future__ import annotations

import subprocess
import sys

import pytest

from deltatol import _moved


@pytest.mark.slow
@pytest.mark.parametrize("old", ["deltatol.workspace", "deltatol.robot", "deltatol.analysis_files"])
def test_an_old_path_imports_the_new_module_and_warns(old: str) -> None:
    new = _moved.MOVED[old]
    code = (
        "import importlib, sys, warnings\n"
        "warnings.simplefilter('error', DeprecationWarning)\n"
        f"import {new} as new\n"
        "try:\n"
        f"    import {old}\n"
        "except DeprecationWarning as w:\n"
        f"    assert {new!r} in str(w), w\n"
        "else:\n"
        "    raise SystemExit('no warning')\n"
        "warnings.simplefilter('ignore', DeprecationWarning)\n"
        f"old = importlib.import_module({old!r})\n"
        "assert old is new, (old, new)\n"
        f"assert new.__name__ == {new!r} and new.__spec__.name == {new!r}\n"
        f"from deltatol import {old.rpartition('.')[2]} as attribute\n"
        "assert attribute is new\n"
    )
    result = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr


def test_every_new_path_exists() -> None:
    import importlib.util

    missing = [new for new in _moved.MOVED.values() if importlib.util.find_spec(new) is None]
    assert missing == []


def test_a_name_that_never_existed_is_still_an_error() -> None:
    with pytest.raises(ModuleNotFoundError):
        __import__("deltatol.no_such_module")
