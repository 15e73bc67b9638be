"""ROS package lookup without ROS installed: ``package://`` URIs to files on disk.

A URDF names its meshes as ``package://PKG/REL``, ``file:///ABS`` or a path relative to the
URDF. ROS resolves ``PKG`` through its package index; here a package is a folder found in a
list of search paths: the folders the caller gives, then each entry of ``ROS_PACKAGE_PATH``,
then ``<prefix>/share`` for each entry of ``AMENT_PREFIX_PATH`` (ROS 2's install layout).
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator, Sequence
from pathlib import Path
from urllib.parse import unquote

from .errors import PackageNotFoundError

#: how deep below a search path ``find_package`` looks for a package.xml
MAX_DEPTH = 3

_NAME = re.compile(r"<name>\s*([^<\s]+)\s*</name>")


def search_paths(extra: Sequence[str | Path] = ()) -> list[Path]:
    """The folders to look for ROS packages in, in order, without duplicates.

    ``extra`` first, then each entry of ``ROS_PACKAGE_PATH``, then ``<prefix>/share`` for each
    entry of ``AMENT_PREFIX_PATH`` (both ``os.pathsep``-separated; empty entries are skipped).
    """
    found: list[Path] = [Path(p).expanduser() for p in extra]
    found += [Path(p).expanduser() for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    found += [Path(p).expanduser() / "share" for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    unique: list[Path] = []
    for p in found:
        if p not in unique:
            unique.append(p)
    return unique


def _declared_name(folder: Path) -> str | None:
    """The ``<name>`` a folder's package.xml declares, or None."""
    manifest = folder / "package.xml"
    try:
        text = manifest.read_text(errors="replace")
    except OSError:
        return None
    match = _NAME.search(text)
    return match.group(1) if match else None


def _subfolders(folder: Path, depth: int) -> Iterator[Path]:
    """``folder``'s subfolders up to ``depth`` levels down, breadth first, sorted by name."""
    level = [folder]
    for _ in range(depth):
        nxt: list[Path] = []
        for f in level:
            try:
                children = sorted(c for c in f.iterdir() if c.is_dir() and not c.name.startswith("."))
            except OSError:
                continue
            yield from children
            nxt += children
        level = nxt


def find_package(name: str, paths: Sequence[Path]) -> Path:
    """The folder of ROS package ``name``.

    In each search path in turn: a folder named ``name`` directly in it or one level below,
    else any folder whose package.xml declares ``<name>name</name>``, at most three levels
    deep. Raises PackageNotFoundError naming the package and the folders searched.
    """
    for root in paths:
        root = Path(root)
        if not root.is_dir():
            continue
        if (root / name).is_dir():
            return root / name
        for child in _subfolders(root, 1):
            if (child / name).is_dir():
                return child / name
        if _declared_name(root) == name:
            return root
        for folder in _subfolders(root, MAX_DEPTH):
            if _declared_name(folder) == name:
                return folder
    raise PackageNotFoundError(name, [Path(p) for p in paths])


def resolve_uri(uri: str, base_dir: Path, paths: Sequence[Path]) -> Path | None:
    """The file a URDF's ``filename`` points to, or None if there is none.

    ``package://PKG/REL`` is REL inside the folder of package PKG (see ``find_package``),
    ``file:///ABS`` (or ``file://ABS``) is that absolute path, and anything else is a path,
    relative to ``base_dir`` unless absolute.
    """
    if uri.startswith("package://"):
        pkg, _, rel = uri[len("package://") :].partition("/")
        try:
            folder = find_package(pkg, paths)
        except PackageNotFoundError:
            return None
        path = folder / unquote(rel)
    else:
        if uri.startswith("file://"):
            rest = uri[len("file://") :]
            path = Path(unquote(rest[len("localhost") :] if rest.startswith("localhost/") else rest))
        else:
            path = Path(uri).expanduser()
        if not path.is_absolute():
            path = Path(base_dir) / path
    return path if path.is_file() else None
