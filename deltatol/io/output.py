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

This module is the public entry; the pieces live beside it: :mod:`deltatol.io.marks` (the marks
and the checks), :mod:`deltatol.io.files` (the plain writers), :mod:`deltatol.io.locks` (locks and
leftovers) and :mod:`deltatol.io.folders` (folders swapped in whole).
"""

from __future__ import annotations

from deltatol.io.files import (
    FIGURE_DPI,
    Figure,
    atomic_open,
    json_text,
    prepare_dir,
    remove_file,
    save_figure,
    write_csv,
    write_csv_columns,
    write_json,
    write_text,
    write_xlsx,
)
from deltatol.io.folders import atomic_dir, open_dir, seal
from deltatol.io.locks import OutputLockedError, clean_leftovers, lock_dir
from deltatol.io.marks import (
    GENERATOR_META,
    LEFTOVER_SUFFIXES,
    MARK_ATTR,
    MARK_FILE,
    MARK_VALUE,
    WRITE_ERRNOS,
    OutputError,
    check_dir,
    check_file,
    foreign_entries,
    mark,
)

__all__ = [
    "FIGURE_DPI",
    "GENERATOR_META",
    "LEFTOVER_SUFFIXES",
    "MARK_ATTR",
    "MARK_FILE",
    "MARK_VALUE",
    "WRITE_ERRNOS",
    "Figure",
    "OutputError",
    "OutputLockedError",
    "atomic_dir",
    "atomic_open",
    "check_dir",
    "check_file",
    "clean_leftovers",
    "foreign_entries",
    "json_text",
    "lock_dir",
    "mark",
    "open_dir",
    "prepare_dir",
    "remove_file",
    "save_figure",
    "seal",
    "write_csv",
    "write_csv_columns",
    "write_json",
    "write_text",
    "write_xlsx",
]
