"""Result files written atomically: a temporary file in the same folder, then ``os.replace``."""

from __future__ import annotations

import contextlib
import csv
import os
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import IO

from .errors import DeltatolError


class OutputError(DeltatolError):
    """An output folder or file that cannot be written."""

    def __init__(self, path: Path, detail: str) -> None:
        self.path = path
        super().__init__(f"cannot write {path}: {detail}")


def prepare_dir(path: str | Path) -> Path:
    """Create the output folder (and parents); raise :class:`OutputError` if it cannot be written."""
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(out, exc.strerror or str(exc)) from None
    if not os.access(out, os.W_OK):
        raise OutputError(out, "the folder is not writable")
    return out


@contextlib.contextmanager
def atomic_open(path: str | Path, mode: str = "w", newline: str | None = None) -> Iterator[IO]:  # type: ignore[type-arg]
    """Open a temporary file beside ``path``; on success it replaces ``path``, on error it is removed."""
    target = Path(path)
    try:
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".tmp")
    except OSError as exc:
        raise OutputError(target, exc.strerror or str(exc)) from None
    try:
        with os.fdopen(fd, mode, newline=newline) as handle:
            yield handle
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual permissions
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_text(path: str | Path, text: str) -> Path:
    with atomic_open(path) as handle:
        handle.write(text)
    return Path(path)


def write_csv(path: str | Path, header: Sequence[str], rows: Iterable[Sequence[object]]) -> Path:
    with atomic_open(path, newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows(rows)
    return Path(path)


def write_xlsx(path: str | Path, sheet: str, header: Sequence[str], rows: Iterable[Sequence[object]]) -> Path:
    """An Excel workbook of one sheet (openpyxl's streaming writer), written atomically."""
    from openpyxl import Workbook

    book = Workbook(write_only=True)
    ws = book.create_sheet(sheet)
    ws.append(list(header))
    for row in rows:
        ws.append(list(row))
    with atomic_open(path, "wb") as handle:
        book.save(handle)
    return Path(path)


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


@contextlib.contextmanager
def atomic_dir(path: str | Path) -> Iterator[Path]:
    """Build a result folder beside ``path`` and swap it in whole on success.

    On an error (or a kill) the half-built folder is a hidden ``.NAME.*.partial`` sibling that
    is removed, and ``path`` keeps what it held before: a reader sees the old folder or the
    new one, never a mixture.
    """
    import shutil

    target = Path(path)
    prepare_dir(target.parent if str(target.parent) else Path("."))
    try:
        build = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.", suffix=".partial"))
    except OSError as exc:
        raise OutputError(target, exc.strerror or str(exc)) from None
    try:
        yield build
        os.chmod(build, 0o777 & ~_umask())
        if target.exists():
            old = Path(tempfile.mkdtemp(dir=target.parent, prefix=f".{target.name}.", suffix=".old"))
            os.replace(target, old / "previous")
            os.replace(build, target)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(build, target)
    except BaseException:
        shutil.rmtree(build, ignore_errors=True)
        raise


def _umask() -> int:
    umask = os.umask(0)
    os.umask(umask)
    return umask
