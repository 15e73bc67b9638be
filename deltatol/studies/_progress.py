"""Progress reporting for the studies without any I/O here: a study asks ``bar(description,
total, unit)`` for a context manager that yields an ``update(n)`` callable; the edge (the CLI,
``deltatol reproduce``) passes one that draws bars, the default draws nothing."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from contextlib import AbstractContextManager

Update = Callable[[int], None]
Bar = Callable[[str, int, str], AbstractContextManager[Update]]


@contextlib.contextmanager
def no_bar(description: str, total: int, unit: str) -> Iterator[Update]:
    """A bar that shows nothing."""
    del description, total, unit
    yield lambda n: None
