"""How the analysis hands its chunks of poses to whatever runs them: the in-process loop here,
a Dask cluster in ``deltatol.analysis.distributed`` (which this module does not import).

A chunk function ``fn(model, chunk)`` is pure: its result depends only on the error model
(rebuilt from the same description wherever it runs) and the chunk's arrays, so a chunk gives
the same bits on any worker, and a chunk lost with a worker is simply run again. Pure math, no I/O.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any, Protocol

from deltatol.analysis.error_model import ErrorModel

#: a pure chunk function: ``fn(model, chunk) -> result``
ChunkFunction = Callable[[ErrorModel, Any], Any]


class ChunkMap(Protocol):
    """Runs ``fn(model, chunk)`` for every chunk and yields ``(index, result)`` as chunks finish
    (in any order); ``parts`` is the least number of chunks the work should be cut into so that
    every worker has some (1 in-process)."""

    parts: int

    def __call__(self, fn: ChunkFunction, chunks: Sequence[Any]) -> Iterator[tuple[int, Any]]: ...


class InProcess:
    """The default: every chunk in turn, in this process, on ``model``."""

    parts = 1

    def __init__(self, model: ErrorModel) -> None:
        self.model = model

    def __call__(self, fn: ChunkFunction, chunks: Sequence[Any]) -> Iterator[tuple[int, Any]]:
        for i, chunk in enumerate(chunks):
            yield i, fn(self.model, chunk)


def pose_step(n: int, largest: int, parts: int) -> int:
    """Poses per chunk: at most ``largest``, and small enough that ``n`` poses give ``parts`` chunks."""
    return max(1, min(largest, -(-n // max(1, parts))))
