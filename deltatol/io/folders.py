"""Result folders built beside their place and swapped in whole (:func:`atomic_dir`), or opened
to be written into (:func:`open_dir`); what a finished folder holds is sealed as deltatol's."""

from __future__ import annotations

import contextlib
import ctypes
import errno
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

from deltatol.io.files import json_line, prepare_dir, write_text
from deltatol.io.locks import OutputLockedError, lock_dir
from deltatol.io.marks import (
    MARK_FILE,
    MARK_VALUE,
    WRITE_ERRNOS,
    OutputError,
    _attr,
    _dir_is_ours,
    _failed,
    _lstat,
    _target,
    _umask,
    _walk,
    check_dir,
    mark,
)


def seal(folder: Path) -> None:
    """Mark everything in ``folder`` (a folder deltatol has just built: all it holds is deltatol's),
    so that a later check tells it from what a user adds (:func:`foreign_entries`). Where the
    file system keeps no user attributes, the folder's mark file lists it instead."""
    entries = [[kind, rel] for kind, rel in _walk(folder) if rel != MARK_FILE]
    if _attr(folder) is None:
        listing = MARK_VALUE.decode() + "\n" + json_line({"entries": entries}) + "\n"
        write_text(folder / MARK_FILE, listing)
        return
    for kind, rel in entries:
        path = folder / rel
        if kind != "o" and _attr(path) is not True:  # a link is never followed to mark its target
            mark(path)


@contextlib.contextmanager
def atomic_dir(path: str | Path, marker: str = "") -> Iterator[Path]:
    """Build a result folder beside ``path`` and swap it in whole on success.

    Yields the build folder, a hidden ``.NAME.*.partial`` sibling carrying deltatol's mark. On
    success it takes the place of ``path`` (exchanged in one step where the file system allows
    it); on an error it is removed and ``path`` keeps what it held; after a kill the next run on
    ``path`` removes it. The folder's lock (:func:`lock_dir`) is held meanwhile. An existing
    ``path`` is replaced only if it is empty or a folder deltatol made (:func:`check_dir`), and
    ``marker`` names a file that it must then hold (``summary.json``: a folder of this kind).
    """
    target = _target(path)
    with lock_dir(target):
        with contextlib.suppress(OSError):
            if Path.cwd().is_relative_to(target):
                raise OutputError(target, "it holds the current folder, which cannot be replaced; give another")
        check_dir(target, marker, replace=True)
        try:
            build = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.", suffix=".partial"))
        except OSError as exc:
            raise _failed(target, exc) from None
        try:
            mark(build)
            try:
                yield build
                seal(build)  # last: all it holds is deltatol's, for the next run's check_dir
            except OSError as exc:  # a write into the folder that could not be stored
                if exc.errno in WRITE_ERRNOS:
                    raise _failed(target, exc) from None
                raise
            except OutputError as exc:  # named by the folder the user gave, not the hidden one being built
                if not exc.path.is_relative_to(build) or isinstance(exc, OutputLockedError):
                    raise
                raise OutputError(target, f"{exc.path.relative_to(build)}: {exc.detail}") from None
            try:
                os.chmod(build, 0o777 & ~_umask())
                check_dir(target, marker, replace=True)  # again: something put there while the folder was built
                _swap_in(build, target)
            except OSError as exc:  # e.g. an immutable folder: it stays as it was, nothing beside it
                raise _failed(target, exc, "cannot replace it: ") from None
        finally:
            left = _lstat(build)
            if left is not None and stat.S_ISDIR(left.st_mode):
                shutil.rmtree(build, ignore_errors=True)  # the half-built folder, or the old one after a swap


def open_dir(path: str | Path) -> Path:
    """The folder ``path`` that a run writes into (not replaced whole: ``reproduce``'s results).

    Made and marked if missing; an existing one must be a folder deltatol made, or empty (it is
    then marked), else :class:`OutputError` (:func:`check_dir`). Call with its lock held.
    """
    target = check_dir(path)
    try:
        if _lstat(target) is None:
            prepare_dir(target.parent)
            target.mkdir()
            mark(target)
        elif not _dir_is_ours(target):
            mark(target)  # check_dir found it empty: nothing of anyone's is in it
    except OSError as exc:
        raise _failed(target, exc) from None
    return target


def _swap_in(build: Path, target: Path) -> None:
    """Move the folder ``build`` to ``target``; an existing ``target`` ends up at ``build``."""
    if not os.path.lexists(target):
        os.replace(build, target)
        return
    if _exchange(build, target):
        return
    old = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.", suffix=".old"))
    previous = old / "previous"
    try:
        mark(old)
        os.replace(target, previous)  # a kill from here to the next line: put back by _recover
        os.replace(build, target)
    except BaseException:  # a folder that cannot be moved (immutable, busy), or a signal: as it was
        if os.path.lexists(previous) and not os.path.lexists(target):
            os.replace(previous, target)
        if not os.path.lexists(previous):
            shutil.rmtree(old, ignore_errors=True)
        raise
    os.replace(previous, build)
    shutil.rmtree(old)  # empty but for a mark file where no attributes are kept


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Exchange two paths in one step (Linux ``renameat2(RENAME_EXCHANGE)``); False where unsupported."""
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (AttributeError, OSError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.EOPNOTSUPP, errno.EXDEV, errno.EPERM):
        return False
    raise OSError(code, os.strerror(code), str(b))
