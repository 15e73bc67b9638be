"""A first run says that it compiles: numba's compile events, told to a person as they happen.

deltatol's kernels are compiled by numba on their first call and cached on disk (``cache=True``),
so only the first run after an install, or after the cache is cleared, compiles them: on a 2-core
machine about a minute for a Delta's worst case and Monte Carlo, longer for a serial arm's. numba
tells nobody. :func:`announce` registers a listener on numba's ``numba:compile`` event (it fires
only when a kernel is compiled, not when it is loaded from the cache) that prints one line at the
first compile of a deltatol kernel, a running count on a terminal, and the total at the end.

Where the cache is: ``NUMBA_CACHE_DIR`` if set, else beside each module (its ``__pycache__``),
and where that folder cannot be written (a read-only site-packages) numba's user-wide fallback
(``~/.cache/numba`` or ``$XDG_CACHE_HOME/numba``). :func:`cache_folder` names it for the notice.

A light module: numba is imported by :func:`announce` only.
"""

from __future__ import annotations

import os
import sys
import threading
import time
from pathlib import Path
from typing import Any, TextIO

#: what the first line says the compiling takes, measured on 2 loaded cores (docs/speed.md)
USUAL = "about 30-90 s"


def cache_folder(module_file: str | None = None) -> Path:
    """The folder numba caches deltatol's kernels in: ``NUMBA_CACHE_DIR`` when set, else the
    package's own ``__pycache__`` folders, else (not writable) numba's user-wide cache."""
    given = os.environ.get("NUMBA_CACHE_DIR")
    if given:
        return Path(given)
    here = Path(module_file or __file__).resolve().parent
    if os.access(here, os.W_OK):
        return here / "__pycache__"
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "numba"


def _where(folder: Path) -> str:
    """The cache folder as the notice names it."""
    if folder.name == "__pycache__" and not os.environ.get("NUMBA_CACHE_DIR"):
        return f"the __pycache__ folders under {folder.parent}"
    return str(folder)


class _Listener:
    """Counts and times the compiles of deltatol's kernels (a kernel's own callees compile inside it)."""

    def __init__(self) -> None:
        #: where the notice goes while a command runs (:func:`announce` .. :func:`finish`), else None:
        #: a compile outside a command (the API, a later test) says nothing to a stale stream
        self.stream: TextIO | None = None
        self.started: float | None = None
        self.outer = 0.0  # when the kernel being compiled (not one of its callees) started [s]
        self.seconds = 0.0  # compiling so far [s]
        self.kernels = 0
        self.depth = 0
        self.lock = threading.Lock()
        self.live = False

    def start(self, stream: TextIO) -> None:
        """Counts from zero, told to ``stream``."""
        with self.lock:
            self.stream, self.started, self.kernels, self.seconds = stream, None, 0, 0.0
            self.live = bool(getattr(stream, "isatty", lambda: False)())

    def stop(self) -> str | None:
        """The total line (None if nothing compiled); nothing is told after this."""
        with self.lock:
            line = self.summary()
            if line is not None and self.live:
                _write(self.stream, "\r\033[K")
            self.stream, self.started, self.kernels, self.seconds = None, None, 0, 0.0
            return line

    def on_start(self, event: Any) -> None:
        name = _kernel_name(event.data.get("dispatcher"))
        with self.lock:
            self.depth += 1
            if self.depth > 1:
                return
            self.outer = time.perf_counter()
            if name is None or self.stream is None:
                return
            if self.started is None:
                self.started = time.perf_counter()
                _write(
                    self.stream,
                    f"deltatol: compiling the numba kernels this job needs, once ({USUAL} on 2 cores); "
                    f"later runs load them from {_where(cache_folder())}\n",
                )
            self.kernels += 1
            if self.live:
                _write(self.stream, f"\r  compiling {name} ({self.kernels} kernels, {self.seconds:.0f} s)\033[K")

    def on_end(self, event: Any) -> None:
        with self.lock:
            self.depth = max(self.depth - 1, 0)
            if self.depth == 0 and self.started is not None:
                self.seconds += time.perf_counter() - self.outer

    def summary(self) -> str | None:
        """One line for the end of the command, None if nothing was compiled."""
        if self.started is None:
            return None
        return f"deltatol: compiled {self.kernels} numba kernels in {self.seconds:.0f} s; later runs load them"


def _write(stream: TextIO | None, text: str) -> None:
    """``text`` to ``stream``; a closed or broken stream never breaks a compile."""
    if stream is None:
        return
    try:
        stream.write(text)
        stream.flush()
    except (OSError, ValueError):
        pass


def _kernel_name(dispatcher: Any) -> str | None:
    """``module.function`` of a deltatol kernel, None for another library's."""
    func = getattr(dispatcher, "py_func", None)
    module = getattr(func, "__module__", "") or ""
    if not module.startswith("deltatol."):
        return None
    return f"{module.rsplit('.', 1)[-1]}.{getattr(func, '__qualname__', '?')}"


_active: _Listener | None = None


def announce(stream: TextIO | None = None) -> None:
    """Until :func:`finish`, say so when numba compiles a deltatol kernel (to ``stream``, default
    the current ``sys.stderr``); the listener is registered with numba once per process."""
    global _active
    if _active is None:
        from numba.core import event

        listener = _Listener()
        adapter = type(
            "_NumbaListener",
            (event.Listener,),
            {"on_start": lambda s, e: listener.on_start(e), "on_end": lambda s, e: listener.on_end(e)},
        )()
        event.register("numba:compile", adapter)  # type: ignore[no-untyped-call]
        _active = listener
    _active.start(stream if stream is not None else sys.stderr)


def finish(total: bool = True) -> None:
    """End the compile notice: a terminal's running line closed and, with ``total``, the total
    printed (a command that ran to its end; none after an error or a signal)."""
    if _active is None:
        return
    stream = _active.stream
    line = _active.stop()
    if total and line is not None:
        _write(stream, line + "\n")
