"""The ``deltatol`` parser: every command's, and negative values joined to their options."""

from __future__ import annotations

import argparse
import re
from collections.abc import Sequence

from deltatol.cli import (
    allocate,
    analyze,
    calibrate,
    check,
    compensate,
    info,
    reproduce,
    study,
    variants,
    view,
)

#: the command modules, in the order ``deltatol --help`` lists them
COMMANDS = (info, check, variants, analyze, allocate, compensate, study, calibrate, view, reproduce)
DESCRIPTION = "The ``deltatol`` command line."


def build_parser() -> argparse.ArgumentParser:
    """The parser of every ``deltatol`` command (each sets ``func``, the function that runs it)."""
    parser = argparse.ArgumentParser(prog="deltatol", description=DESCRIPTION)
    sub = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


#: a value that starts like a negative number, with or without a unit (-0.1mm, -40deg, -1.2)
_NEGATIVE = re.compile(r"^-(\d|\.\d)")


def _value_options(parser: argparse.ArgumentParser) -> set[str]:
    """The option strings of ``parser`` and its sub-commands that take a value."""
    found: set[str] = set()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                found |= _value_options(sub)
        elif action.option_strings and action.nargs != 0:
            found.update(action.option_strings)
    return found


def join_negative_values(parser: argparse.ArgumentParser, argv: Sequence[str]) -> list[str]:
    """``--require -0.1mm`` as ``--require=-0.1mm``: argparse takes a value that starts with '-'
    and is not a plain number for an option and says "expected one argument"."""
    options = _value_options(parser)
    out: list[str] = []
    items = list(argv)
    i = 0
    while i < len(items):
        item = items[i]
        if item in options and i + 1 < len(items) and _NEGATIVE.match(items[i + 1]):
            out.append(f"{item}={items[i + 1]}")
            i += 2
            continue
        out.append(item)
        i += 1
    return out
