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


@pytest.mark.parametrize(
    ("package", "name", "new"),
    [
        ("deltatol.tolerance", "ToleranceSpec", "deltatol.tolerance.spec"),
        ("deltatol.description", "describe", "deltatol.description.models"),
    ],
)
def test_a_name_of_an_old_module_now_a_package_warns_and_is_the_same(package: str, name: str, new: str) -> None:
    code = (
        "import importlib, warnings\n"
        f"value = getattr(importlib.import_module({new!r}), {name!r})\n"
        "with warnings.catch_warnings(record=True) as caught:\n"
        "    warnings.simplefilter('always')\n"
        f"    from {package} import {name} as old\n"
        "assert old is value\n"
        f"assert len(caught) == 1 and {new!r} in str(caught[0].message), caught\n"
        "with warnings.catch_warnings():\n"
        "    warnings.simplefilter('error', DeprecationWarning)\n"
        f"    submodule = importlib.import_module({package!r} + '.' + {new!r}.rpartition('.')[2])\n"
        f"    from {package} import {new.rpartition('.')[2]}\n"
        "try:\n"
        f"    from {package} import no_such_name\n"
        "except ImportError:\n"
        "    pass\n"
        "else:\n"
        "    raise SystemExit('no_such_name imported')\n"
    )
    result = subprocess.run([sys.executable, "-P", "-c", code], capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
