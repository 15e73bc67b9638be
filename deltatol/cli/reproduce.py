"""``deltatol reproduce``: the three papers' studies and one report."""

from __future__ import annotations

import argparse

from deltatol.cli.arguments import Subparsers, add_quiet


def add_parser(sub: Subparsers[argparse.ArgumentParser]) -> None:
    """The ``reproduce`` command's parser."""
    rep = sub.add_parser("reproduce", help="run the three papers' studies and write a report")
    rep.add_argument("--out", default="results", help="output folder (default: results)")
    rep.add_argument("--no-xlsx", action="store_true", help="skip the 720,072-row Excel files (saves ~3 min)")
    add_quiet(rep, "no progress bars")
    rep.add_argument("--quick", action="store_true", help="small grids: a smoke run of the pipeline, not the papers")
    rep.set_defaults(func=run, replace_out=False)  # it writes into its folder (open_dir), not over it


def run(args: argparse.Namespace) -> None:
    """Run every study into ``--out`` and write the report."""
    from deltatol.folders import reproduce as report

    index = report.reproduce(args.out, xlsx=not args.no_xlsx, progress=not args.quiet, quick=args.quick)
    print(f"report: {index}")
