"""Signals mid-run, environment variables, leftovers."""

from __future__ import annotations

import signal

from lib import Case

D = "delta_revolute"
LONG = ["analyze", D, "--grid", "9", "--tol", "upper_arm_?=30um", "--tol", "lower_arm_?[ab]=30um", "--samples", "3000", "--require", "0.2mm",
        "--out", "o", "--quiet"]


def s(cid, desc, argv, sig, after, area, when=None, **kw):
    return Case(f"signal-{cid}", desc, (area, "signal"), argv=argv, expect="signal", sig=sig, signal_after=after, signal_when=when,
                timeout=120, outputs_whole=("o", "v", "a", "s", "c"), **kw)


def cases():
    out = []
    out.append(s("int-analyze", "Ctrl-C during analyze (in process): one line, exit 130, nothing left", LONG + ["--in-process"], signal.SIGINT, 8, "cmd:analyze"))
    out.append(s("term-analyze", "SIGTERM during analyze (in process): one line, exit 143, nothing left", LONG + ["--in-process"], signal.SIGTERM, 8, "cmd:analyze"))
    out.append(s("int-analyze-workers", "Ctrl-C during analyze --workers 2: no Dask process left", LONG + ["--workers", "2"], signal.SIGINT, 12, "cmd:analyze"))
    out.append(s("term-analyze-workers", "SIGTERM during analyze --workers 2: no Dask process left", LONG + ["--workers", "2"], signal.SIGTERM, 12, "cmd:analyze"))
    out.append(s("int-variants", "Ctrl-C during variants", ["variants", D, "--tol", "upper_arm_?=30um", "--mode", "monte-carlo", "--count", "3000", "--out", "v", "--in-process"],
                 signal.SIGINT, 6, "cmd:variants"))
    out.append(s("term-variants", "SIGTERM during variants", ["variants", D, "--tol", "upper_arm_?=30um", "--mode", "monte-carlo", "--count", "3000", "--out", "v", "--in-process"],
                 signal.SIGTERM, 6, "cmd:variants"))
    out.append(s("int-allocate", "Ctrl-C during allocate", ["allocate", D, "--grid", "9", "--free", "upper_arm_?=2um:300um", "--free", "lower_arm_?[ab]=2um:300um",
                                                          "--require", "0.1mm", "--out", "a", "--quiet", "--in-process"], signal.SIGINT, 8, "cmd:allocate"))
    out.append(s("int-study", "Ctrl-C during study delta-tolerance", ["study", "delta-tolerance", "--grid", "15", "--out", "s", "--quiet"], signal.SIGINT, 8, "cmd:study"))
    out.append(s("term-study", "SIGTERM during study sensitivity", ["study", "sensitivity", D, "--grid-plane", "30", "--out", "s", "--quiet", "--in-process"],
                 signal.SIGTERM, 8, "cmd:study"))
    out.append(s("int-calibrate", "Ctrl-C during calibrate (early)", ["calibrate", D, "--measurements", "m.csv", "--out", "k"], signal.SIGINT, 2.5, "cmd:calibrate",
                 setup=lambda c: c.write("m.csv", __import__("cases.fixtures", fromlist=["x"]).delta_measurements(
                     __import__("cases.fixtures", fromlist=["x"]).CAL_POSES * 20))))
    out.append(s("int-xacro-bomb", "Ctrl-C during a long xacro expansion", ["info", "robot/a.urdf.xacro"], signal.SIGINT, 3, "cmd:info",
                 setup=lambda c: c.write("robot/a.urdf.xacro", __import__("cases.fixtures", fromlist=["x"]).arm_xacro(
                     before='<xacro:macro name="m0"><link name="l"/></xacro:macro>' + "".join(
                         f'<xacro:macro name="m{i}"><xacro:m{i - 1}/><xacro:m{i - 1}/></xacro:macro>' for i in range(1, 31)), extra="<xacro:m30/>"))))
    out.append(s("int-compensate", "Ctrl-C during compensate", ["compensate", D, "--grid", "12", "--as-built-set", "upper_arm_1=0.4001m", "--out", "c"],
                 signal.SIGINT, 6, "cmd:compensate"))
    out.append(s("int-reproduce", "Ctrl-C during reproduce --quick", ["reproduce", "--quick", "--no-xlsx", "--quiet", "--out", "r"], signal.SIGINT, 10, "cmd:reproduce"))
    out.append(s("int-view-html", "Ctrl-C while view --html builds the scene", ["view", D, "--study", "o", "--html", "s.html"], signal.SIGINT, 1.5, "cmd:view",
                 pre=[["analyze", D, "--grid", "9", "--tol", "upper_arm_?=30um", "--out", "o", "--quiet", "--in-process"]]))
    ENV = [("home-unset", {"HOME": None}, ["info", D], "ok", ()), ("home-missing", {"HOME": "/nonexistent/home"}, ["info", D], "ok", ()),
           ("pythonwarnings-error", {"PYTHONWARNINGS": "error"}, ["analyze", D, "--grid", "3", "--tol", "upper_arm_1=30um", "--out", "o", "--quiet", "--in-process"], "any", ()),
           ("tmpdir-missing", {"TMPDIR": "/nonexistent/tmp"}, ["variants", D, "--tol", "upper_arm_1=30um", "--out", "v", "--in-process"], "any", ("tmp",)),
           ("tmpdir-file", {"TMPDIR": "{work}/afile"}, ["variants", D, "--tol", "upper_arm_1=30um", "--out", "v", "--in-process"], "any", ("tmp",)),
           ("ros-path-junk", {"ROS_PACKAGE_PATH": "::/nonexistent:" + "x" * 5000}, ["info", D], "ok", ()),
           ("ament-junk", {"AMENT_PREFIX_PATH": "/nonexistent:/dev/null"}, ["info", D], "ok", ()),
           ("lc-all-bad", {"LC_ALL": "xx_XX.bogus", "LANG": "C"}, ["info", D], "ok", ()),
           ("lang-c-unicode-out", {"LC_ALL": "C", "LANG": "C", "PYTHONUTF8": "0", "PYTHONIOENCODING": "ascii"}, ["info", D, "--set", "upper_arm=400000µm"], "any", ()),
           ("mplbackend-bad", {"MPLBACKEND": "nonsense"}, ["analyze", D, "--grid", "3", "--tol", "upper_arm_1=30um", "--out", "o", "--quiet", "--in-process"], "any", ("mplbackend|backend",)),
           ("numba-threads-0", {"NUMBA_NUM_THREADS": "0"}, ["analyze", D, "--grid", "3", "--tol", "upper_arm_1=30um", "--out", "o", "--quiet", "--in-process"], "any", ("numba",)),
           ("omp-threads-bad", {"OMP_NUM_THREADS": "-1"}, ["analyze", D, "--grid", "3", "--tol", "upper_arm_1=30um", "--out", "o", "--quiet", "--in-process"], "any", ()),
           ("columns-zero", {"COLUMNS": "0"}, ["analyze", "--help"], "ok", ()),
           ("dask-config-bad", {"DASK_DISTRIBUTED__WORKER__MEMORY__TARGET": "banana"}, ["analyze", D, "--grid", "3", "--tol", "upper_arm_?=30um", "--out", "o", "--quiet", "--workers", "1"], "any", ())]
    for cid, env, argv, e, w in ENV:
        out.append(Case(f"env-{cid}", f"environment {env}", ("env", f"cmd:{argv[0]}"), argv=argv, env=env, expect=e, words=w, timeout=120,
                        setup=(lambda c: c.write("afile", "x")) if cid == "tmpdir-file" else None))
    return out
