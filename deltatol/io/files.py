"""Files written whole: a temporary sibling, locked while written, moved over the file at the end.

The plain writers (:func:`write_text`, :func:`write_json`, :func:`write_csv`,
:func:`write_xlsx`, :func:`save_figure`) all go through :func:`atomic_open`, which replaces only
a regular file deltatol wrote (:func:`deltatol.io.marks.check_file`).
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import IO, Any, Protocol

from deltatol.io.marks import WRITE_ERRNOS, OutputError, _failed, _umask, check_file, mark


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


def json_line(data: object) -> str:
    """``data`` as one line of standard JSON (a mark file's list; :func:`json_text` otherwise)."""
    return json.dumps(_finite(data), allow_nan=False)


def write_json(path: str | Path, data: object) -> Path:
    """Write ``data`` to ``path`` whole as standard JSON (:func:`json_text`); every JSON file
    deltatol writes goes through here."""
    return write_text(path, json_text(data))


def write_csv(path: str | Path, header: Sequence[str], rows: Iterable[Sequence[object]]) -> Path:
    """Write a CSV table (a header row, then ``rows``) to ``path`` whole (:func:`atomic_open`).

    Give numbers as numbers, not as formatted text: every float (numpy's too) is written with
    round-trip precision (:func:`csv_number`, the shortest text that reads back as the same
    float), so that a program reading the file gets the values the run computed; a person's
    view (a report, a summary line) rounds. A cell with no value (a NaN or infinite number: a
    pose that was not solved, whose row says why) is left empty, as spreadsheets and CSV readers
    take a missing value; ``nan`` is no number in the grammar deltatol reads (``units.NUMBER``)
    and would not read back."""
    with atomic_open(path, newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        writer.writerows([_cell(value) for value in row] for row in rows)
    return Path(path)


def write_csv_columns(path: str | Path, header: Sequence[str], columns: Sequence[object]) -> Path:
    """Write a CSV table given by columns (one per header name, equally long) to ``path`` whole:
    the same text as :func:`write_csv` of the rows, formatted a column at a time.

    A numpy float column is written as :func:`csv_number` writes each value (``repr`` of the
    float64: round-trip precision; NaN and +-inf empty); an integer or bool column as Python's
    ``str``; any other column (a list of text, mixed values) cell by cell as :func:`write_csv`
    does. A whole column at once, the lines joined without csv's quoting where every column
    holds numbers, takes about half the CPU time of a cell at a time (20 columns of 30,000 rows:
    0.5 s instead of 0.9 s, nearly all of it ``repr`` of the floats)."""
    if len(columns) != len(header):
        raise ValueError(f"{len(columns)} columns for {len(header)} header names")
    cells = [_column_cells(column) for column in columns]
    lengths = {len(c) for c in cells}
    if len(lengths) > 1:
        raise ValueError(f"columns of different lengths {sorted(lengths)}")
    plain = len(cells) > 1 and all(_numeric(column) for column in columns)
    with atomic_open(path, newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(header)
        if plain and lengths != {0}:  # numbers' text needs no quoting: csv.writer's lines, joined 5x faster
            handle.write("\r\n".join(map(",".join, zip(*cells, strict=True))) + "\r\n")  # type: ignore[arg-type]
        else:
            writer.writerows(zip(*cells, strict=True))
    return Path(path)


def _numeric(column: object) -> bool:
    """Whether ``column`` is a numpy column of numbers or bools (its cells' text needs no quoting)."""
    return getattr(getattr(column, "dtype", None), "kind", "") in ("f", "b", "i", "u")


def _column_cells(column: object) -> list[object]:
    """One column's cells for :func:`write_csv_columns` (text for numbers, else :func:`_cell`)."""
    kind = getattr(getattr(column, "dtype", None), "kind", "")
    if kind == "f":
        import numpy as np  # here: a numpy column means numpy is loaded; ``deltatol --help`` does not load it

        values = column.astype(np.float64, copy=False)  # type: ignore[attr-defined]
        out: list[object] = list(map(repr, values.tolist()))  # Python's float repr: what csv_number writes
        for i in np.flatnonzero(~np.isfinite(values)).tolist():
            out[i] = ""
        return out
    if kind in ("b", "i", "u"):
        return list(map(str, column.tolist()))  # type: ignore[attr-defined]
    return [_cell(value) for value in column]  # type: ignore[attr-defined]


def csv_number(value: float) -> str:
    """``value`` [any unit] as CSV text that reads back as the same float64: Python's ``repr``
    (the shortest such text, ``0.1``, ``1e-05``); "" for NaN and +-inf (no value)."""
    number = float(value)
    return repr(number) if math.isfinite(number) else ""


def _cell(value: object) -> object:
    """``value`` for a CSV cell: a float (numpy's too) as :func:`csv_number`, a numpy integer or
    bool as Python's; anything else as it is."""
    kind = getattr(getattr(value, "dtype", None), "kind", "")
    if isinstance(value, float) or kind == "f":
        return csv_number(value)  # type: ignore[arg-type]
    if kind in "biu" and kind:
        return value.item()  # type: ignore[attr-defined]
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


class Figure(Protocol):
    """What :func:`save_figure` needs of a figure: matplotlib's ``Figure.savefig``."""

    def savefig(self, fname: Any, **kwargs: Any) -> None: ...


#: resolution of the saved figures unless the writer asks for another [dots per inch]
FIGURE_DPI = 130


def save_figure(fig: Figure, path: str | Path, dpi: int = FIGURE_DPI) -> Path:
    """Save a matplotlib figure as PNG atomically, at ``dpi`` [dots per inch]."""
    with atomic_open(path, "wb") as handle:
        fig.savefig(handle, format="png", dpi=dpi, bbox_inches="tight")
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
