"""Result files and folders written whole: a reader sees the old version or the new one, never a mix;
and nothing deltatol did not make is ever replaced, rewritten or removed.

- Everything deltatol makes carries its mark, set when it is made (:func:`mark`): the extended
  attribute ``user.deltatol`` on the folder or file; where the file system keeps no user
  attributes, a folder holds a ``.deltatol`` file instead. An HTML page deltatol writes also
  names it in ``<meta name="generator">`` (:data:`GENERATOR_META`).
- A file is written to a hidden temporary ``.NAME.*.tmp`` beside it (held with ``flock`` while it
  is written), then moved over ``NAME`` with ``os.replace`` (:func:`atomic_open`). An existing
  ``NAME`` is replaced only if it is a regular file deltatol wrote (:func:`check_file`): never a
  user's file, a symbolic link, a folder, a device or a FIFO.
- A folder is built beside as a hidden ``.NAME.*.partial`` and swapped in at the end, in one step
  where the file system allows it (:func:`atomic_dir`). An existing folder is replaced only if it
  is empty or deltatol made it (:func:`check_dir`); a symbolic link is never replaced.
- A folder being written is locked (``flock`` on ``.NAME.lock`` beside it, holding the writer's
  pid) for the whole run (:func:`lock_dir`): a second writer is refused with
  :class:`OutputLockedError`. The lock is opened without following a symbolic link and must be a
  regular file of deltatol's. The leftovers of a killed run on that folder (``.NAME.*.partial``,
  ``.NAME.*.old``, ``.NAME.*.tmp`` whose lock is not held) are removed when the next run takes
  the lock, if they carry deltatol's mark; a folder a kill left moved aside is put back first.
- When a folder is built, everything in it gets deltatol's mark (:func:`seal`; where the file
  system keeps no user attributes, the ``.deltatol`` file lists it). A folder is replaced only if
  it holds nothing else (:func:`check_dir` with ``replace``): a file a user saved into it (or
  rewrote in a new file) is never removed with it; a mark file without a list (an older
  deltatol's) is refused too, since nothing proves what is in the folder.
- Every JSON file deltatol writes is standard JSON (:func:`write_json`): a number that is not
  finite is written as ``null``.
- A write that fails in the operating system (a full disk, a quota, an I/O error) is an
  :class:`OutputError` naming the path and the cause; the previous output stays whole.
"""

from __future__ import annotations

import contextlib
import csv
import ctypes
import errno
import fcntl
import json
import math
import os
import re
import shutil
import stat
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import IO, Any

from deltatol.errors import DeltatolError

#: the suffixes of the hidden siblings a write leaves while it runs (and a kill leaves behind)
LEFTOVER_SUFFIXES = (".partial", ".old", ".tmp")
#: the extended attribute that marks what deltatol made, and its value
MARK_ATTR = "user.deltatol"
MARK_VALUE = b"made by deltatol"
#: the mark of a folder where the file system keeps no user attributes
MARK_FILE = ".deltatol"
#: the mark an HTML page deltatol writes carries in its head (it survives a copy that drops attributes)
GENERATOR_META = '<meta name="generator" content="deltatol">'
#: how many foreign entries a refusal names (the rest are counted)
_NAMED = 5
#: the largest mark-file list read [bytes] (a folder of 10^5 files lists in a few MB)
_LISTING_BYTES = 64 << 20
#: errors of the operating system that mean "the data could not be stored" (not a bad path)
WRITE_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EIO, errno.EFBIG, errno.EROFS})
#: errors of setxattr that mean the file system keeps no user attributes here
_NO_XATTR = frozenset({errno.ENOTSUP, errno.EOPNOTSUPP, errno.EPERM})


class OutputError(DeltatolError):
    """An output folder or file that cannot be written."""

    def __init__(self, path: Path, detail: str) -> None:
        self.path = path
        self.detail = detail
        super().__init__(f"cannot write {path}: {detail}")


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


def _failed(path: Path, exc: OSError, what: str = "") -> OutputError:
    """The :class:`OutputError` for an operating-system error ``exc`` on ``path`` (its cause named)."""
    cause = exc.strerror or str(exc)
    if exc.errno is not None and exc.errno in WRITE_ERRNOS:
        cause += "; the previous output, if any, is kept as it was"
    return OutputError(path, f"{what}{cause}")


def prepare_dir(path: str | Path) -> Path:
    """Create the output folder (and parents); raise :class:`OutputError` if it cannot be written.

    Folders made here are containers (the parent of an output), not outputs: they carry no mark.
    """
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise _failed(out, exc) from None
    if not os.access(out, os.W_OK):
        raise OutputError(out, "the folder is not writable")
    return out


# --------------------------------------------------------------------------- marks


def mark(path: str | Path, fd: int | None = None) -> None:
    """Mark the folder or file ``path`` (open as ``fd``, if given) as made by deltatol.

    Called on everything deltatol makes, as it is made. Where the file system keeps no user
    attributes a folder gets a ``.deltatol`` file instead and a file goes unmarked (it is then
    never removed as a leftover, and replaced only inside a folder of deltatol's).
    """
    target = Path(path)
    try:
        os.setxattr(target if fd is None else fd, MARK_ATTR, MARK_VALUE)
        return
    except OSError as exc:
        if exc.errno not in _NO_XATTR:
            raise _failed(target, exc, "cannot mark it as deltatol's: ") from None
    if fd is None and stat.S_ISDIR(os.lstat(target).st_mode):
        try:
            made = os.open(target / MARK_FILE, os.O_WRONLY | os.O_CREAT | os.O_NOFOLLOW, 0o644)
            os.write(made, MARK_VALUE + b"\n")
            os.close(made)
        except OSError as exc:
            raise _failed(target, exc, "cannot mark it as deltatol's: ") from None


def _attr(path: Path) -> bool | None:
    """True if ``path`` (not followed) has deltatol's attribute, False if not, None if the file
    system keeps no user attributes."""
    try:
        return os.getxattr(path, MARK_ATTR, follow_symlinks=False) == MARK_VALUE
    except OSError as exc:
        return None if exc.errno in (errno.ENOTSUP, errno.EOPNOTSUPP) else False


def _lstat(path: Path) -> os.stat_result | None:
    try:
        return os.lstat(path)
    except (FileNotFoundError, NotADirectoryError):  # no such path, or a file stands where a folder would
        return None


def _dir_is_ours(path: Path) -> bool:
    """True if ``path`` is a real folder (not a link) that deltatol made."""
    st = _lstat(path)
    if st is None or not stat.S_ISDIR(st.st_mode):
        return False
    if _attr(path):
        return True
    inside = _lstat(path / MARK_FILE)
    return inside is not None and stat.S_ISREG(inside.st_mode)


def _head(path: Path, size: int = 4096) -> bytes:
    """The first ``size`` bytes of the regular file ``path``, opened without following a link or blocking."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError:
        return b""
    try:
        return os.read(fd, size) if stat.S_ISREG(os.fstat(fd).st_mode) else b""
    except OSError:
        return b""
    finally:
        os.close(fd)


def _file_is_ours(path: Path) -> bool:
    """True if ``path`` is a regular file (not a link) that deltatol wrote: its attribute, the
    generator tag of a page of deltatol's, or (where no attributes are kept) a folder of deltatol's."""
    st = _lstat(path)
    if st is None or not stat.S_ISREG(st.st_mode):
        return False
    attr = _attr(path)
    if attr:
        return True
    if GENERATOR_META.encode() in _head(path):
        return True
    return attr is None and _dir_is_ours(path.parent)


def _kind(st: os.stat_result) -> str:
    """What a path that is not a regular file or a folder is, in words."""
    mode = st.st_mode
    if stat.S_ISLNK(mode):
        return "symbolic link"
    if stat.S_ISFIFO(mode):
        return "FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "socket"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "device"
    return "special file"


def _link_text(path: Path) -> str:
    with contextlib.suppress(OSError):
        return f" (to {os.readlink(path)})"
    return ""


def check_file(path: str | Path) -> Path:
    """Refuse (:class:`OutputError`) to write the file ``path`` over anything but a regular file
    that deltatol wrote; a missing ``path`` is fine. Returns ``path`` made absolute."""
    target = _check_name(Path(os.path.abspath(os.fspath(path))))
    st = _lstat(target)
    if st is None:
        return target
    if stat.S_ISLNK(st.st_mode):
        raise OutputError(
            target,
            f"it is a symbolic link{_link_text(target)}: deltatol does not write through links; give the file's "
            "own path or another name",
        )
    if stat.S_ISDIR(st.st_mode):
        raise OutputError(target, "it is a folder; name the file to write, e.g. scene.html")
    if not stat.S_ISREG(st.st_mode):
        raise OutputError(target, f"it is a {_kind(st)}, not a regular file: it is not replaced; give a file name")
    if not _file_is_ours(target):
        raise OutputError(
            target,
            "it is a file that deltatol did not write (it carries no mark of deltatol's): it is not replaced; "
            "choose another name, or remove it",
        )
    return target


def _is_our_leftover(path: Path) -> bool:
    """True if ``path`` is named like a leftover and deltatol made it (a real folder or a regular file)."""
    if _leftover_name(path.name) is None:
        return False
    st = _lstat(path)
    return st is not None and (_dir_is_ours(path) or (stat.S_ISREG(st.st_mode) and _attr(path) is True))


def check_dir(path: str | Path, marker: str = "", replace: bool = False) -> Path:
    """Refuse (:class:`OutputError`) to replace ``path`` unless it is missing, an empty folder or a
    folder deltatol made (holding ``marker``, if given: a folder of that kind); never a symbolic
    link or a file. Leftovers of deltatol's inside do not make a folder non-empty. With
    ``replace`` (the folder is to be replaced whole, not written into), a folder of deltatol's
    must also hold nothing deltatol did not make there (:func:`foreign_entries`).
    Returns ``path`` made absolute."""
    target = _target(path)
    st = _lstat(target)
    if st is None:
        return target
    if stat.S_ISLNK(st.st_mode):
        raise OutputError(
            target,
            f"it is a symbolic link{_link_text(target)}: deltatol replaces only a folder in its own place; give the "
            "folder it points to, or another name",
        )
    if not stat.S_ISDIR(st.st_mode):
        what = "file" if stat.S_ISREG(st.st_mode) else _kind(st)
        raise OutputError(target, f"it is an existing {what}, not a folder; name a folder to write into")
    try:
        entries = [e for e in os.listdir(target) if not _is_our_leftover(target / e)]
    except OSError as exc:
        raise _failed(target, exc) from None
    if not entries:
        return target
    ours = _dir_is_ours(target)
    held = _lstat(target / marker) if marker else None
    of_kind = not marker or (held is not None and stat.S_ISREG(held.st_mode))
    if ours and of_kind:
        if replace:
            _check_foreign(target)
        return target
    missing = ([] if of_kind else [f"no {marker}"]) + ([] if ours else ["no mark that deltatol made it"])
    why = "not an output folder of deltatol's" if not ours else "a deltatol folder of another kind"
    raise OutputError(
        target,
        f"it is a folder that holds files but {' and '.join(missing)} ({why}): it is not replaced; choose a new "
        "or empty folder, or remove it",
    )


def _walk(root: Path, skip: set[str] | None = None) -> Iterator[tuple[str, str]]:
    """``(kind, relative path)`` of everything under the folder ``root``, links not followed:
    kind ``d`` a folder, ``f`` a regular file, ``o`` anything else. A folder the caller adds to
    ``skip`` when it is yielded is not entered (one name is enough for a foreign folder)."""
    pending = [("", root)]
    while pending:
        prefix, folder = pending.pop()
        with os.scandir(folder) as scan:
            found = sorted(scan, key=lambda e: e.name)
        for entry in found:
            rel = prefix + entry.name
            if entry.is_dir(follow_symlinks=False):
                yield "d", rel
                if skip is None or rel not in skip:
                    pending.append((rel + "/", Path(entry.path)))
            else:
                yield ("f" if entry.is_file(follow_symlinks=False) else "o"), rel


def seal(folder: Path) -> None:
    """Mark everything in ``folder`` (a folder deltatol has just built: all it holds is deltatol's),
    so that a later check tells it from what a user adds (:func:`foreign_entries`). Where the
    file system keeps no user attributes, the folder's mark file lists it instead."""
    entries = [[kind, rel] for kind, rel in _walk(folder) if rel != MARK_FILE]
    if _attr(folder) is None:
        listing = MARK_VALUE.decode() + "\n" + json.dumps({"entries": entries}) + "\n"
        write_text(folder / MARK_FILE, listing)
        return
    for kind, rel in entries:
        path = folder / rel
        if kind != "o" and _attr(path) is not True:  # a link is never followed to mark its target
            mark(path)


def _listing(folder: Path) -> set[tuple[str, str]] | None:
    """What the mark file of ``folder`` lists (no user attributes kept), or None without a list."""
    text = _head(folder / MARK_FILE, _LISTING_BYTES).decode(errors="replace")
    try:
        return {(str(k), str(r)) for k, r in json.loads(text.partition("\n")[2])["entries"]}
    except (ValueError, TypeError, KeyError):  # no list (an older deltatol's mark), or cut short
        return None


def foreign_entries(folder: str | Path) -> list[str] | None:
    """What the folder ``folder`` of deltatol's holds that deltatol did not make there (relative
    paths; a foreign folder named once, not entered): entries without deltatol's mark or, where no
    user attributes are kept, not in the list of its mark file (None if it has no list).
    Leftovers of deltatol's and its mark file are not foreign."""
    root = Path(folder)
    listed = _listing(root) if _attr(root) is None else set()
    if listed is None:
        return None
    foreign: list[str] = []
    skip: set[str] = set()
    for kind, rel in _walk(root, skip):
        path = root / rel
        made = (kind, rel) in listed if _attr(path) is None else _attr(path) is True and kind != "o"
        if rel == MARK_FILE or made:
            continue
        skip.add(rel)  # a foreign folder, or a leftover of deltatol's: not entered
        if not _is_our_leftover(path):
            foreign.append(rel)
    return foreign


def _check_foreign(target: Path) -> None:
    """Refuse (:class:`OutputError`) to replace the folder ``target`` of deltatol's if it holds
    anything deltatol did not make there, or (no user attributes kept) has no list of it."""
    try:
        foreign = foreign_entries(target)
    except OSError as exc:
        raise _failed(target, exc) from None
    if foreign is None:
        raise OutputError(
            target,
            f"it is a folder of deltatol's whose {MARK_FILE} does not list the files it wrote (an older deltatol "
            "made it), so nothing shows that all it holds is deltatol's: it is not replaced; move what you want to "
            "keep out of it and remove it, or choose another output folder",
        )
    if foreign:
        shown = ", ".join(foreign[:_NAMED]) + (f" and {len(foreign) - _NAMED} more" if len(foreign) > _NAMED else "")
        raise OutputError(
            target,
            f"it holds files that deltatol did not write ({shown}): it is not replaced; move them out of it, or "
            "choose another output folder",
        )


# --------------------------------------------------------------------------- files


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", newline: str | None = None) -> Iterator[IO]:  # type: ignore[type-arg]
    """Open a temporary file beside ``path``; on success it replaces ``path``, on error it is removed.

    An existing ``path`` must be a regular file deltatol wrote (:func:`check_file`). The
    temporary file carries deltatol's mark and is locked (``flock``) while it is open, so that a
    cleanup of leftovers (:func:`clean_leftovers`) never removes a file that is being written.
    A full disk (or another storage error) is an :class:`OutputError` naming ``path``.
    """
    target = Path(path)
    check_file(target)
    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as exc:
        raise _failed(target, exc) from None
    in_body = False
    try:
        mark(tmp, fd)
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        with os.fdopen(fd, mode, newline=newline) as handle:
            in_body = True
            yield handle
            in_body = False
            handle.flush()
            os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600; give the file the usual permissions
            check_file(target)  # again: a link or a user's file put there while this one was written
            os.replace(tmp, target)  # still locked: the lock goes with the file descriptor
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if in_body and exc.errno not in WRITE_ERRNOS:
            raise  # the block's own error (not one of storing the data)
        raise _failed(target, exc) from None
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_text(path: str | Path, text: str) -> Path:
    """Write ``text`` to ``path`` whole (:func:`atomic_open`)."""
    with atomic_open(path) as handle:
        handle.write(text)
    return Path(path)


def _finite(value: Any) -> Any:
    """``value`` (dicts, lists, tuples, numbers; numpy values as Python's) with every number that
    is not finite (NaN, +-inf) replaced by None (JSON's ``null``)."""
    if type(value).__module__ == "numpy":
        value = value.tolist()  # a numpy scalar or array as Python numbers and lists
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {key: _finite(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(item) for item in value]
    return value


def json_text(data: object) -> str:
    """``data`` as standard JSON text (indented, a final newline): a number that is not finite is
    ``null`` (bare ``NaN``/``Infinity`` is not JSON, and readers refuse it)."""
    return json.dumps(_finite(data), indent=2, allow_nan=False) + "\n"


def write_json(path: str | Path, data: object) -> Path:
    """Write ``data`` to ``path`` whole as standard JSON (:func:`json_text`); every JSON file
    deltatol writes goes through here."""
    return write_text(path, json_text(data))


def write_csv(path: str | Path, header: Sequence[str], rows: Iterable[Sequence[object]]) -> Path:
    """Write a CSV table (a header row, then ``rows``) to ``path`` whole (:func:`atomic_open`).

    A cell with no value (a NaN or infinite number: a pose that was not solved, whose row says
    why) is left empty, as spreadsheets and CSV readers take a missing value; ``nan`` is no
    number in the grammar deltatol reads (``units.NUMBER``) and would not read back."""
    with atomic_open(path, newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows([_cell(value) for value in row] for row in rows)
    return Path(path)


def _cell(value: object) -> object:
    """``value`` for a CSV cell: a non-finite float (numpy's too) as an empty cell."""
    floating = isinstance(value, float) or getattr(getattr(value, "dtype", None), "kind", "") == "f"
    if floating and not math.isfinite(float(value)):  # type: ignore[arg-type]
        return ""
    return value


def write_xlsx(path: str | Path, sheet: str, header: Sequence[str], rows: Iterable[Sequence[object]]) -> Path:
    """An Excel workbook of one sheet, streamed row by row and written atomically.

    XlsxWriter's ``constant_memory`` mode keeps one row in memory; its temporary files go to a
    hidden ``.NAME.*.tmp`` folder beside ``path`` (inside the result folder being built, not
    /tmp), removed at the end and, after a kill, by the next run's cleanup. Numbers are written
    with 16 significant digits (XlsxWriter's format: within 5e-16 of the value, relatively).
    """
    import xlsxwriter

    target = Path(path)
    try:
        spool = tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as exc:
        raise _failed(target, exc) from None
    try:
        mark(spool)
        held = os.open(spool, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
        try:
            fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)  # in use: not a leftover
            with atomic_open(target, "wb") as handle:
                try:
                    book = xlsxwriter.Workbook(handle, {"constant_memory": True, "tmpdir": spool})
                    ws = book.add_worksheet(sheet)
                    ws.write_row(0, 0, list(header))
                    for r, row in enumerate(rows, start=1):
                        ws.write_row(r, 0, row)
                    book.close()
                except OSError as exc:  # the spool's files are XlsxWriter's own: a full disk there too
                    if exc.errno in WRITE_ERRNOS:
                        raise _failed(target, exc) from None
                    raise
        finally:
            os.close(held)
    finally:
        shutil.rmtree(spool, ignore_errors=True)
    return target


#: resolution of the saved figures [dots per inch]; ``figure_dpi`` changes it for a block
FIGURE_DPI = 130


@contextlib.contextmanager
def figure_dpi(dpi: int) -> Iterator[None]:
    """Save figures at ``dpi`` inside the block (``reproduce --quick``: coarse, faster figures)."""
    global FIGURE_DPI
    before, FIGURE_DPI = FIGURE_DPI, dpi
    try:
        yield
    finally:
        FIGURE_DPI = before


def save_figure(fig: object, path: str | Path) -> Path:
    """Save a matplotlib figure as PNG atomically, at ``FIGURE_DPI``."""
    with atomic_open(path, "wb") as handle:
        fig.savefig(handle, format="png", dpi=FIGURE_DPI, bbox_inches="tight")  # type: ignore[attr-defined]
    return Path(path)


def remove_file(path: str | Path) -> None:
    """Remove the file ``path`` if it exists; only a regular file deltatol wrote (:func:`check_file`)."""
    target = check_file(path)
    try:
        os.unlink(target)
    except FileNotFoundError:
        pass
    except OSError as exc:
        raise _failed(target, exc, "cannot remove it: ") from None


# --------------------------------------------------------------------------- folder locks

#: locks this process holds: lock file -> (descriptor, nesting depth)
_HELD: dict[Path, tuple[int, int]] = {}
#: what a lock of deltatol's holds: its writer's pid (or nothing yet)
_PID_TEXT = re.compile(rb"\s*\d*\s*")


def _target(path: str | Path) -> Path:
    """``path`` made absolute (without resolving symbolic links); the root and '' are refused."""
    target = Path(os.path.abspath(os.fspath(path)))
    if not target.name:
        raise OutputError(target, "the file system's root cannot be an output folder")
    return _check_name(target)


#: [bytes] what the hidden siblings of an output add to its name (``.NAME.XXXXXXXX.partial``)
_SIBLING_BYTES = 18


def _check_name(target: Path) -> Path:
    """``target``, refused (:class:`OutputError`) if its name leaves no room for the hidden
    siblings deltatol writes beside it (the file system's longest name, usually 255 bytes)."""
    try:
        longest = os.pathconf(target.parent, "PC_NAME_MAX")
    except (OSError, ValueError):
        longest = 255
    size = len(os.fsencode(target.name))
    if size + _SIBLING_BYTES > longest:
        raise OutputError(
            target,
            f"its name is {size} bytes long; the file system takes names of at most {longest} bytes and deltatol "
            f"writes beside it under its name and {_SIBLING_BYTES} more: give a name of at most "
            f"{longest - _SIBLING_BYTES} bytes",
        )
    return target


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


def _leftover_name(entry: str) -> str | None:
    """NAME of a hidden ``.NAME.XXXX.partial|old|tmp`` entry, else None."""
    if not entry.startswith(".") or not entry.endswith(LEFTOVER_SUFFIXES):
        return None
    parts = entry[1:].rsplit(".", 2)
    return parts[0] if len(parts) == 3 and parts[0] else None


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


# --------------------------------------------------------------------------- folders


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


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask
