"""The write lock of an output folder, and the leftovers of killed runs it clears.

A folder being written is locked (``flock`` on ``.NAME.lock`` beside it, holding the writer's
pid) for the whole run (:func:`lock_dir`); a second writer is refused with
:class:`OutputLockedError`. Taking the lock removes what killed runs on that folder left
(:func:`clean_leftovers`), if it carries deltatol's mark.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import re
import shutil
import stat
from collections.abc import Iterator
from pathlib import Path

from deltatol.io.files import prepare_dir
from deltatol.io.marks import (
    OutputError,
    _attr,
    _dir_is_ours,
    _failed,
    _head,
    _is_our_leftover,
    _kind,
    _leftover_name,
    _lstat,
    _target,
    _umask,
    mark,
)


class OutputLockedError(OutputError):
    """An output folder that another run is writing (it holds the folder's lock)."""

    def __init__(self, path: Path, pid: int | None) -> None:
        self.pid = pid
        holder = f"pid {pid}" if pid is not None else "pid unknown"
        super().__init__(
            path,
            f"another deltatol run ({holder}) is writing it (lock {_lock_path(path)}); wait for that run to end "
            "or choose another output folder",
        )


#: locks this process holds: lock file -> (descriptor, nesting depth)
_HELD: dict[Path, tuple[int, int]] = {}
#: what a lock of deltatol's holds: its writer's pid (or nothing yet)
_PID_TEXT = re.compile(rb"\s*\d*\s*")


def _lock_path(target: Path) -> Path:
    return target.parent / f".{target.name}.lock"


def _open_lock(lock: Path, target: Path) -> int:
    """A descriptor on the lock file ``lock`` of ``target`` (made, and marked, if missing).

    Opened without following a link or blocking; refused (:class:`OutputError`) unless it is a
    regular file with one name that holds a pid or nothing (a lock of deltatol's), so that writing
    the pid never truncates a file behind a link or a user's file of that name.
    """
    st = _lstat(lock)
    if st is not None and not stat.S_ISREG(st.st_mode):
        raise OutputError(
            target,
            f"its lock {lock} is a {_kind(st) if not stat.S_ISDIR(st.st_mode) else 'folder'}, not a regular file; "
            "deltatol does not open it: remove it, or choose another output folder",
        )
    flags = os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC
    try:
        fd = os.open(lock, flags, 0o666 & ~_umask())
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise OutputError(
                target, f"its lock {lock} is a symbolic link; deltatol does not follow it: remove it"
            ) from None
        raise _failed(target, exc, f"cannot create its lock {lock}: ") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode) or st.st_nlink != 1:
            what = "not a regular file" if not stat.S_ISREG(st.st_mode) else "a file with other names (hard links)"
            raise OutputError(target, f"its lock {lock} is {what}; deltatol does not write it: remove it")
        if st.st_size == 0:
            mark(lock, fd)  # new (or left empty by a kill): deltatol's from now on
        elif _attr(lock) is not True and not (st.st_size <= 32 and _PID_TEXT.fullmatch(os.pread(fd, 32, 0))):
            raise OutputError(
                target,
                f"its lock {lock} is a file that deltatol did not write; it is not overwritten: remove it, or choose "
                "another output folder",
            )
    except BaseException:
        os.close(fd)
        raise
    return fd


def _try_lock(lock: Path, target: Path | None = None) -> int | None:
    """A descriptor holding ``lock`` (created if missing), or None if another process holds it."""
    owner = target if target is not None else lock
    while True:
        fd = _open_lock(lock, owner)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            return None
        # the holder before us may have removed the file after we opened it: lock the current one
        now = _lstat(lock)
        if now is not None and now.st_ino == os.fstat(fd).st_ino and now.st_dev == os.fstat(fd).st_dev:
            return fd
        os.close(fd)


def _release(lock: Path, fd: int) -> None:
    with contextlib.suppress(OSError):
        now = os.lstat(lock)
        held = os.fstat(fd)
        if (now.st_ino, now.st_dev) == (held.st_ino, held.st_dev):
            os.unlink(lock)  # removed while still held: a waiting writer then locks a fresh file
    os.close(fd)


def _holder(lock: Path) -> int | None:
    try:
        return int(_head(lock, 32).strip())
    except ValueError:
        return None


@contextlib.contextmanager
def lock_dir(path: str | Path) -> Iterator[Path]:
    """Hold the write lock of the output folder ``path`` for the block (re-entrant in a process).

    Taking it removes the leftovers of killed runs on ``path`` (:func:`clean_leftovers`). Raises
    :class:`OutputLockedError`, naming the folder and the holder's pid, if another process holds it.
    """
    target = _target(path)
    lock = _lock_path(target)
    if lock in _HELD:
        fd, depth = _HELD[lock]
        _HELD[lock] = (fd, depth + 1)
    else:
        prepare_dir(target.parent)
        got = _try_lock(lock, target)
        if got is None:
            raise OutputLockedError(target, _holder(lock))
        fd = got
        try:
            os.ftruncate(fd, 0)
            os.write(fd, f"{os.getpid()}\n".encode())
        except OSError as exc:
            _release(lock, fd)
            raise _failed(target, exc, f"cannot write its lock {lock}: ") from None
        _HELD[lock] = (fd, 1)
        try:
            _recover(target)
            clean_leftovers(target.parent, target.name)
        except BaseException:
            del _HELD[lock]
            _release(lock, fd)
            raise
    try:
        yield target
    finally:
        fd, depth = _HELD[lock]
        if depth > 1:
            _HELD[lock] = (fd, depth - 1)
        else:
            del _HELD[lock]
            _release(lock, fd)


def _in_use(path: Path) -> bool:
    """True if a process holds ``flock`` on ``path`` (a temporary file or folder being written)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError:
        return False
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        return True
    finally:
        os.close(fd)
    return False


def _remove(path: Path) -> None:
    """Remove a leftover of deltatol's: a real folder with what it holds, or a regular file."""
    st = _lstat(path)
    if st is None:
        return
    if stat.S_ISDIR(st.st_mode):
        shutil.rmtree(path, ignore_errors=True)  # removes links inside, never what they point to
    else:
        with contextlib.suppress(FileNotFoundError):
            path.unlink()


def clean_leftovers(folder: str | Path, name: str | None = None) -> list[Path]:
    """Remove the leftovers of killed runs in ``folder``: hidden ``.NAME.*.partial``, ``.NAME.*.old``
    and ``.NAME.*.tmp`` entries (of ``name`` only, or of every NAME) that deltatol made (they
    carry its mark) and whose writer is gone, i.e. whose ``.NAME.lock`` no other process holds
    and, for ``.tmp``, that no process has locked. Anything else of such a name is left alone.
    Returns the paths removed."""
    base = Path(folder)
    removed: list[Path] = []
    try:
        entries = sorted(os.listdir(base))
    except (FileNotFoundError, NotADirectoryError):
        return removed
    for entry in entries:
        owner = _leftover_name(entry)
        if owner is None or (name is not None and owner != name):
            continue
        path = base / entry
        if not _is_our_leftover(path):
            continue  # no proof that deltatol made it: not ours to remove
        if entry.endswith(".tmp") and _in_use(path):
            continue
        lock = base / f".{owner}.lock"
        if lock in _HELD:
            if name is None:  # ours, but not the folder this cleanup is for: its writer may be running
                continue
            _remove(path)
        else:
            try:
                fd = _try_lock(lock, base / owner)
            except OutputError:  # a lock deltatol cannot take (a link, a user's file): leave its files
                continue
            if fd is None:  # another run is writing that folder: these are its files
                continue
            try:
                _recover(base / owner)
                if os.path.lexists(path):
                    _remove(path)
            finally:
                _release(lock, fd)
        removed.append(path)
    return removed


def _recover(target: Path) -> None:
    """Put back a folder that a kill left moved aside (``.NAME.*.old/previous``) during a swap;
    only from a folder of deltatol's, and only a real folder of deltatol's."""
    if os.path.lexists(target):
        return
    for entry in sorted(os.listdir(target.parent)):
        aside = target.parent / entry
        previous = aside / "previous"
        if (
            _leftover_name(entry) == target.name
            and entry.endswith(".old")
            and _dir_is_ours(aside)
            and _dir_is_ours(previous)
        ):
            os.replace(previous, target)
            return
