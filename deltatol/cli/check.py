"""``deltatol check``: the papers' reference poses on the bundled models."""

from __future__ import annotations

import argparse

from deltatol.cli.arguments import Subparsers, add_quiet
from deltatol.errors import DeltatolError


def add_parser(sub: Subparsers[argparse.ArgumentParser]) -> None:
    """The ``check`` command's parser."""
    check = sub.add_parser("check", help="compute the papers' reference poses on the bundled models")
    add_quiet(check, "accepted for the same flags everywhere (check prints no progress)")
    check.set_defaults(func=run)


def run(args: argparse.Namespace) -> None:
    """Reference poses of the papers, computed on the bundled models."""
    del args
    import numpy as np

    from deltatol.kinematics.robot import load
    from deltatol.studies import papers

    delta = load("delta_revolute")
    p = delta.fk(np.radians(papers.TABLE1_INPUT_DEG)) * 1000
    angles = ", ".join(f"{v:g}" for v in papers.TABLE1_INPUT_DEG)
    desired = ", ".join(f"{v:g}" if v == 0 else f"{v:.2f}" for v in papers.TABLE1_DESIRED_MM)
    print(
        f"delta_revolute, motors at {angles} deg: platform centre "
        f"({p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}) mm   [paper Table 1: ({desired}) mm]"
    )
    d1_mm, pz_mm, _ = papers.TABLE3_ROWS_MM[0]
    abb = load("abb_irb2600", d1=d1_mm * 1e-3)
    q = list(papers.TABLE3_Q_RAD)
    p = abb.fk(q, check_limits=False) * 1000
    px, py = papers.TABLE3_PX_PY_MM
    print(
        f"abb_irb2600, d1 = {d1_mm} mm at Table 3's joints: ({p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}) mm   "
        f"[paper Table 3: ({px}, {py}, {pz_mm}) mm]"
    )
    try:
        abb.check_limits(np.atleast_2d(q))
    except DeltatolError as exc:
        print(f"  note: {exc}")
