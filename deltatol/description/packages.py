"""ROS package lookup without ROS installed: ``package://`` URIs to files on disk.

A URDF names its meshes as ``package://PKG/REL``, ``file:///ABS`` or a path relative to the
URDF. ROS resolves ``PKG`` through its package index; here a package is a folder found in a
list of search paths: the folders the caller gives, then each entry of ``ROS_PACKAGE_PATH``,
then ``<prefix>/share`` for each entry of ``AMENT_PREFIX_PATH`` (ROS 2's install layout).

A description is untrusted input, so the names it gives are held to one rule here, the only
place a package name reaches the file system (``$(find NAME)`` in the xacro sandbox, the read
roots it adds, ``package://NAME/REL`` meshes): NAME is a ROS package name
(:data:`PACKAGE_NAME`: no ``/``, no ``..``), a package is a folder under a search path that
holds a package.xml, and REL must stay inside that folder once symlinks are resolved.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator, Sequence
from pathlib import Path
from urllib.parse import unquote

from deltatol._arguments import path_list
from deltatol.errors import DeltatolError, PackageNotFoundError, PackageReferenceError
from deltatol.io.user_files import read_text

#: how deep below a search path ``find_package`` looks for a package.xml
MAX_DEPTH = 3

_NAME = re.compile(r"<name>\s*([^<\s]+)\s*</name>")
#: a ROS package name (REP 144, with capitals and ``-`` as found in the wild): a letter, then
#: letters, digits, ``_`` or ``-``; so never a path (no ``/``, ``.``, ``..`` or ``~``)
PACKAGE_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_-]{0,199}")
#: [bytes] the largest package.xml read for its ``<name>`` (real manifests are a few kB)
MAX_MANIFEST_BYTES = 2**20


def check_package_name(name: object) -> str:
    """``name`` if it is a ROS package name (:data:`PACKAGE_NAME`), else PackageReferenceError."""
    if not isinstance(name, str) or PACKAGE_NAME.fullmatch(name) is None:
        raise PackageReferenceError(
            str(name),
            "not a ROS package name (a letter, then letters, digits, '_' or '-'; "
            "a package is found by its name, never by a path)",
        )
    return name


#: how many folders up from a description a ``package.xml`` makes that folder its package
PACKAGE_LEVELS = 3


def package_root(folder: Path) -> Path | None:
    """The ROS package holding ``folder`` (a folder with a package.xml, at most
    :data:`PACKAGE_LEVELS` levels up, ``folder`` itself included), or None."""
    for level, candidate in enumerate((folder, *folder.parents)):
        if level > PACKAGE_LEVELS:
            break
        if (candidate / "package.xml").is_file():
            return candidate
    return None


def is_package(folder: Path) -> bool:
    """True if ``folder`` is a ROS package: a folder holding a package.xml file."""
    return folder.is_dir() and (folder / "package.xml").is_file()


def search_paths(extra: Sequence[str | Path] = ()) -> list[Path]:
    """The folders to look for ROS packages in, in order, without duplicates.

    ``extra`` first, then each entry of ``ROS_PACKAGE_PATH``, then ``<prefix>/share`` for each
    entry of ``AMENT_PREFIX_PATH`` (both ``os.pathsep``-separated; empty entries are skipped).
    ``extra`` is a list or tuple of paths (a bare string is refused, not read per character).
    """
    found: list[Path] = [p.expanduser() for p in path_list(extra, "package_paths")]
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
    if not manifest.is_file():
        return None
    try:  # read_text refuses a FIFO or a huge file named package.xml instead of blocking on it
        text = read_text(manifest, "package.xml", MAX_MANIFEST_BYTES, encoding="latin-1")
    except DeltatolError:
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

    In each search path in turn: a package (a folder with a package.xml) named ``name``
    directly in it or one level below, else any folder whose package.xml declares
    ``<name>name</name>``, at most three levels deep. Raises PackageReferenceError if ``name``
    is not a ROS package name, PackageNotFoundError naming the package and the folders searched.
    """
    check_package_name(name)
    for root in paths:
        root = Path(root)
        if not root.is_dir():
            continue
        if is_package(root / name):
            return root / name
        for child in _subfolders(root, 1):
            if is_package(child / name):
                return child / name
        if _declared_name(root) == name:
            return root
        for folder in _subfolders(root, MAX_DEPTH):
            if _declared_name(folder) == name:
                return folder
    raise PackageNotFoundError(name, [Path(p) for p in paths])


def in_real_package(full: str | os.PathLike[str], paths: Sequence[str | os.PathLike[str]]) -> bool:
    """True if the file ``full`` (symlinks resolved) lies in a ROS package under one of the package
    folders ``paths``: some folder between it and that package folder (the package folder itself
    included) holds a package.xml. A package folder is where packages are looked for, not a
    place reads may happen: a loose file in it (or anywhere under ``ROS_PACKAGE_PATH=/``) is no
    package's file."""
    target = os.path.realpath(full)
    for base in paths:
        root = os.path.realpath(base)
        if not _inside(target, root):
            continue
        folder = os.path.dirname(target)
        while _inside(folder, root):
            if os.path.isfile(os.path.join(folder, "package.xml")):
                return True
            if folder == root:
                break
            folder = os.path.dirname(folder)
    return False


def _inside(path: str, root: str) -> bool:
    try:
        return os.path.commonpath([path, root]) == root
    except ValueError:  # one relative, one absolute
        return False


def inside_package(folder: Path, rel: str, reference: str) -> Path:
    """``folder / rel``, refused with PackageReferenceError (naming ``reference``) if it resolves,
    symlinks followed, outside the package ``folder``."""
    root = os.path.realpath(folder)
    full = os.path.realpath(os.path.join(root, rel))
    if os.path.commonpath([full, root]) != root:
        raise PackageReferenceError(reference, f"it leads out of package folder {root}")
    return Path(folder) / rel


def resolve_uri(uri: str, base_dir: Path, paths: Sequence[Path]) -> Path | None:
    """The file a URDF's ``filename`` points to, or None if there is none.

    ``package://PKG/REL`` is REL inside the folder of package PKG (see ``find_package``),
    ``file:///ABS`` (or ``file://ABS``) is that absolute path, and anything else is a path,
    relative to ``base_dir`` unless absolute. Raises PackageReferenceError for a PKG that is not
    a package name, for a REL that leads out of its package (``..``, a symlink), and for any
    other file outside the description's folder (or its package), the package folders and the
    bundled robots.
    """
    if uri.startswith("package://"):
        pkg, _, rel = uri[len("package://") :].partition("/")
        try:
            folder = find_package(pkg, paths)
        except PackageNotFoundError:
            return None
        path = inside_package(folder, unquote(rel), uri)
    else:
        if uri.startswith("file://"):
            rest = uri[len("file://") :]
            path = Path(unquote(rest[len("localhost") :] if rest.startswith("localhost/") else rest))
        else:
            path = Path(uri).expanduser()
        if not path.is_absolute():
            path = Path(base_dir) / path
        if path.is_file():
            _check_allowed(path, uri, base_dir, paths)
    return path if path.is_file() else None


def _check_allowed(path: Path, uri: str, base_dir: Path, paths: Sequence[Path]) -> None:
    """Refuse a mesh file outside the trees a description may read: its own folder (or the ROS
    package holding it), the bundled robots and the real packages under the package folders
    (:func:`in_real_package`), symlinks resolved; as the restricted xacro expansion reads
    (``deltatol.description.xacro_sandbox``)."""
    from deltatol.description.bundled import robots_dir

    own = Path(os.path.realpath(base_dir))
    roots = [os.path.realpath(r) for r in (package_root(own) or own, robots_dir())]
    full = os.path.realpath(path)
    if not any(_inside(full, root) for root in roots) and not in_real_package(full, paths):
        raise PackageReferenceError(
            uri,
            f"it reads {full}, outside the description's folder {roots[0]} and the ROS packages (folders with a "
            f"package.xml) under the package folders ({', '.join(map(str, paths)) or 'none'}; add one with "
            "--package-path)",
        )
