"""The import graph of ``deltatol``: its layers, cycles, upward imports and private names.

Every import counts, at module level or inside a function (an import inside a function is still a
dependency; hiding one there is how cycles went unseen). A module's layer is that of its package;
a module may import from its own layer and the layers below, never from above; no two modules may
import each other, directly or round a longer loop; a name that starts with ``_`` is imported only
inside the package that defines it.

    python tools/check_layers.py            # the report; exit 1 on a cycle, an upward or a private import
    python tools/check_layers.py --json     # the same as JSON (the tests read it)
"""

from __future__ import annotations

import argparse
import ast
import json
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent.parent / "deltatol"

#: the layers from the bottom up; a module belongs to the first entry whose prefix it matches
LAYERS: list[tuple[str, tuple[str, ...]]] = [
    (
        "base",
        (
            "deltatol.errors",
            "deltatol.units",
            "deltatol.limits",
            "deltatol.arrays",
            "deltatol.rotations",
            "deltatol._format",
            "deltatol._arguments",
            "deltatol._environment",
            "deltatol._signals",
            "deltatol._compiled",
            "deltatol._choices",
            "deltatol._addresses",
            "deltatol._moved",
            "deltatol.io",
        ),
    ),
    ("description", ("deltatol.description",)),
    ("kinematics", ("deltatol.kinematics",)),
    ("tolerance", ("deltatol.tolerance",)),
    ("analysis", ("deltatol.analysis",)),
    ("studies", ("deltatol.studies",)),
    ("view", ("deltatol.view",)),
    ("folders", ("deltatol.folders",)),
    ("cli", ("deltatol.cli",)),
    ("api", ("deltatol", "deltatol.__main__")),  # the package's face: may import everything
]
RANK = {name: i for i, (name, _) in enumerate(LAYERS)}


def layer_of(module: str) -> str:
    """The layer of a dotted module name (``deltatol.kinematics.robot`` -> ``kinematics``)."""
    best = ""
    found = "api"
    for name, prefixes in LAYERS:
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".")) and len(prefix) > len(best):
                best, found = prefix, name
    return found


def modules() -> dict[str, Path]:
    """Every module of the package by dotted name."""
    found = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        found[".".join(parts)] = path
    return found


def _package_of(module: str, path: Path) -> str:
    return module if path.name == "__init__.py" else module.rpartition(".")[0]


def imports(module: str, path: Path, known: dict[str, Path]) -> list[tuple[str, str, int]]:
    """(imported module, imported name or "", line) for every deltatol import in a file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = _package_of(module, path)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(a.name, "", node.lineno) for a in node.names if a.name.split(".")[0] == "deltatol"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "deltatol":
                continue
            for alias in node.names:
                full = f"{target}.{alias.name}"
                if full in known:
                    found.append((full, "", node.lineno))
                else:
                    found.append((target, alias.name, node.lineno))
        elif (  # importlib.import_module("deltatol.x") with a literal name
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr == "import_module"
            and node.args
            and isinstance(node.args[0], ast.Constant)
            and isinstance(node.args[0].value, str)
            and node.args[0].value.startswith("deltatol.")
        ):
            found.append((node.args[0].value, "", node.lineno))
    return found


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    sys.setrecursionlimit(10_000)
    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def _longest_function(path: Path) -> tuple[int, str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    best = (0, "")
    for node in ast.walk(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            length = (node.end_lineno or node.lineno) - node.lineno + 1
            best = max(best, (length, node.name))
    return best


def report() -> dict[str, object]:
    """The graph's facts: layers, edges, cycles, upward and private imports, longest module and function."""
    known = modules()
    graph: dict[str, set[str]] = {m: set() for m in known}
    upward, private = [], []
    for module, path in known.items():
        package = _package_of(module, path)
        for target, name, line in imports(module, path, known):
            if target not in known:
                continue
            if target != module and not (module == "deltatol" or target == "deltatol"):
                graph[module].add(target)
            here, there = layer_of(module), layer_of(target)
            if RANK[there] > RANK[here]:
                upward.append(f"{module}:{line} ({here}) imports {target} ({there})")
            target_package = _package_of(target, known[target])
            if name.startswith("_") and not name.startswith("__") and target_package != package:
                private.append(f"{module}:{line} imports {name} from {target}")
    lines = {m: len(p.read_text(encoding="utf-8").splitlines()) for m, p in known.items()}
    functions = {m: _longest_function(p) for m, p in known.items()}
    longest_function = max(functions.items(), key=lambda kv: kv[1][0])
    longest_module = max(lines.items(), key=lambda kv: kv[1])
    layers: dict[str, list[str]] = {}
    for m in known:
        layers.setdefault(layer_of(m), []).append(m)
    return {
        "layers": {name: sorted(layers.get(name, [])) for name, _ in LAYERS},
        "lines": lines,
        "edges": sum(len(v) for v in graph.values()),
        "cycles": _cycles(graph),
        "upward": upward,
        "private": private,
        "longest_module": {"module": longest_module[0], "lines": longest_module[1]},
        "longest_function": {
            "module": longest_function[0],
            "function": longest_function[1][1],
            "lines": longest_function[1][0],
        },
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    args = parser.parse_args(argv)
    facts = report()
    if args.json:
        print(json.dumps(facts, indent=1))
    else:
        lines = facts["lines"]
        assert isinstance(lines, dict)
        for name, members in facts["layers"].items():  # type: ignore[attr-defined]
            total = sum(lines[m] for m in members)
            print(f"{name:12s} {len(members):3d} modules {total:6d} lines")
        print(
            f"edges {facts['edges']}; longest module {facts['longest_module']}; "
            f"longest function {facts['longest_function']}"
        )
        for key in ("cycles", "upward", "private"):
            items = facts[key]
            assert isinstance(items, list)
            print(f"{key}: {len(items)}")
            for item in items:
                print("  ", item)
    return 1 if facts["cycles"] or facts["upward"] or facts["private"] else 0


if __name__ == "__main__":
    sys.exit(main())
