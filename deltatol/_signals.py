"""SIGINT and SIGTERM end a command as Ctrl-C does: an exception in the main thread.

:func:`install` (the command line's ``main``) makes both raise :class:`Interrupted`, so every
``finally`` on the way out runs (the atomic writers put the previous output back, a local
cluster is shut down) and the process ends with ``128 + signum`` and one line. A second signal
while that cleanup runs ends the process at once. :func:`deferred` holds a signal back over a
step that must not be cut in the middle (a local Dask cluster's start and close: cut there, its
half-started workers cannot be closed and Dask's exit hook fails with a traceback).

A light module (the standard library only).
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from typing import Any

#: the signals that end a command cleanly
SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: what the command line prints when a signal ends it
MESSAGE = "deltatol: interrupted"


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM (``signum``) ending the command: a ``KeyboardInterrupt``, so that code
    which stops on Ctrl-C stops on SIGTERM too."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _raise(signum: int, frame: object) -> None:
    """The first signal: unwind (:class:`Interrupted`); any further one: :func:`_exit_now`."""
    global _received
    _received = signum
    for number in SIGNALS:
        signal.signal(number, _exit_now)
    raise Interrupted(signum)


#: the signal whose :class:`Interrupted` was raised during this command, if any: C code that calls
#: back into Python (matplotlib's renderer) can replace it by an error of its own, unchained
_received: int | None = None


def _exit_now(signum: int, frame: object) -> None:
    """A second signal: one line and the exit status, without waiting for the cleanup (a local
    cluster's workers and a meshcat server end with this process; a half-built output folder is
    removed by the next run on it)."""
    os.write(2, f"{MESSAGE}\n".encode())
    os._exit(128 + signum)


Handler = Callable[[int, Any], Any] | int | None


def install() -> dict[int, Handler]:
    """Make SIGINT and SIGTERM raise :class:`Interrupted` (from the main thread only; elsewhere
    nothing changes); returns the previous handlers, for :func:`restore`.

    Python cannot propagate an exception raised in a garbage-collector or weakref callback or a
    ``__del__`` (Dask's GC diagnosis runs one): it prints "Exception ignored" and goes on, and
    the signal would be lost. The unraisable hook installed here delivers such a signal again.
    """
    if threading.current_thread() is not threading.main_thread():
        return {}
    global _received
    _received = None
    previous: dict[int, Handler] = {number: signal.getsignal(number) for number in SIGNALS}
    for number in SIGNALS:
        signal.signal(number, _raise)
    if sys.unraisablehook is not _unraisable:
        global _previous_hook
        _previous_hook = sys.unraisablehook
        sys.unraisablehook = _unraisable
    return previous


_previous_hook: Callable[[Any], object] = sys.__unraisablehook__


def _unraisable(info: Any) -> None:
    """An :class:`Interrupted` raised where it cannot propagate: send the signal again, from
    another thread, for the handler to raise it where it can (at a later bytecode of the main
    thread; raised from here it would be ignored again)."""
    if isinstance(info.exc_value, Interrupted):
        signum = info.exc_value.signum
        signal.signal(signum, _raise)
        resend = threading.Timer(0.05, os.kill, (os.getpid(), signum))  # after this hook has returned
        resend.daemon = True
        resend.start()
        return
    _previous_hook(info)


def interrupt_in(exc: BaseException) -> KeyboardInterrupt | None:
    """The interrupt behind ``exc``, if a signal caused it. A signal whose handler raises while a
    compiled function returns (numba's dispatcher) surfaces as a ``SystemError`` whose cause is
    the interrupt; one raised inside C code that calls back into Python (matplotlib's Agg
    renderer: "Invalid bounding box") as an error with no link to it, told by :data:`_received`."""
    seen: set[int] = set()
    current: BaseException | None = exc
    while current is not None and id(current) not in seen:
        if isinstance(current, KeyboardInterrupt):
            return current
        seen.add(id(current))
        current = current.__cause__ or current.__context__
    if _received is not None:  # raised after the signal, which some C code turned into its own error
        return Interrupted(_received)
    return None


def until_exit() -> None:
    """After the command: a signal while the interpreter exits (Dask's and meshcat's exit hooks)
    ends the process at once with the line and its status, instead of Python's default (killed
    by SIGTERM with no word, or a KeyboardInterrupt traceback)."""
    if threading.current_thread() is threading.main_thread():
        for number in SIGNALS:
            signal.signal(number, _exit_now)


def restore(previous: dict[int, Handler]) -> None:
    """Put back the handlers :func:`install` replaced (those set from C, ``None``, stay); the
    command's signal is forgotten."""
    global _received
    _received = None
    for number, handler in previous.items():
        if handler is not None:
            signal.signal(number, handler)


def exit_status(exc: KeyboardInterrupt) -> int:
    """The exit status of a command ended by ``exc``: 130 for SIGINT (Ctrl-C), 143 for SIGTERM."""
    return 128 + int(exc.signum if isinstance(exc, Interrupted) else signal.SIGINT)


@contextlib.contextmanager
def deferred() -> Iterator[None]:
    """Hold SIGINT and SIGTERM back until the block ends, then deliver the first one caught to
    the handler in place before (main thread only; elsewhere signals go to the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous: dict[int, Handler] = {number: signal.getsignal(number) for number in SIGNALS}
    for number in SIGNALS:
        signal.signal(number, lambda signum, frame: caught.append(signum))
    try:
        yield
    finally:
        restore(previous)
        if caught:
            signal.raise_signal(caught[0])
