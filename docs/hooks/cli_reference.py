"""MkDocs hook: the CLI reference page, rendered from ``deltatol.cli.build_parser()`` at build time.

``docs/cli.md`` holds the marker ``<!-- cli-reference -->``; ``on_page_markdown`` replaces it by
one section per sub-command (its help, usage and a table of its arguments), so the page cannot
drift from the parser.
"""

from __future__ import annotations

import argparse
from typing import Any

MARKER = "<!-- cli-reference -->"


def _cell(text: object) -> str:
    """Text fit for one Markdown table cell."""
    return str(text).replace("|", "\\|").replace("\n", " ").strip()


def _subcommands(parser: argparse.ArgumentParser) -> list[tuple[str, argparse.ArgumentParser, str]]:
    """(name, parser, one-line help) of every sub-command, in the parser's order."""
    found: list[tuple[str, argparse.ArgumentParser, str]] = []
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {choice.dest: choice.help or "" for choice in action._choices_actions}
            for name, sub in action.choices.items():
                found.append((name, sub, helps.get(name, "")))
    return found


def _argument_row(action: argparse.Action) -> str:
    """One table row: the argument, what it takes, its default, its help."""
    if action.option_strings:
        name = ", ".join(f"`{s}`" for s in action.option_strings)
    else:
        name = f"`{action.metavar or action.dest}`"
    if action.choices is not None:
        takes = " \\| ".join(f"`{c}`" for c in action.choices)
    elif action.nargs == 0:
        takes = "flag"
    else:
        takes = f"`{action.metavar or action.dest.upper()}`"
    if isinstance(action, argparse._AppendAction):
        takes += " (repeatable)"
    if action.required:
        takes += ", required"
    default = action.default
    shown = "" if default in (None, [], False) or action.nargs == 0 else f"`{default}`"
    return f"| {name} | {_cell(takes)} | {shown} | {_cell(action.help or '')} |"


def render(parser: argparse.ArgumentParser) -> str:
    """The Markdown of every sub-command of ``parser``."""
    lines: list[str] = []
    for name, sub, summary in _subcommands(parser):
        lines += [f"## {parser.prog} {name}", ""]
        if summary:
            lines += [summary[0].upper() + summary[1:] + ".", ""]
        if sub.description and sub.description != summary:
            lines += [sub.description, ""]
        usage = sub.format_usage().strip().removeprefix("usage: ")
        lines += ["```text", usage, "```", ""]
        rows = [_argument_row(a) for a in sub._actions if not isinstance(a, argparse._HelpAction)]
        if rows:
            lines += ["| Argument | Takes | Default | What it does |", "| --- | --- | --- | --- |", *rows, ""]
    return "\n".join(lines)


def on_page_markdown(markdown: str, page: Any, config: Any, files: Any) -> str:
    """Fill the CLI page's marker with the reference generated from the parser."""
    if MARKER not in markdown:
        return markdown
    from deltatol.cli import build_parser

    return markdown.replace(MARKER, render(build_parser()))
