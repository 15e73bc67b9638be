"""What deltatol made, and the rule that nothing else is ever replaced: marks, checks, refusals.

Everything deltatol makes carries its mark (:func:`mark`): the extended attribute
``user.deltatol``, or where the file system keeps no user attributes a ``.deltatol`` file in the
folder (listing what the folder holds once it is sealed). :func:`check_file` and
:func:`check_dir` refuse, with an :class:`OutputError`, to replace anything that is not
deltatol's: a user's file or folder, a symbolic link, a device, a FIFO.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import stat
from collections.abc import Iterator
from pathlib import Path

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
#: [bytes] what the hidden siblings of an output add to its name (``.NAME.XXXXXXXX.partial``)
_SIBLING_BYTES = 18


class OutputError(DeltatolError):
    """An output folder or file that cannot be written."""

    def __init__(self, path: Path, detail: str) -> None:
        self.path = path
        self.detail = detail
        super().__init__(f"cannot write {path}: {detail}")


def _failed(path: Path, exc: OSError, what: str = "") -> OutputError:
    """The :class:`OutputError` for an operating-system error ``exc`` on ``path`` (its cause named)."""
    cause = exc.strerror or str(exc)
    if exc.errno is not None and exc.errno in WRITE_ERRNOS:
        cause += "; the previous output, if any, is kept as it was"
    return OutputError(path, f"{what}{cause}")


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


def _target(path: str | Path) -> Path:
    """``path`` made absolute (without resolving symbolic links); the root and '' are refused."""
    target = Path(os.path.abspath(os.fspath(path)))
    if not target.name:
        raise OutputError(target, "the file system's root cannot be an output folder")
    return _check_name(target)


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


def _leftover_name(entry: str) -> str | None:
    """NAME of a hidden ``.NAME.XXXX.partial|old|tmp`` entry, else None."""
    if not entry.startswith(".") or not entry.endswith(LEFTOVER_SUFFIXES):
        return None
    parts = entry[1:].rsplit(".", 2)
    return parts[0] if len(parts) == 3 and parts[0] else None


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


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask
