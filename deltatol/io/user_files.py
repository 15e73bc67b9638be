"""Files a person hands to deltatol (descriptions, pose, measurement, tolerance and as-built files),
checked before a byte is read.

One rule for every reader: the path names a regular file (not a folder, FIFO, socket or device,
which would block or never end) of at most ``limit`` bytes (a 2 GB sparse file is refused from
its size, not read). The file is opened without blocking and checked on the opened descriptor, so
that a FIFO swapped in after a check cannot make a read hang.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from deltatol.errors import InvalidParameterError

#: [bytes] the largest file of each kind deltatol reads; a bigger one is refused with its size
MAX_TABLE_BYTES = 256 * 2**20  # pose, measurement and as-built CSV files: millions of rows
MAX_TEXT_BYTES = 16 * 2**20  # tolerance files, package manifests, YAML read by a xacro
# one URDF or xacro file: public ones are far smaller, and parsing and checking XML grows with its size
MAX_DESCRIPTION_BYTES = 8 * 2**20


class InputFileError(InvalidParameterError):
    """A file given as input that cannot be read as one: missing, not a regular file, too large.
    Names the option or argument (``name``), the path (``value``) and why."""


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "not a regular file"


def _size(n: int) -> str:
    return f"{n / 2**20:.1f} MiB" if n >= 2**20 else f"{n} bytes"


def read_bytes(path: str | os.PathLike[str], what: str, limit: int = MAX_TEXT_BYTES) -> bytes:
    """The bytes of the regular file ``path`` (at most ``limit`` of them).

    ``what`` names the file in errors (``--poses``, ``tolerance file``). Raises
    :class:`InputFileError` for a missing or unreadable path, anything but a regular file, and a
    file over ``limit`` bytes, before reading it.
    """
    if not isinstance(path, (str, os.PathLike)) or isinstance(path, bytes):
        raise InputFileError(what, path, "a file path (str or pathlib.Path) was expected")
    file = Path(path)
    try:
        fd = os.open(file, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as exc:
        raise InputFileError(what, str(file), f"cannot open it ({exc.strerror or exc})") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise InputFileError(what, str(file), f"it is {_kind(info.st_mode)}; give a regular file")
        if info.st_size > limit:
            raise InputFileError(
                what, str(file), f"it holds {_size(info.st_size)}, more than the {_size(limit)} deltatol reads"
            )
        chunks: list[bytes] = []
        total = 0
        while True:
            chunk = os.read(fd, min(1 << 20, limit + 1 - total))
            if not chunk:
                break
            chunks.append(chunk)
            total += len(chunk)
            if total > limit:  # grew while being read
                raise InputFileError(what, str(file), f"it holds more than the {_size(limit)} deltatol reads")
        return b"".join(chunks)
    except OSError as exc:
        raise InputFileError(what, str(file), f"cannot read it ({exc.strerror or exc})") from None
    finally:
        os.close(fd)


def read_text(path: str | os.PathLike[str], what: str, limit: int = MAX_TEXT_BYTES, encoding: str = "utf-8-sig") -> str:
    """The text of the regular file ``path`` (see :func:`read_bytes`); a UTF-8 byte-order mark is
    dropped. Raises :class:`InputFileError` if it is not text in ``encoding``."""
    data = read_bytes(path, what, limit)
    if b"\x00" in data and encoding.startswith("utf-8"):
        raise InputFileError(what, str(path), "it holds binary data (NUL bytes), not text")
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as exc:
        raise InputFileError(what, str(path), f"it is not {encoding} text ({exc.reason} at byte {exc.start})") from None
