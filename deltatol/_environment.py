"""Environment variables that break the libraries deltatol starts, named by deltatol.

numba and Dask read their settings from the environment when deltatol first uses them, and a
bad value surfaces as a library traceback far from its cause (``NUMBA_NUM_THREADS=0``: "Number
of threads specified must be > 0" at the first parallel loop; a ``DASK_...`` value of the wrong
type: "Nanny failed to start"). These checks run before any command imports numba (``cli``: numba fails
inside its own import with ``NUMBA_NUM_THREADS=0``) and where deltatol starts a local Dask
cluster (``distributed.cluster``), and raise :class:`EnvironmentVariableError` naming the
variable, its value and what is expected.
"""

from __future__ import annotations

import importlib
import os
import re
import sys
import warnings
from types import ModuleType

from deltatol.errors import InvalidParameterError

NUMBA_THREADS = "NUMBA_NUM_THREADS"
#: the prefix of the variables Dask reads its configuration from (``DASK_A__B=1`` sets ``a.b``)
DASK_PREFIX = "DASK_"
_WHOLE = re.compile(r"^\s*[0-9]+\s*$")


class EnvironmentVariableError(InvalidParameterError):
    """An environment variable whose value a library deltatol uses cannot work with."""


def check_numba_threads() -> None:
    """Refuse a ``NUMBA_NUM_THREADS`` that is set but not a whole number >= 1 (numba raises at
    its first parallel loop for 0 or less, and ignores other text with a warning)."""
    value = os.environ.get(NUMBA_THREADS)
    if value is None:
        return
    if not _WHOLE.match(value) or int(value) < 1:
        raise EnvironmentVariableError(
            f"{NUMBA_THREADS} (environment variable)",
            value,
            "numba's thread count must be a whole number >= 1; unset it to use one thread per core",
        )


def dask_variables() -> dict[str, str]:
    """The ``DASK_...`` variables set in the environment (Dask's configuration), by name."""
    return {name: value for name, value in sorted(os.environ.items()) if name.startswith(DASK_PREFIX)}


def dask_start_error(exc: BaseException) -> BaseException:
    """What to raise when a local Dask cluster does not start with ``exc``: with ``DASK_...``
    variables set, an :class:`EnvironmentVariableError` naming them (Dask's own message names no
    setting: a worker's bad memory target is "Nanny failed to start"); else ``exc`` itself."""
    given = dask_variables()
    if not given:
        return exc
    shown = ", ".join(f"{name}={value!r}" for name, value in list(given.items())[:6])
    more = f" and {len(given) - 6} more" if len(given) > 6 else ""
    return EnvironmentVariableError(
        "DASK_* (environment variables)",
        shown + more,
        f"the local Dask cluster did not start ({type(exc).__name__}: {exc}) with this Dask configuration "
        "from the environment; correct or unset these variables, or run with --in-process",
    )


#: warnings a library gives about itself when imported (its own use of a deprecated API): the
#: user can do nothing about them, and ``PYTHONWARNINGS=error`` would turn them into a crash
_LIBRARY_WARNINGS = (DeprecationWarning, PendingDeprecationWarning, FutureWarning)


def import_quietly(name: str, without: tuple[str, ...] = ()) -> ModuleType:
    """Import the third-party module ``name`` with its import-time deprecation warnings ignored
    (meshcat imports pyzmq's deprecated ``zmq.eventloop.ioloop``: under ``PYTHONWARNINGS=error``
    every scene failed with a DeprecationWarning traceback). Later imports are cached.

    ``without``: optional libraries ``name`` tries to import and deltatol does not use, hidden
    from this import (a library that is not imported yet is, for its duration, an ImportError;
    later imports find it again): ``pinocchio.visualize`` imports trimesh, and trimesh networkx
    and scipy, for a viser viewer deltatol does not use, 1-4 s of every report.
    """
    hidden = [other for other in without if other not in sys.modules]
    for other in hidden:
        sys.modules[other] = None  # type: ignore[assignment]  # None in sys.modules: "import other" fails
    try:
        with warnings.catch_warnings():
            for category in _LIBRARY_WARNINGS:
                warnings.simplefilter("ignore", category)
            return importlib.import_module(name)
    finally:
        for other in hidden:
            if sys.modules.get(other, ...) is None:
                del sys.modules[other]


def drop_plot_backend() -> None:
    """Remove ``MPLBACKEND`` from this process's environment before matplotlib is imported: a
    command draws its figures on matplotlib's Agg canvas, so the user's interactive backend is no
    concern of it, and matplotlib refuses a name it does not know inside its own import."""
    if "matplotlib" not in sys.modules:
        os.environ.pop("MPLBACKEND", None)
