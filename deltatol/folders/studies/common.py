"""What every study's folder shares: the units of its tables, its format version, progress bars."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from deltatol.studies._progress import Bar, Update

MM, UM = 1e3, 1e6  # the tables' millimetres and micrometres per metre
STUDY_FORMAT_VERSION = 1  # bumped when a study's files change; ``deltatol view --study`` checks it


def progress_bar(enabled: bool = True) -> Bar:
    """A study's ``bar``: tqdm bars on stderr when ``enabled``, nothing otherwise."""

    @contextlib.contextmanager
    def bar(description: str, total: int, unit: str) -> Iterator[Update]:
        from tqdm import tqdm

        with tqdm(total=total, desc=description, unit=unit, disable=not enabled) as shown:
            yield shown.update

    return bar
