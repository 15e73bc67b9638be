"""One ``deltatol`` command in this process: its checks before any work, its standard output
guarded, its errors and interrupts as one line and an exit status, and the process's end."""

from __future__ import annotations

import argparse
import os
import sys
import warnings
from collections.abc import Sequence

from deltatol.cli.parser import build_parser, join_negative_values
from deltatol.errors import DeltatolError, DeltatolWarning, InvalidParameterError


def check_paths(args: argparse.Namespace) -> None:
    """Refuse output paths that would replace a user's file or folder, and unusable seeds, before any work.

    The rule is output's (``check_dir``, ``check_file``), applied again when the files are written.
    """
    from deltatol.io.output import check_dir, check_file

    for option, kind in (("out", "an output folder, e.g. results"), ("html", "an HTML file to write, e.g. scene.html")):
        given = getattr(args, option, None)
        if given is not None and not given.strip():  # '' would name the current folder, or fall back to a server
            raise InvalidParameterError(f"--{option}", given, f"an empty path; give {kind}")
    out = getattr(args, "out", None)
    if out is not None and os.path.exists(out) and not os.path.isdir(out):
        raise InvalidParameterError("--out", out, "is an existing file, not a folder; name a folder to write into")
    if out is not None:
        # reproduce writes into its folder (open_dir); every other command replaces --out whole
        check_dir(out, replace=getattr(args, "replace_out", True))
    html = getattr(args, "html", None)
    if html is not None:
        if os.path.isdir(html):
            raise InvalidParameterError("--html", html, "is a folder; name the HTML file to write, e.g. scene.html")
        parent = os.path.dirname(os.path.abspath(html))
        if not os.path.isdir(parent):
            raise InvalidParameterError("--html", html, f"its folder {parent} does not exist")
        check_file(html)
    seed = getattr(args, "seed", None)
    if seed is not None and seed < 0:
        raise InvalidParameterError("--seed", seed, "a seed is a whole number >= 0")


def check_options(args: argparse.Namespace) -> None:
    """A person's network addresses and worker count, checked where they are read (before any
    work, any process): their option names the error; so is the environment numba reads when the
    first command module imports it (``NUMBA_NUM_THREADS=0`` fails inside that import)."""
    from deltatol._addresses import check_host, check_scheduler
    from deltatol._environment import check_numba_threads, drop_plot_backend
    from deltatol.limits import check_workers

    check_numba_threads()
    drop_plot_backend()  # figures are drawn on the Agg canvas, whatever the user's MPLBACKEND

    if getattr(args, "host", None) is not None:
        check_host(args.host, "--host")
    if getattr(args, "scheduler", None) is not None:
        check_scheduler(args.scheduler, "--scheduler")
    workers = getattr(args, "workers", None)
    if workers is not None:
        if workers < 1:
            raise InvalidParameterError("--workers", workers, "a number of worker processes >= 1")
        check_workers(workers, "--workers")


#: the exit status when the reader of stdout went away (``deltatol info | head -1``): a tool that
#: SIGPIPE ends reports 128 + 13 (the shell's pipeline status is the reader's own)
READER_GONE = 141


class _ReaderGone(BaseException):
    """stdout's reader closed the pipe: the command ends quietly (not an ``Exception``, so that no
    handler on the way takes it for the command's own failure)."""


class _Stdout:
    """``sys.stdout`` for one command: writing it when its reader is gone raises :class:`_ReaderGone`,
    any other failure (a full device) an :class:`~deltatol.io.output.OutputError`; the stream then
    goes to /dev/null, so that Python's own flush at exit finds nothing left to fail on."""

    def __init__(self, stream: object) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        try:
            return int(self._stream.write(text))  # type: ignore[attr-defined]
        except OSError as exc:
            raise self._failed(exc) from None

    def flush(self) -> None:
        try:
            self._stream.flush()  # type: ignore[attr-defined]
        except OSError as exc:
            raise self._failed(exc) from None

    def __getattr__(self, name: str) -> object:
        return getattr(self._stream, name)

    def _failed(self, exc: OSError) -> BaseException:
        import errno
        from pathlib import Path

        from deltatol.io.output import OutputError

        try:  # what is still buffered goes nowhere, now and at exit
            null = os.open(os.devnull, os.O_WRONLY)
            os.dup2(null, self._stream.fileno())  # type: ignore[attr-defined]
            os.close(null)
        except (OSError, AttributeError, ValueError):  # not a file descriptor (a test's capture)
            pass
        if exc.errno == errno.EPIPE:
            return _ReaderGone()
        return OutputError(Path("the standard output"), exc.strerror or str(exc))


def main(argv: Sequence[str] | None = None) -> int:
    """Run one ``deltatol`` command; the exit status: 0, 2 for a refusal (one ``deltatol: error:``
    line; a standard output that cannot be written, e.g. a full device, too), 130 / 143 when
    SIGINT / SIGTERM ended it (one ``deltatol: interrupted`` line; whatever it was writing is left
    as it was before), :data:`READER_GONE` (141, nothing printed) when the reader of its output
    closed the pipe before the end (``| head``): the command stops there, as tools ended by
    SIGPIPE do.

    Without ``argv`` (the process's own command line) the process ends here, once its exit hooks
    have run: the interpreter's teardown of numba, Pinocchio and the rest takes about a second
    and runs with Python's default signal handlers, so a SIGTERM then would kill it silently.
    """
    status = _command(argv)
    if argv is None:
        _end_process(status)
    return status


def _end_process(status: int) -> None:
    """End the process with ``status`` as the interpreter would, without its module teardown:
    other threads' shutdown and the ``atexit`` hooks first (meshcat's server, logging), then the
    standard streams flushed."""
    import atexit
    import contextlib
    import threading

    shutdown = getattr(threading, "_shutdown", None)  # what Python's own exit runs first
    if shutdown is not None:
        shutdown()
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):
            stream.flush()
    os._exit(status)


def _command(argv: Sequence[str] | None) -> int:
    """:func:`main`'s command, in this process."""
    from deltatol import _signals

    previous = _signals.install()
    real = sys.stdout
    guard = _Stdout(real)
    sys.stdout = guard
    try:
        try:
            status = _main(argv)
        except SystemExit:  # argparse's --help or usage error: its text flushed here, not at exit
            _flush(guard)
            raise
        return status if _flush(guard) else 2
    except _ReaderGone:
        return READER_GONE
    except DeltatolError as exc:  # stdout that fails while argparse writes (the commands' own: in _main)
        print(f"deltatol: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        print(_signals.MESSAGE, file=sys.stderr, flush=True)
        return _signals.exit_status(exc)
    except Exception as exc:
        interrupt = _signals.interrupt_in(exc)
        if interrupt is None:
            raise
        print(_signals.MESSAGE, file=sys.stderr, flush=True)
        return _signals.exit_status(interrupt)
    finally:
        sys.stdout = real
        if argv is None:  # the process's own command line: the process ends next
            _signals.until_exit()
        else:
            _signals.restore(previous)


def _flush(guard: _Stdout) -> bool:
    """Flush the command's stdout; False (one error line printed) if it cannot be written."""
    try:
        guard.flush()
    except DeltatolError as exc:
        print(f"deltatol: error: {exc}", file=sys.stderr)
        return False
    return True


#: the commands that run deltatol's numba kernels: their first run says that it compiles them
COMPILING = frozenset({"analyze", "allocate", "calibrate", "check", "compensate", "reproduce", "study", "variants"})


def _announce_compiling(args: argparse.Namespace) -> bool:
    """Start the first run's compile notice (:mod:`deltatol._compiled`) for a command that runs
    kernels and is not ``--quiet``; True if it was started."""
    func = getattr(args, "func", None)
    if getattr(args, "quiet", False) or func is None or func.__module__.rsplit(".", 1)[-1] not in COMPILING:
        return False
    from deltatol import _compiled

    _compiled.announce()
    return True


def _main(argv: Sequence[str] | None) -> int:
    import contextlib

    from deltatol.io.output import lock_dir

    parser = build_parser()
    args = parser.parse_args(join_negative_values(parser, sys.argv[1:] if argv is None else argv))
    shown = warnings.showwarning

    def show(message: Warning | str, category: type[Warning], *rest: object, **named: object) -> None:
        """deltatol's own warnings as one line, like its errors; others as Python shows them."""
        if issubclass(category, DeltatolWarning):
            print(f"deltatol: warning: {message}", file=sys.stderr)
        else:
            shown(message, category, *rest, **named)  # type: ignore[arg-type]

    warnings.showwarning = show
    announced = completed = False
    try:
        check_options(args)
        check_paths(args)
        announced = _announce_compiling(args)
        # a command that writes a folder holds its lock for the whole run, computing included
        with lock_dir(args.out) if getattr(args, "out", None) else contextlib.nullcontext():
            args.func(args)
        completed = True
    except DeltatolError as exc:
        print(f"deltatol: error: {exc}", file=sys.stderr)
        return 2
    finally:
        warnings.showwarning = shown
        if announced:  # the notice ends with its command; the total only for one that ran to its end
            from deltatol import _compiled

            _compiled.finish(total=completed)
    return 0
