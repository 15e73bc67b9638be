#!/usr/bin/env python3
"""Run the hostile catalogue against the deltatol installed in --python's environment.

    python /work/catalogue/run.py --python PATH_TO_PYTHON [--jobs 2] [--only PATTERN] --out RESULT.json

PATTERN is a regular expression searched in each case's id (or a glob, if it has * or ?).
DTCAT_KEEP=1 keeps each case's folder (its path goes into the result).
"""

from __future__ import annotations

import argparse
import collections
import fnmatch
import json
import os
import re
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from lib import CLASSES, run_case  # noqa: E402
from cases import all_cases  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--python", required=True, help="the interpreter whose environment has deltatol installed")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", help="regular expression (or glob) over case ids")
    ap.add_argument("--out", help="result JSON (required unless --list)")
    ap.add_argument("--list", action="store_true", help="list the cases and stop")
    args = ap.parse_args()
    cases = all_cases()
    if not args.list and not args.out:
        ap.error("--out is required")
    ids = [c.id for c in cases]
    dup = [i for i, n in collections.Counter(ids).items() if n > 1]
    if dup:
        sys.exit(f"duplicate case ids: {dup}")
    if args.only:
        if any(ch in args.only for ch in "*?["):
            cases = [c for c in cases if fnmatch.fnmatch(c.id, args.only)]
        else:
            rx = re.compile(args.only)
            cases = [c for c in cases if rx.search(c.id)]
    if args.list:
        for c in cases:
            print(f"{c.id:40s} {c.expect:7s} {c.desc}")
        print(len(cases), "cases")
        return 0
    python = os.path.abspath(args.python) if os.sep in args.python else args.python
    probe = subprocess.run([python, "-c", "import deltatol, sys; print(deltatol.__file__)"], capture_output=True, text=True)
    if probe.returncode != 0:
        sys.exit(f"{python} cannot import deltatol: {probe.stderr}")
    # a shared matplotlib cache, built once here, so that no case builds one
    mpl = HERE / ".cache" / "matplotlib"
    mpl.mkdir(parents=True, exist_ok=True)
    os.environ["DTCAT_MPLCONFIGDIR"] = str(mpl)
    subprocess.run([python, "-c", "import matplotlib; matplotlib.use('Agg'); import matplotlib.pyplot"],
                   env={**os.environ, "MPLCONFIGDIR": str(mpl)}, capture_output=True)
    base = Path(tempfile.mkdtemp(prefix="dtcat-run-"))
    print(f"{len(cases)} cases with {python} ({probe.stdout.strip()}), {args.jobs} jobs, folders under {base}", flush=True)
    t0 = time.time()
    records = []
    # the slow cases first, so that the run ends on short ones
    order = sorted(cases, key=lambda c: -c.timeout)
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futures = {pool.submit(run_case, c, python, base): c for c in order}
        for n, fut in enumerate(as_completed(futures), 1):
            rec = fut.result()
            records.append(rec)
            print(f"[{n:3d}/{len(cases)}] {rec['verdict']:13s} {rec['wall']:6.1f}s {rec['id']}", flush=True)
    try:
        os.rmdir(base)
    except OSError:
        pass
    records.sort(key=lambda r: ids.index(r["id"]))
    counts = collections.Counter(r["verdict"] for r in records)
    summary = {
        "python": python, "deltatol": probe.stdout.strip(), "cases": len(records),
        "seconds": round(time.time() - t0, 1),
        "counts": {c: counts.get(c, 0) for c in CLASSES + ["harness error"]},
    }
    Path(args.out).write_text(json.dumps({"summary": summary, "cases": records}, indent=1, default=str))
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
