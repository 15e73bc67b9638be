"""``deltatol analyze ROBOT``: worst cases, probabilities and contributions of tolerances over a workspace."""

from __future__ import annotations

import argparse
import sys
import time

from deltatol.cli.arguments import (
    Subparsers,
    add_cluster_arguments,
    add_out,
    add_quiet,
    add_robot_arguments,
    add_samples,
    add_seed,
    add_tolerance_arguments,
    add_workspace_arguments,
    load_robot,
    tolerance_spec,
    workspace,
)
from deltatol.errors import InvalidParameterError


def add_parser(sub: Subparsers[argparse.ArgumentParser]) -> None:
    """The ``analyze`` command's parser."""
    ana = sub.add_parser(
        "analyze",
        help="worst cases, probabilities and contributions of your tolerances over your workspace",
        description="Exact worst case (proven per pose, or an estimate with its bound), first-order RSS, "
        "Monte Carlo probability of meeting --require on the exact model, and each parameter's contribution.",
    )
    add_robot_arguments(ana)
    add_tolerance_arguments(ana)
    add_workspace_arguments(ana)
    ana.add_argument("--require", help="accuracy target with a unit (0.1mm): probabilities and the pass map")
    add_samples(ana, 0, " (default 0: none)")
    add_seed(ana, "Monte Carlo and workspace-sampling seed")
    add_out(ana)
    add_quiet(ana, "no progress bars")
    add_cluster_arguments(ana)
    ana.set_defaults(func=run)


def _step(args: argparse.Namespace, text: str) -> None:
    """One line on stderr saying what the command does now (none with ``--quiet``): no silent wait."""
    if not args.quiet:
        print(f"deltatol: {text}", file=sys.stderr, flush=True)


def run(args: argparse.Namespace) -> None:
    """Analyze the tolerances over the workspace; write the folder ``--out``."""
    import numpy as np
    from tqdm import tqdm

    from deltatol.analysis.engine import analyze
    from deltatol.folders import analysis as analysis_files
    from deltatol.units import typed_quantity

    if args.seed < 0:
        raise InvalidParameterError("--seed", args.seed, "a seed is a whole number >= 0")
    if args.samples < 0:
        raise InvalidParameterError("--samples", args.samples, "a number of samples >= 0")
    robot = load_robot(args)
    spec = tolerance_spec(args, robot)
    q = workspace(args, robot)
    requirement = typed_quantity(args.require, "length", "--require") if args.require else None
    from deltatol.analysis import distributed

    seconds = distributed.analysis_work(len(q), args.samples, len(spec), robot.is_closed_loop)
    with distributed.cluster(robot, spec, seconds, args.workers, args.in_process, args.scheduler) as chunks:
        stages = "rates, first order, worst case" + (f", Monte Carlo ({args.samples} samples)" if args.samples else "")
        _step(args, f"analysing {len(q)} poses, {len(spec)} tolerances: {stages}")
        bar = tqdm(total=len(q), desc="monte carlo", unit="pose", disable=args.quiet or not args.samples)
        result = analyze(robot, spec, q, requirement, args.samples, args.seed, progress=bar.update, map_chunks=chunks)
        bar.close()
    _step(args, "done in " + ", ".join(f"{k} {v:.1f} s" for k, v in result.timings.items()) + "; writing the files")
    started = time.perf_counter()
    out = analysis_files.write(result, args.out)
    _step(args, f"wrote the tables, figures, scene and report in {time.perf_counter() - started:.1f} s")
    from deltatol.view.report_page import pose_name

    pose = result.worst_pose
    w = result.worst
    state = w.claim()
    print(
        f"{robot.name}: {len(spec)} toleranced parameters over {len(result.q)} poses; worst case "
        f"{w.error[pose] * 1e6:.2f} um at {pose_name(robot, result.q[pose])} (pose {pose} of worst_case.csv; "
        f"{state}); largest RSS {result.largest_rss * 1e6:.2f} um"
    )
    if len(result.failed_rows):
        print(result.failures())
    meets = result.meets_requirement
    if requirement is not None and meets is not None:
        print(
            f"requirement {requirement * 1e3:g} mm: the worst case meets it at {int(meets.sum())} of {len(meets)} poses"
        )
    if result.probability is not None:
        low = int(np.argmin(result.probability.p_within))
        p = result.probability
        print(
            f"lowest P(|error| <= requirement): {p.p_within[low]:.4f} (95 % CI {p.p_low[low]:.4f}-{p.p_high[low]:.4f})"
        )
    print(f"files in {out}")
