"""The public face: ``help(deltatol)``'s example runs, and every public name has a docstring."""

from __future__ import annotations

import inspect
import re

import numpy as np
import pytest

import deltatol


@pytest.mark.slow
def test_the_package_docstrings_example_runs() -> None:
    assert deltatol.__doc__ is not None
    block = re.search(r"```python\n(.*?)```", deltatol.__doc__, re.S)
    assert block is not None
    namespace: dict[str, object] = {}
    exec(block.group(1), namespace)
    result = namespace["result"]
    assert isinstance(result, deltatol.Analysis)
    worst = result.worst.error
    assert np.all(np.isfinite(worst)) and 1e-6 < worst.max() < 1e-3  # 3 arms at 50 um: tens of um


@pytest.mark.parametrize("name", [n for n in deltatol.__all__ if not n.endswith(("Error", "Warning"))])
def test_every_public_name_has_a_docstring(name: str) -> None:
    value = getattr(deltatol, name)
    doc = inspect.getdoc(value)
    assert doc and len(doc) > 20, name
    assert value.__module__.startswith("deltatol.")
