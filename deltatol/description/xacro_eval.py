"""The restricted evaluator of xacro expressions: a walk over an explicit whitelist of ``ast`` nodes.

Constants, names, arithmetic, comparisons, boolean and conditional expressions, list / tuple /
set / dict displays, subscripts and slices, calls of the functions :func:`offered_functions`
lists, attribute access only on namespaces and ``load_yaml`` dictionaries, and calls of the
data methods :data:`METHODS` lists (``xyz.split(' ')``, ``name.startswith('ur')``,
``limits.get('effort', 0)``: no method that mutates, formats or reaches an object); everything
else is refused (:class:`RefusedError`). Every value is bounded (:data:`MAX_INT_BITS`,
:data:`MAX_VALUE_SIZE`, :data:`MAX_FACTORIAL`; past one, :class:`TooLargeError`).
:class:`deltatol.description.xacro_sandbox.Sandbox` puts it in place of xacro's ``eval``.
"""

from __future__ import annotations

import ast
import builtins
import datetime
import functools
import math
import operator
import re
from collections.abc import Callable, Collection, ItemsView, Iterable, KeysView, Mapping, Sequence, ValuesView
from typing import Any, Protocol, TypeVar, cast

import xacro

from deltatol.description.packages import PACKAGE_LEVELS as PACKAGE_LEVELS

#: nodes one expansion may handle: every element evaluated counts once, and every node a macro


#: size of one value an expression produces: the characters of its text form, about [characters]
MAX_VALUE_SIZE = 10_000_000
#: bits of one integer an expression produces
MAX_INT_BITS = 4096
#: largest ``n`` of ``math.factorial``, ``math.comb`` and ``math.perm``
MAX_FACTORIAL = 10_000
_VALUE = "the characters of one value (its text form)"

#: the type of a value :func:`checked` passes through
T = TypeVar("T")


class Scope(Protocol):
    """Where names are looked up: a xacro symbol table or the ``$(eval ...)`` arguments."""

    def __getitem__(self, key: str) -> Any: ...


class RefusedError(Exception):
    """An expression the restricted evaluator does not run (the reason, for the error)."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class TooLargeError(Exception):
    """A value past one of the size bounds: quantity, amount reached, limit, constant name."""

    def __init__(self, quantity: str, reached: float, limit: float, constant: str) -> None:
        super().__init__(quantity)
        self.detail = (quantity, reached, limit, constant)


#: the plain data an expression may produce (exact types: no subclasses such as xacro's Table)
_DATA_TYPES = frozenset(
    {bool, int, float, complex, str, bytes, type(None), list, tuple, dict, set, frozenset, range, slice}
    | {datetime.date, datetime.datetime, datetime.time}  # yaml timestamps
    | {type({}.keys()), type({}.values()), type({}.items())}  # what dict.keys() ... give
)
#: the containers whose items are counted one by one (dict views: as large as their dict)
_SEQUENCES: tuple[type[Collection[Any]], ...] = (list, tuple, set, frozenset, KeysView, ValuesView, ItemsView)


_BINARY: dict[type[ast.operator], Callable[[Any, Any], Any]] = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.FloorDiv: operator.floordiv,
    ast.Mod: operator.mod,
    ast.Pow: operator.pow,
    ast.LShift: operator.lshift,
    ast.RShift: operator.rshift,
    ast.BitOr: operator.or_,
    ast.BitXor: operator.xor,
    ast.BitAnd: operator.and_,
}


_UNARY: dict[type[ast.unaryop], Callable[[Any], Any]] = {
    ast.UAdd: operator.pos,
    ast.USub: operator.neg,
    ast.Not: operator.not_,
    ast.Invert: operator.invert,
}


_COMPARE: dict[type[ast.cmpop], Callable[[Any, Any], Any]] = {
    ast.Eq: operator.eq,
    ast.NotEq: operator.ne,
    ast.Lt: operator.lt,
    ast.LtE: operator.le,
    ast.Gt: operator.gt,
    ast.GtE: operator.ge,
    ast.Is: operator.is_,
    ast.IsNot: operator.is_not,
    ast.In: lambda a, b: a in b,
    ast.NotIn: lambda a, b: a not in b,
}


#: the node types an expression may contain (besides operators and the Load context)
_NODES = (
    ast.Expression,
    ast.Constant,
    ast.Name,
    ast.Attribute,
    ast.Subscript,
    ast.Slice,
    ast.List,
    ast.Tuple,
    ast.Set,
    ast.Dict,
    ast.BinOp,
    ast.UnaryOp,
    ast.BoolOp,
    ast.Compare,
    ast.IfExp,
    ast.Call,
    ast.Starred,
    ast.keyword,
    ast.Load,
    ast.operator,
    ast.unaryop,
    ast.boolop,
    ast.cmpop,
)


_NAMED_REFUSALS: dict[type[ast.AST], str] = {
    ast.Lambda: "a lambda",
    ast.ListComp: "a comprehension",
    ast.SetComp: "a comprehension",
    ast.DictComp: "a comprehension",
    ast.GeneratorExp: "a generator expression",
    ast.JoinedStr: "an f-string",
    ast.FormattedValue: "an f-string",
    ast.NamedExpr: "an assignment expression (:=)",
    ast.Await: "await",
    ast.Yield: "yield",
    ast.YieldFrom: "yield",
    ast.MatMult: "the @ operator",
}


#: a printf-style conversion: its width and precision are bounded (``'%999999999d'``)
_PRINTF = re.compile(r"%(?:\([^)]*\))?[#0 +\-]*(\*|\d+)?(?:\.(\*|\d+))?")


@functools.lru_cache(maxsize=4096)
def parse_expression(source: str) -> ast.Expression:
    """``source`` parsed and checked against the node whitelist (raises SyntaxError or RefusedError)."""
    tree = ast.parse(source, "<expression>", "eval")
    for node in ast.walk(tree):
        named = _NAMED_REFUSALS.get(type(node))
        if named is not None:
            raise RefusedError(f"{named} is not allowed")
        if not isinstance(node, _NODES):
            raise RefusedError(f"the Python construct {type(node).__name__} is not allowed")
        if isinstance(node, ast.Name) and node.id.startswith("__"):
            raise RefusedError(f"the dunder name {node.id!r} is not allowed")
        if isinstance(node, ast.Attribute):
            if node.attr.startswith("__"):
                raise RefusedError(f"the dunder attribute '.{node.attr}' is not allowed")
            if node.attr in ("format", "format_map"):
                raise RefusedError(f"str.{node.attr} is not allowed (its fields read attributes of its arguments)")
        if isinstance(node, ast.Constant) and node.value is Ellipsis:
            raise RefusedError("'...' is not allowed")
    return tree


def _is_data(value: object) -> bool:
    return type(value) in _DATA_TYPES or isinstance(value, xacro.YamlListWrapper | xacro.YamlDictWrapper)


def _kind(value: object) -> str:
    if isinstance(value, xacro.Table):
        return "namespace"
    if isinstance(value, _Method):
        return "method"
    if callable(value):
        return "function"
    return f"{type(value).__name__} object"


def value_size(value: object, cap: int = MAX_VALUE_SIZE) -> int:
    """About the length of ``value``'s text form [characters], counted up to just past ``cap``."""
    total = 0
    stack = [value]
    while stack:
        item = stack.pop()
        if isinstance(item, str | bytes):
            total += len(item) + 2
        elif isinstance(item, int):
            total += item.bit_length() // 3 + 1
        elif isinstance(item, dict):
            total += 2 * len(item) + 1
            stack.extend(dict.keys(item))
            stack.extend(dict.values(item))
        elif isinstance(item, _SEQUENCES):
            total += len(item) + 1
            stack.extend(item)
        elif isinstance(item, range):
            total += 2 * len(item) + 1
        else:
            total += 8
        if total > cap:
            break
    return total


def checked(value: T) -> T:
    """``value`` if it is within the bounds (integer bits, size of its text form), else TooLargeError."""
    if isinstance(value, int) and not isinstance(value, bool):
        if value.bit_length() > MAX_INT_BITS:
            raise TooLargeError("the bits of one integer", value.bit_length(), MAX_INT_BITS, "MAX_INT_BITS")
        return value
    if isinstance(value, str | bytes):
        if len(value) > MAX_VALUE_SIZE:
            raise TooLargeError("the characters of one value", len(value), MAX_VALUE_SIZE, "MAX_VALUE_SIZE")
        return value
    if isinstance(value, list | tuple | dict | set | frozenset | range):
        size = value_size(value)
        if size > MAX_VALUE_SIZE:
            raise TooLargeError(_VALUE, size, MAX_VALUE_SIZE, "MAX_VALUE_SIZE")
    return value


def _precheck(op: type[ast.operator], left: Any, right: Any) -> None:
    """Refuse the operations whose result would be too large before computing it."""
    ints = isinstance(left, int) and isinstance(right, int)
    if op is ast.Pow and ints and right > 0 and abs(left) > 1:
        bits = (abs(left).bit_length() - 1) * right
        if bits > MAX_INT_BITS:
            raise TooLargeError("the bits of one integer", bits, MAX_INT_BITS, "MAX_INT_BITS")
    elif op is ast.LShift and ints and right > MAX_INT_BITS:
        raise TooLargeError("the bits of one integer", right, MAX_INT_BITS, "MAX_INT_BITS")
    elif op is ast.Mult:
        for seq, n in ((left, right), (right, left)):
            if isinstance(seq, str | bytes | list | tuple) and isinstance(n, int) and n > 0:
                size = value_size(seq) * n
                if size > MAX_VALUE_SIZE:
                    raise TooLargeError(_VALUE, size, MAX_VALUE_SIZE, "MAX_VALUE_SIZE")
    elif op is ast.Mod and isinstance(left, str | bytes):
        text = left.decode("latin-1") if isinstance(left, bytes) else left
        for width, precision in _PRINTF.findall(text):
            for number in (width, precision):
                if number == "*" or (number and int(number) > 1000):
                    raise RefusedError(f"a printf width or precision {number!r} is not allowed (at most 1000)")


def _replace(text: str, old: str, new: str, count: int = -1) -> str:
    """``str.replace``, its result's length computed (and bounded) before it is built."""
    if not (type(text) is str and isinstance(old, str) and isinstance(new, str) and isinstance(count, int)):
        raise TypeError("str.replace takes strings and a count")
    found = text.count(old) if old else len(text) + 1
    if count >= 0:
        found = min(found, count)
    size = len(text) + found * (len(new) - len(old))
    if size > MAX_VALUE_SIZE:
        raise TooLargeError("the characters of one value", size, MAX_VALUE_SIZE, "MAX_VALUE_SIZE")
    return text.replace(old, new, count)


def _join(separator: str, items: Iterable[Any]) -> str:
    """``str.join``, its result's length computed (and bounded) before it is built."""
    if not isinstance(items, (str, dict, *_SEQUENCES)):
        raise TypeError(f"can only join an iterable of strings, not {type(items).__name__}")
    parts: list[Any] = list(items)
    size = sum(len(p) for p in parts if isinstance(p, str)) + len(separator) * max(len(parts) - 1, 0)
    if size > MAX_VALUE_SIZE:
        raise TooLargeError("the characters of one value", size, MAX_VALUE_SIZE, "MAX_VALUE_SIZE")
    return separator.join(parts)


_STR_METHODS = (
    "split", "rsplit", "splitlines", "partition", "rpartition", "strip", "lstrip", "rstrip",
    "lower", "upper", "capitalize", "title", "swapcase", "casefold",
    "startswith", "endswith", "find", "rfind", "index", "rindex", "count",
    "isdigit", "isdecimal", "isnumeric", "isalpha", "isalnum", "isspace", "islower", "isupper",
    "istitle", "isidentifier", "removeprefix", "removesuffix",
)  # fmt: skip

#: the methods an expression may call on a value, by the value's kind: none mutates its value,
#: none formats (``str.format`` reads attributes of its arguments), none makes a text much
#: longer than its value unbounded (``replace``, ``join`` check the result's length first;
#: ``center``, ``ljust``, ``zfill``, ``expandtabs``, ``encode`` are not offered) [name -> function]
METHODS: dict[str, dict[str, Callable[..., Any]]] = {
    "str": {**{name: getattr(str, name) for name in _STR_METHODS}, "replace": _replace, "join": _join},
    "dict": {"get": dict.get, "keys": dict.keys, "values": dict.values, "items": dict.items},
    "list": {"index": list.index, "count": list.count},
    "tuple": {"index": tuple.index, "count": tuple.count},
}
#: the attributes every dict has (on a ``load_yaml`` dictionary, xacro finds these before keys)
_DICT_ATTRIBUTES = frozenset(name for name in dir(dict) if not name.startswith("_"))


def _methods_of(value: object) -> tuple[str, dict[str, Callable[..., Any]]] | None:
    """The kind of ``value`` and its offered methods, for the data that has some."""
    if type(value) is str:
        return "str", METHODS["str"]
    if isinstance(value, dict) and (type(value) is dict or isinstance(value, xacro.YamlDictWrapper)):
        return "dict", METHODS["dict"]
    if type(value) is list or isinstance(value, xacro.YamlListWrapper):
        return "list", METHODS["list"]
    if type(value) is tuple:
        return "tuple", METHODS["tuple"]
    return None


class _Method:
    """A method of :data:`METHODS` with the value it was read from: only ever called, never a value."""

    __slots__ = ("function", "name", "owner")

    def __init__(self, owner: object, name: str, function: Callable[..., Any]) -> None:
        self.owner = owner
        self.name = name
        self.function = function


class Evaluator:
    """Evaluates one checked expression tree against ``scope``, calling only ``functions``
    (``id(original) -> (original, implementation)``)."""

    def __init__(self, scope: Scope, functions: Mapping[int, tuple[object, Callable[..., Any]]]) -> None:
        self.scope = scope
        self.functions = functions

    def value(self, node: ast.expr) -> Any:
        """The data value of ``node`` (never a namespace or a function)."""
        if isinstance(node, ast.Name | ast.Attribute):
            ref = self.reference(node)
            if not _is_data(ref):
                raise RefusedError(f"{ast.unparse(node)!r} is a {_kind(ref)}, not a value")
            return ref
        if isinstance(node, ast.Constant):
            return node.value
        if isinstance(node, ast.BinOp):
            left, right = self.value(node.left), self.value(node.right)
            _precheck(type(node.op), left, right)
            return checked(_BINARY[type(node.op)](left, right))
        if isinstance(node, ast.UnaryOp):
            return checked(_UNARY[type(node.op)](self.value(node.operand)))
        if isinstance(node, ast.BoolOp):
            result: Any = None
            for item in node.values:
                result = self.value(item)
                if (not result) if isinstance(node.op, ast.And) else bool(result):
                    break
            return result
        if isinstance(node, ast.Compare):
            left = self.value(node.left)
            for op, comparator in zip(node.ops, node.comparators, strict=True):
                right = self.value(comparator)
                if not _COMPARE[type(op)](left, right):
                    return False
                left = right
            return True
        if isinstance(node, ast.IfExp):
            return self.value(node.body) if self.value(node.test) else self.value(node.orelse)
        if isinstance(node, ast.Subscript):
            return checked(self.value(node.value)[self.value(node.slice)])
        if isinstance(node, ast.Slice):
            parts = (node.lower, node.upper, node.step)
            return slice(*(None if p is None else self.value(p) for p in parts))
        if isinstance(node, ast.List | ast.Tuple | ast.Set):
            items = self._items(node.elts)
            built = list if isinstance(node, ast.List) else tuple if isinstance(node, ast.Tuple) else set
            return checked(built(items))
        if isinstance(node, ast.Dict):
            out: dict[Any, Any] = {}
            for key, item in zip(node.keys, node.values, strict=True):
                if key is None:  # {**other}
                    out.update(self._mapping(item))
                else:
                    out[self.value(key)] = self.value(item)
            return checked(out)
        if isinstance(node, ast.Call):
            return self._call(node)
        raise RefusedError(f"the Python construct {type(node).__name__} is not allowed")  # not reached: checked

    def reference(self, node: ast.expr) -> Any:
        """What a name or an attribute refers to: data, a namespace or a function."""
        if isinstance(node, ast.Name):
            try:
                return self.scope[node.id]
            except KeyError:
                if node.id in _REFUSED_BUILTINS:
                    raise RefusedError(f"the Python built-in {node.id!r} is not offered") from None
                raise NameError(f"name {node.id!r} is not defined") from None
        if isinstance(node, ast.Attribute):
            base = self.reference(node.value)
            if isinstance(base, xacro.NameSpace):  # math.pi, xacro.arg, an include's ns
                try:
                    return base[node.attr]
                except KeyError:
                    raise NameError(f"name {node.attr!r} is not defined") from None
            methods = _methods_of(base)
            if methods is not None and node.attr in methods[1]:  # 'a b'.split, d.get
                return _Method(base, node.attr, methods[1][node.attr])
            if isinstance(base, xacro.YamlDictWrapper):  # a key of load_yaml's data
                if node.attr in _DICT_ATTRIBUTES:  # xacro finds dict's own attribute first
                    raise RefusedError(f"the method dict.{node.attr} is not offered")
                return base[node.attr]
            if methods is not None and hasattr(base, node.attr):
                offered = ", ".join(sorted(methods[1]))
                raise RefusedError(f"the method {methods[0]}.{node.attr} is not offered (offered: {offered})")
            raise RefusedError(
                f"attribute access '.{node.attr}' on a {_kind(base)} is not allowed (only namespaces such "
                "as math, python, xacro or an include's ns, load_yaml dictionaries, and the methods of "
                "strings, lists and dictionaries that read them, have attributes here)"
            )
        return self.value(node)

    def _items(self, nodes: Iterable[ast.expr]) -> list[Any]:
        items: list[Any] = []
        for node in nodes:
            if isinstance(node, ast.Starred):
                sequence = self.value(node.value)
                if not isinstance(sequence, (str, bytes, dict, range, *_SEQUENCES)):  # no iterator
                    raise TypeError(f"'{type(sequence).__name__}' object is not iterable")
                items.extend(cast("Iterable[Any]", sequence))
            else:
                items.append(self.value(node))
        return items

    def _mapping(self, node: ast.expr) -> dict[Any, Any]:
        mapping = self.value(node)
        if not isinstance(mapping, dict):
            raise TypeError(f"'{type(mapping).__name__}' object is not a mapping")
        return dict(mapping)

    def _call(self, node: ast.Call) -> Any:
        func = self.reference(node.func)
        if isinstance(func, _Method):
            implementation: Callable[..., Any] = functools.partial(func.function, func.owner)
        else:
            entry = self.functions.get(id(func))
            if entry is None or entry[0] is not func:
                raise RefusedError(f"calling {ast.unparse(node.func)!r} (a {_kind(func)}) is not allowed")
            implementation = entry[1]
        args = self._items(node.args)
        kwargs: dict[str, Any] = {}
        for keyword in node.keywords:
            if keyword.arg is None:
                kwargs.update(self._mapping(keyword.value))
            else:
                kwargs[keyword.arg] = self.value(keyword.value)
        result = checked(implementation(*args, **kwargs))
        if not _is_data(result):
            raise RefusedError(f"{ast.unparse(node)!r} gives a {_kind(result)}, not a value")
        return result


def evaluate(source: str, scope: Scope, functions: Mapping[int, tuple[object, Callable[..., Any]]]) -> Any:
    """The value of the expression ``source`` in ``scope`` (raises RefusedError, TooLargeError, or the
    error Python raises for a legitimate expression that fails: NameError, TypeError, ...)."""
    return Evaluator(scope, functions).value(parse_expression(source.strip()).body)


def _bounded_n(name: str, fn: Callable[..., Any]) -> Callable[..., Any]:
    def call(*args: Any) -> Any:
        for a in args:
            if isinstance(a, int) and a > MAX_FACTORIAL:
                raise TooLargeError(f"the argument of math.{name}", a, MAX_FACTORIAL, "MAX_FACTORIAL")
        return fn(*args)

    return call


def _prod(iterable: Iterable[Any], *, start: Any = 1) -> Any:
    result = start
    for item in iterable:
        result = checked(result * item)
    return result


def _lcm(*numbers: int) -> int:
    result = 1
    for n in numbers:
        result = checked(math.lcm(result, n))
    return result


def _sum(iterable: Iterable[Any], start: Any = 0) -> Any:
    if not isinstance(start, int | float | complex):
        raise RefusedError("sum() with a start that is not a number is not allowed")
    result = start
    for item in iterable:
        result = checked(result + item)
    return result


def _range(*args: int) -> range:
    return checked(range(*args))


def _tokenize(s: str, sep: str = ",; ", skip_empty: bool = True) -> list[str]:
    if not isinstance(s, str) or not isinstance(sep, str):
        raise TypeError("xacro.tokenize takes strings")
    return list(xacro.tokenize(s, re.escape(sep), skip_empty))


def _zip(*iterables: Iterable[Any], strict: bool = False) -> list[tuple[Any, ...]]:
    return checked(list(zip(*iterables, strict=strict)))


def _enumerate(iterable: Iterable[Any], start: int = 0) -> list[tuple[int, Any]]:
    return checked(list(enumerate(iterable, start)))


def _reversed(sequence: Sequence[Any]) -> list[Any]:
    return list(reversed(sequence))


#: the data built-ins xacro exposes that expressions may call as they are
_PLAIN_BUILTINS = (
    "abs", "all", "any", "bool", "complex", "dict", "divmod", "float", "frozenset", "int", "len",
    "list", "max", "min", "ord", "repr", "round", "set", "slice", "sorted", "str", "tuple",
)  # fmt: skip


#: ... and those called through a replacement (bounded, or giving a list instead of an iterator)
_BUILTINS: dict[str, Callable[..., Any] | None] = {
    **dict.fromkeys(_PLAIN_BUILTINS),
    "sum": _sum,
    "range": _range,
    "zip": _zip,
    "enumerate": _enumerate,
    "reversed": _reversed,
}


_MATH_GUARDS: dict[str, Callable[..., Any]] = {
    "factorial": _bounded_n("factorial", math.factorial),
    "comb": _bounded_n("comb", math.comb),
    "perm": _bounded_n("perm", math.perm),
    "prod": _prod,
    "lcm": _lcm,
}


#: the built-in names an expression is told it may not use (not merely "not defined")
_REFUSED_BUILTINS = frozenset(n for n in dir(builtins) if not n.startswith("_") and n not in _BUILTINS) | {
    "__import__",
    "__builtins__",
}


@functools.cache
def offered_functions() -> dict[int, tuple[object, Callable[..., Any]]]:
    """The functions of xacro's global symbols an expression may call: every ``math`` function
    (factorial, comb, perm, prod, lcm bounded), the data built-ins (``abs, all, any, bool, complex,
    dict, divmod, float, frozenset, int, len, list, max, min, ord, range, repr, reversed, round,
    set, slice, sorted, str, sum, tuple, zip, enumerate``; not ``map, filter, type, vars,
    isinstance, issubclass, hash``), and ``xacro.arg, abs_filename, dotify, tokenize, message,
    warning, error, print_location, fatal`` (``load_yaml`` is added by each :class:`Sandbox`)."""
    offered: dict[int, tuple[object, Callable[..., Any]]] = {}

    def offer(original: object, implementation: Callable[..., Any]) -> None:
        offered[id(original)] = (original, implementation)

    for name, fn in vars(math).items():
        if not name.startswith("_") and callable(fn):
            offer(fn, _MATH_GUARDS.get(name, fn))
    for name, replacement in _BUILTINS.items():
        original = getattr(builtins, name)
        offer(original, replacement or original)
    symbols = xacro._global_symbols
    ns = symbols["xacro"]
    for name in ("arg", "abs_filename", "dotify", "message", "warning", "error", "print_location", "fatal"):
        offer(ns[name], ns[name])
    offer(ns["tokenize"], _tokenize)
    # the deprecated top-level spellings (sorted, range, abs_filename, dotify) are wrappers
    for name in ("sorted", "range", "abs_filename", "dotify"):
        target = ns[name] if name in ns else symbols["python"][name]
        offer(symbols[name], offered[id(target)][1])
    return offered
