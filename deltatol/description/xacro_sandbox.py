"""Expanding a xacro without running its code: a restricted evaluator, confined reads, bounds.

xacro evaluates ``${...}`` with Python's ``eval`` (refusing only names that start with ``__``),
``$(eval ...)`` with the real built-ins, and reads whatever file an include or ``load_yaml``
names. While a :class:`Sandbox` is active (one expansion, under deltatol's xacro lock):

- ``xacro.safe_eval`` and ``substitution_args._eval`` are replaced by :func:`evaluate`, a walk
  over an explicit whitelist of ``ast`` nodes: constants, names, arithmetic, comparisons,
  boolean and conditional expressions, list / tuple / set / dict displays, subscripts and
  slices, calls of the functions listed in :func:`offered_functions` (the ``math`` module, the
  data built-ins xacro exposes, ``xacro.arg``, ``xacro.load_yaml`` ...), attribute access
  only on namespaces (``math.pi``, ``python.len``, ``xacro.load_yaml``, an include's ``ns``)
  and on ``load_yaml`` dictionaries (a key), and calls of the reading methods of strings,
  lists and dicts (``xacro_eval.METHODS``: ``xyz.split(' ')``, ``d.get(k)``). Everything else
  (attributes of other objects, mutating methods, ``str.format``, lambdas, comprehensions,
  f-strings, ``:=``, dunder names) is refused;
- files are read (``xacro:include``, ``load_yaml``) only inside the description's folder (or
  the ROS package holding it), the bundled robots folder and the package folders deltatol
  searches, symlinks resolved; ``$(env)`` and ``$(optenv)`` are refused;
- in every mode (trusted too) one expansion handles at most :data:`MAX_NODES` nodes,
  produces at most :data:`MAX_CHARACTERS` characters and takes at most :data:`TIME_BUDGET`
  seconds (checked between expressions and elements).

``Sandbox(..., trusted=True)`` keeps xacro's own evaluator and unrestricted reads.
"""

from __future__ import annotations

import builtins
import math
import os
import re
import time
import xml.dom
import xml.dom.minidom
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

import xacro
from xacro import substitution_args

from deltatol.description.packages import PACKAGE_LEVELS as PACKAGE_LEVELS
from deltatol.description.packages import in_real_package, package_root
from deltatol.description.urdf_checks import read_description

#: nodes one expansion may handle: every element evaluated counts once, and every node a macro
from deltatol.description.xacro_eval import MAX_FACTORIAL as MAX_FACTORIAL
from deltatol.description.xacro_eval import MAX_INT_BITS as MAX_INT_BITS
from deltatol.description.xacro_eval import MAX_VALUE_SIZE as MAX_VALUE_SIZE
from deltatol.description.xacro_eval import (
    RefusedError,
    Scope,
    TooLargeError,
    checked,
    evaluate,
    offered_functions,
    value_size,
)
from deltatol.errors import DeltatolError, ExpansionLimitError, PackageReferenceError, UnsafeDescriptionError
from deltatol.io.user_files import MAX_TEXT_BYTES, read_text

#: nodes one expansion may handle: every element evaluated counts once, and every node a macro
#: call, include or block puts in place counts once more (a node in a macro nested k deep is
#: put in place k times) [count]; the bundled models handle 300 to 1,500
MAX_NODES = 200_000
#: characters one expansion may produce: the written document, and separately all the text its
#: expressions and substitutions evaluate to [characters]
MAX_CHARACTERS = 50_000_000
#: seconds one expansion may take, checked between expressions and elements [s]
TIME_BUDGET = 60.0
#: how deep xacro's evaluation may nest (elements, ``xacro:if`` blocks and macro calls each
#: count one level; xacro recurses about three Python frames a level, so Python's limit of
#: 1,000 frames would stop it near 370 levels with a RecursionError that names no cause); the
#: bundled models nest 8 deep
MAX_NESTING = 200


class _SubstitutionScope:
    """The names ``$(eval ...)`` sees: its functions, then the xacro arguments (typed)."""

    def __init__(self, functions: Mapping[str, object], arguments: Mapping[str, str]) -> None:
        self.functions = functions
        self.arguments = arguments

    def __getitem__(self, key: str) -> Any:
        if key in self.functions:
            return self.functions[key]
        return substitution_args.convert_value(self.arguments[key], "auto")


def _inside(path: str, root: str) -> bool:
    try:
        return os.path.commonpath([path, root]) == root
    except ValueError:  # different drives
        return False


def _replace_node(node: Any, by: Any, content_only: bool = False) -> int:
    """``xacro.xmlutils.replace_node`` in linear time: ``node`` replaced by ``by`` (a node or a
    list of nodes), or by their children with ``content_only``. minidom's ``insertBefore`` looks
    the reference node up and removes the moved node from its old parent's list each time, so
    xacro's loop is quadratic in the siblings (many macro-made links in one parent)."""
    parent = node.parentNode
    moved: list[Any] = []
    for doc in [] if by is None else by if isinstance(by, list) else [by]:
        if content_only:
            moved.extend(doc.childNodes)
            del doc.childNodes[:]
        elif doc is not node:
            if doc.parentNode is not None:
                doc.parentNode.removeChild(doc)
            moved.append(doc)
        else:
            return 0  # a node replaced by itself
    for item in moved:
        if item.nodeType not in parent._child_node_types:
            raise xml.dom.HierarchyRequestErr(f"{item!r} cannot be child of {parent!r}")
    siblings = parent.childNodes
    try:
        index = siblings.index(node)
    except ValueError:
        raise xml.dom.NotFoundErr() from None
    siblings[index : index + 1] = moved
    before = siblings[index - 1] if index else None
    for item in moved:
        item.parentNode = parent
        item.previousSibling = before
        if before is not None:
            before.nextSibling = item
        before = item
    end = index + len(moved)
    after = siblings[end] if end < len(siblings) else None
    if before is not None:
        before.nextSibling = after
    if after is not None:
        after.previousSibling = before
    node.parentNode = node.previousSibling = node.nextSibling = None
    xml.dom.minidom._clear_id_cache(parent)  # type: ignore[attr-defined]
    return len(moved)


class _BoundedWriter:
    """Collects the document's text; past :data:`MAX_CHARACTERS` (or the deadline) it stops."""

    def __init__(self, sandbox: Sandbox) -> None:
        self.sandbox = sandbox
        self.parts: list[str] = []
        self.size = 0

    def write(self, text: str) -> None:
        self.size += len(text)
        if self.size > MAX_CHARACTERS:
            raise self.sandbox.fail(
                ExpansionLimitError(
                    self.sandbox.path, "the characters of the document", self.size, MAX_CHARACTERS, "MAX_CHARACTERS"
                )
            )
        self.parts.append(text)
        if len(self.parts) % 4096 == 0:
            self.sandbox.check_time()


#: (lexer's patterns, text) -> (tokens, the text left where no pattern matched, or None)
_TOKENS: dict[tuple[int, str], tuple[tuple[tuple[int, str], ...], str | None]] = {}
#: texts whose tokens are kept (the cache is emptied when it is full)
_TOKENS_KEPT = 100_000


def _tokens(patterns: list[re.Pattern[str]], text: str) -> tuple[tuple[tuple[int, str], ...], str | None]:
    """xacro's tokens of ``text``: the first of ``patterns`` that matches, repeatedly."""
    found = []
    while text:
        for i, pattern in enumerate(patterns):
            match = pattern.match(text)
            if match:
                found.append((i, match.group(0)))
                text = text[match.end() :]
                break
        else:
            return tuple(found), text
    return tuple(found), None


class _CachedLexer(xacro.QuickLexer):  # type: ignore[misc]
    """xacro's lexer with each text's tokens kept: the same tokens, and the same error at the
    same step, as ``QuickLexer``, which matches its patterns again at every step; the bundled
    Deltas' macros evaluate the same texts again and again (measured: 5-10 % of an expansion)."""

    def lex(self, text: str) -> None:
        key = (id(self.res), text)
        entry = _TOKENS.get(key)
        if entry is None:
            if len(_TOKENS) >= _TOKENS_KEPT:
                _TOKENS.clear()
            entry = _TOKENS[key] = _tokens(self.res, text)
        self._found, self._left = entry
        self._at = -1
        self.top: tuple[int, str] | None = None
        self.next()

    def next(self) -> tuple[int, str] | None:
        result = self.top
        self._at += 1
        if self._at < len(self._found):
            self.top = self._found[self._at]
        elif self._left is not None:
            self.top = None
            raise xacro.XacroException("invalid expression: " + self._left)
        else:
            self.top = None
        return result


class Sandbox:
    """The hooks of one xacro expansion, installed on ``__enter__`` and removed on ``__exit__``.

    Args:
        path: the description being expanded.
        roots: folders reads may happen in, besides the description's own folder (or its ROS
            package) and the folders ``find`` returns.
        find: ``$(find pkg)``: the package's folder.
        package_folders: where packages are looked for; a read may happen in a real package
            under one of them (``packages.in_real_package``), never in a loose file there.
        trusted: keep xacro's own evaluator and unrestricted reads (the bounds still hold).
    """

    def __init__(
        self,
        path: Path,
        roots: Sequence[Path],
        find: Callable[[str], str],
        trusted: bool = False,
        package_folders: Sequence[Path] = (),
    ) -> None:
        self.path = Path(path)
        self.package_folders = [os.path.realpath(p) for p in package_folders]
        own = Path(os.path.realpath(self.path)).parent
        self.roots = [str(package_root(own) or own)] + [os.path.realpath(r) for r in roots]
        self._find = find
        self.trusted = trusted
        self.failure: DeltatolError | None = None
        self.nodes = 0
        self.nesting = 0  # xacro.eval_all calls under way (it recurses per element, block and macro call)
        self.characters = 0
        self.deadline = math.inf
        self.functions = dict(offered_functions())
        load_yaml = xacro.load_yaml
        for original in (load_yaml, xacro._global_symbols["load_yaml"]):
            self.functions[id(original)] = (original, self._load_yaml)
        self._includes: list[str] = []  # the filename attributes of the includes being processed
        self._saved: list[tuple[object, str, object]] = []
        self._saved_find: object = None
        self._saved_yaml: tuple[object, object] | None = None

    # -- installing -------------------------------------------------------------------------

    def __enter__(self) -> Sandbox:
        self.deadline = time.monotonic() + TIME_BUDGET
        hooks: list[tuple[object, str, object]] = [
            (xacro, "eval_all", self._counted_eval_all(xacro.eval_all)),
            (xacro, "eval_text", self._counted_eval_text(xacro.eval_text)),
            (xacro, "replace_node", self._counted_replace_node),
            (xacro, "QuickLexer", _CachedLexer),
            (substitution_args, "_eval_find", self.find),
        ]
        hooks.append((xacro, "parse", self._checked_parse(xacro.parse)))
        if not self.trusted:
            hooks += [
                (xacro, "safe_eval", self._safe_eval),
                (xacro, "process_include", self._named_include(xacro.process_include)),
                (substitution_args, "_eval", self._substitution_eval),
                (substitution_args, "_eval_env", self._refuse_env("env")),
                (substitution_args, "_eval_optenv", self._refuse_env("optenv")),
            ]
        self._saved = [(module, name, getattr(module, name)) for module, name, _ in hooks]
        self._saved_find = substitution_args._eval_dict["find"]
        for module, name, hook in hooks:
            setattr(module, name, hook)
        substitution_args._eval_dict["find"] = self.find
        if self.trusted:  # xacro's own evaluator calls load_yaml from its symbol tables
            symbols = xacro._global_symbols
            self._saved_yaml = (symbols["load_yaml"], symbols["xacro"]["load_yaml"])
            symbols["load_yaml"] = symbols["xacro"]["load_yaml"] = self._read_yaml
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        for module, name, original in reversed(self._saved):
            setattr(module, name, original)
        substitution_args._eval_dict["find"] = self._saved_find
        if self._saved_yaml is not None:
            symbols = xacro._global_symbols
            symbols["load_yaml"], symbols["xacro"]["load_yaml"] = self._saved_yaml
            self._saved_yaml = None

    # -- errors -----------------------------------------------------------------------------

    def fail(self, error: DeltatolError) -> DeltatolError:
        """Remember the first error (xacro wraps the exceptions it sees) and return it."""
        if self.failure is None:
            self.failure = error
        return error

    def where(self, back: int = 1) -> str:
        stack = xacro.filestack or []
        return str(stack[-back] if len(stack) >= back and stack[-back] else self.path)

    def check_time(self) -> None:
        now = time.monotonic()
        if now > self.deadline:
            spent = TIME_BUDGET + now - self.deadline
            raise self.fail(ExpansionLimitError(self.path, "the time taken [s]", spent, TIME_BUDGET, "TIME_BUDGET"))

    # -- the bounds (every mode) ------------------------------------------------------------

    def _counted_eval_all(self, original: Callable[..., Any]) -> Callable[..., Any]:
        def eval_all(node: Any, macros: Any, symbols: Any) -> Any:
            self.count_nodes(1)
            self.nesting += 1
            try:
                if self.nesting > MAX_NESTING:  # before Python's RecursionError, which names no cause
                    raise self.fail(
                        ExpansionLimitError(
                            self.where(),
                            "the nesting of elements, blocks and macro calls",
                            self.nesting,
                            MAX_NESTING,
                            "MAX_NESTING",
                        )
                    )
                return original(node, macros, symbols)
            finally:
                self.nesting -= 1

        return eval_all

    def _counted_replace_node(self, node: Any, by: Any = None, content_only: bool = False) -> None:
        self.count_nodes(_replace_node(node, by, content_only))

    def count_nodes(self, count: int) -> None:
        self.nodes += count
        if self.nodes > MAX_NODES:
            raise self.fail(
                ExpansionLimitError(self.path, "the nodes the expansion handles", self.nodes, MAX_NODES, "MAX_NODES")
            )
        self.check_time()

    def _counted_eval_text(self, original: Callable[..., Any]) -> Callable[..., Any]:
        def eval_text(text: Any, symbols: Any) -> Any:
            result = original(text, symbols)
            self.characters += (
                len(result) if isinstance(result, str) else 0 if isinstance(result, float | int) else value_size(result)
            )
            if self.characters > MAX_CHARACTERS:
                raise self.fail(
                    ExpansionLimitError(
                        self.path,
                        "the characters the expressions and substitutions evaluate to",
                        self.characters,
                        MAX_CHARACTERS,
                        "MAX_CHARACTERS",
                    )
                )
            self.check_time()
            return result

        return eval_text

    def serialize(self, document: Any) -> str:
        """``document.toxml()``, refused past :data:`MAX_CHARACTERS`."""
        writer = _BoundedWriter(self)
        document.writexml(writer, "", "", "", None, None)
        return "".join(writer.parts)

    # -- reads ------------------------------------------------------------------------------

    def find(self, package: str) -> str:
        """``$(find package)``; the folder found becomes a place reads may happen in."""
        try:
            folder = self._find(package)
        except PackageReferenceError as exc:  # the name checked by packages.find_package
            raise self.fail(PackageReferenceError(f"$(find {package})", f"in {self.where()}: {exc.reason}")) from None
        except DeltatolError as exc:
            raise self.fail(exc) from None
        self.roots.append(os.path.realpath(folder))
        return folder

    def check_read(self, filename: str, what: str, where: str) -> None:
        """Refuse reading ``filename`` (relative to xacro's root_dir) outside the roots."""
        full = os.path.realpath(os.path.join(xacro.root_dir, filename))
        if any(_inside(full, root) for root in self.roots) or in_real_package(full, self.package_folders):
            return
        shown = ", ".join(dict.fromkeys(self.package_folders[:5])) + (", ..." if len(self.package_folders) > 5 else "")
        raise self.fail(
            UnsafeDescriptionError(
                what,
                where,
                f"it reads {full}, outside the description's folder {self.roots[0]}, the packages it finds and the "
                f"ROS packages (folders with a package.xml) under the package folders ({shown or 'none'}; add one "
                "with --package-path)",
            )
        )

    def _named_include(self, original: Callable[..., Any]) -> Callable[..., Any]:
        def process_include(elt: Any, macros: Any, symbols: Any, func: Any) -> Any:
            self._includes.append(elt.getAttribute("filename"))
            try:
                return original(elt, macros, symbols, func)
            finally:
                self._includes.pop()

        return process_include

    def _checked_parse(self, original: Callable[..., Any]) -> Callable[..., Any]:
        """xacro's ``parse`` of a file (the description, an include): the read confined to the
        roots (unless trusted), and in every mode the bytes read by ``read_description`` (a
        regular file within the size limit, checked before reading; decoded by its declaration)."""

        def parse(inp: Any, filename: str | None = None) -> Any:
            if inp is None and filename is not None:
                spec = self._includes[-1] if self._includes else filename
                what = f"xacro:include filename={spec!r}" + (f" ({filename})" if spec != filename else "")
                if not self.trusted:
                    self.check_read(filename, what, self.where(2))
                try:
                    inp = read_description(os.path.join(xacro.root_dir, filename), what)
                except DeltatolError as exc:
                    raise self.fail(exc) from None
            return original(inp, filename)

        return parse

    def _load_yaml(self, filename: Any) -> Any:
        if not isinstance(filename, str):
            raise TypeError(f"xacro.load_yaml takes a file name, not {type(filename).__name__}")
        self.check_read(xacro.abs_filename_spec(filename), f"xacro.load_yaml({filename!r})", self.where())
        return checked(self._read_yaml(filename))

    def _read_yaml(self, filename: Any) -> Any:
        """xacro's ``load_yaml`` without its ``open``: the file read as ``user_files`` reads (a
        FIFO or a huge file refused, not read); in trusted mode too, where reads are not confined."""
        if not isinstance(filename, str):
            raise TypeError(f"xacro.load_yaml takes a file name, not {type(filename).__name__}")
        what = f"xacro.load_yaml({filename!r})"
        full = xacro.abs_filename_spec(filename)
        try:
            text = read_text(os.path.join(xacro.root_dir, full), what, MAX_TEXT_BYTES)
        except DeltatolError as exc:
            raise self.fail(exc) from None
        import yaml

        for unit in xacro.ConstructUnits:  # as xacro.load_yaml does: the units' tags (!degrees ...)
            yaml.SafeLoader.add_constructor(unit.value.tag, unit.constructor)
        xacro.filestack.append(full)
        try:
            return xacro.YamlListWrapper.wrap(yaml.safe_load(text))
        finally:
            xacro.filestack.pop()
            xacro.all_includes.append(full)

    def _refuse_env(self, command: str) -> Callable[..., str]:
        def refuse(name: str, default: str = "") -> str:
            raise self.fail(
                UnsafeDescriptionError(f"$({command} {name})", self.where(), "it reads an environment variable")
            )

        return refuse

    # -- expressions ------------------------------------------------------------------------

    def _evaluate(
        self, source: str, scope: Scope, functions: Mapping[int, tuple[object, Callable[..., Any]]], shown: str
    ) -> Any:
        self.check_time()
        try:
            return evaluate(source, scope, functions)
        except RefusedError as exc:
            raise self.fail(UnsafeDescriptionError(shown, self.where(), exc.reason)) from None
        except TooLargeError as exc:
            quantity, reached, limit, constant = exc.detail
            raise self.fail(
                ExpansionLimitError(f"{self.where()}: {shown}", quantity, reached, limit, constant)
            ) from None

    def _safe_eval(self, expr: str, globals: Any, locals: Any = None) -> Any:
        """xacro's ``safe_eval`` (``${...}``), restricted."""
        return self._evaluate(expr, globals, self.functions, f"expression ${{{expr.strip()}}}")

    def _substitution_eval(self, source: str, context: dict[str, Any]) -> str:
        """xacro's ``$(eval ...)``, restricted: math, arg(), dirname(), find(), typed arguments."""
        arguments = context.setdefault("arg", {})

        def arg(name: str) -> Any:
            return substitution_args.convert_value(substitution_args._eval_arg(name, args=arguments), "auto")

        def dirname() -> str:
            return str(substitution_args._eval_dirname(context.get("filename")))

        names: dict[str, object] = {k: v for k, v in vars(math).items() if not k.startswith("_")}
        names.update({"true": True, "false": False, "True": True, "False": False, "arg": arg, "dirname": dirname})
        names.update({k: getattr(builtins, k) for k in ("list", "dict", "map", "str", "float", "int")})
        find, env, optenv = self.find, self._refuse_env("env"), self._refuse_env("optenv")
        names.update({"find": find, "env": env, "optenv": optenv})
        functions = dict(self.functions)
        for fn in (arg, dirname, find, env, optenv):
            functions[id(fn)] = (fn, fn)
        return str(self._evaluate(source, _SubstitutionScope(names, arguments), functions, f"$(eval {source})"))
