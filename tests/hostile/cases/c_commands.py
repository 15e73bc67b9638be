"""Each command on valid input, checked against independent computations (closed form written here)."""

from __future__ import annotations

import csv
from pathlib import Path
import json
import math

from lib import Case, read_csv

#: the user Delta bundled with the tests (tests/data), as a user's own xacro
MY_DELTA = Path(__file__).resolve().parents[2] / "data" / "my_delta.urdf.xacro"

from .fixtures import CAL_POSES, arm_fk, arm_urdf, delta_fk, delta_measurements, delta_worst_upper, grid

D = "delta_revolute"


def _chk_check(c, r):
    return [] if "-1368.4066" in r.stdout else [("silent wrong", "platform centre at 80,80,80 deg is not -1368.4066 mm")]


def _chk_analyze_delta(c, r):
    rows = read_csv(c.work / "o/worst_case.csv")
    got = max(float(x["error_um"]) for x in rows)
    qs = grid(*[math.radians(v) for v in (-40, 80)], 3, 3)
    want = delta_worst_upper(qs, 30e-6) * 1e6
    return [] if abs(got - want) < 1e-3 else [("silent wrong", f"worst case {got} um, brute force over the 8 corners {want} um")]


def _chk_arm_analyze(c, r):
    # tol +-50um on j2.x and tool_joint.x: error = d1 R(q1) ex + d2 R(q1+q2) ex -> worst = t sqrt(2 + 2|cos q2|)
    rows = read_csv(c.work / "o/worst_case.csv")
    bad = []
    for x in rows:
        q2 = math.radians(float(x["j2_deg"])) if "j2_deg" in x else float(x["j2_rad"])
        want = 50 * math.sqrt(2 + 2 * abs(math.cos(q2)))
        if abs(float(x["error_um"]) - want) > 1e-4:
            bad.append((x["error_um"], want))
    return [("silent wrong", f"{len(bad)} poses differ from t*sqrt(2+2|cos q2|), e.g. {bad[0]}")] if bad else []


def _chk_compensate_arm(c, r):
    rows = read_csv(c.work / "c/compensation.csv")
    bad = 0
    for x in rows:
        keys = [k for k in x if k.startswith("command_")]
        if not keys:
            return [("silent wrong", f"no compensated columns: {list(x)}")]
        def ang(prefix, j):
            for k in x:
                if k.startswith(prefix) and j in k:
                    v = float(x[k])
                    return math.radians(v) if k.endswith("deg") else v
            raise KeyError(prefix + j)
        q1, q2 = ang("j1_", "j1"), ang("j2_", "j2")
        if x.get("ok", "True") in ("False", "false", "0"):
            continue
        k1, k2 = ang("command_j1", "j1"), ang("command_j2", "j2")
        want = arm_fk(q1, q2)
        got = arm_fk(k1, k2, l1=0.3005)
        if math.dist(want, got) > 1.5e-8:  # the CSV gives the command to 1e-6 deg (9e-9 m at 0.5 m)
            bad += 1
    return [("silent wrong", f"{bad} compensated commands do not put the as-built tool on the nominal point")] if bad else []


def _chk_calibrate(c, r):
    rows = read_csv(c.work / "k/identified_parameters.csv")
    vals = {x["parameter"]: float(x["identified_m"]) for x in rows}
    want = {"upper_arm_1": 0.4002, "upper_arm_2": 0.3999, "upper_arm_3": 0.4}
    bad = {k: (vals.get(k), v) for k, v in want.items() if vals.get(k) is None or abs(vals[k] - v) > 1e-9}
    return [("silent wrong", f"identified {bad}")] if bad else []


def _chk_alloc_arm(c, r):
    rows = read_csv(c.work / "a/allocation.csv")
    t = {x["parameter"]: float(x["tolerance_um"]) for x in rows}
    # worst over poses (q2 = 0 in the grid) is t1 + t2 <= 100 um, cost 1/t1 + 1/t2: t1 = t2 = 50 um
    bad = {k: v for k, v in t.items() if abs(v - 50.0) > 0.5}
    return [("silent wrong", f"allocated {t}, optimum 50 um each")] if bad else []


def _chk_variants(c, r):
    rows = read_csv(c.work / "v/index.csv")
    import xml.etree.ElementTree as ET
    bad = []
    for x in rows:
        f = [v for k, v in x.items() if k.endswith("file") or k == "urdf"]
        path = c.work / "v" / (f[0] if f else "")
        root = ET.parse(path).getroot()
        for j in root.findall("joint"):
            if j.get("name") == "j2":
                got = float(j.find("origin").get("xyz").split()[0])
        dev = [float(v) for k, v in x.items() if "j2.x" in k]
        if not dev:
            return [("silent wrong", f"index.csv has no j2.x column: {list(x)}")]
        d = dev[0] * (1e-6 if any(k.endswith("_um") and "j2.x" in k for k in x) else 1)
        if not (abs(got - (0.3 + d)) < 1e-12 or abs(got - d) < 1e-12):
            bad.append((got, d))
    return [("silent wrong", f"variant URDFs' j2.x disagree with index.csv: {bad[:2]}")] if bad else []


def _chk_view_html(c, r):
    text = (c.work / "s.html").read_text(errors="replace")
    return [] if "<html" in text.lower() and len(text) > 10000 else [("silent wrong", "scene.html is not a page")]


def cases():
    out = []
    out.append(Case("cmd-check", "deltatol check prints the papers' reference poses", ("cmd:check",), argv=["check"], expect="ok", check=_chk_check))
    out.append(Case("cmd-help", "deltatol --help", ("cmd:help",), argv=["--help"], expect="ok"))
    for sub in ["info", "check", "variants", "analyze", "allocate", "compensate", "study", "calibrate", "view", "reproduce"]:
        out.append(Case(f"cmd-help-{sub}", f"deltatol {sub} --help", (f"cmd:{sub}",), argv=[sub, "--help"], expect="ok"))
    for rb in ["delta_revolute", "delta_prismatic", "abb_irb2600", "kuka_kr6"]:
        out.append(Case(f"cmd-info-{rb}", f"info {rb}", ("cmd:info",), argv=["info", rb], expect="ok"))
    out.append(Case("cmd-info-my-delta", "info of a user Delta that includes $(find deltatol) macros", ("cmd:info", "fmt:xacro"),
                    argv=["info", "my/my_delta.urdf.xacro"], expect="ok",
                    setup=lambda c: c.write("my/my_delta.urdf.xacro", MY_DELTA.read_text())))
    out.append(Case("cmd-analyze-delta", "analyze upper_arm_? +-30um on a 3^3 grid equals brute force over the corners (closed form)",
                    ("cmd:analyze",), argv=["analyze", D, "--grid", "3", "--tol", "upper_arm_?=30um", "--out", "o", "--quiet", "--in-process"],
                    expect="ok", check=_chk_analyze_delta, timeout=90))
    out.append(Case("cmd-analyze-delta-samples", "analyze with Monte Carlo: probabilities in [0,1], no NaN",
                    ("cmd:analyze",), argv=["analyze", D, "--grid", "3", "--tol", "upper_arm_?=30um", "--samples", "200", "--require", "0.15mm",
                                            "--out", "o", "--quiet", "--in-process"], expect="ok", timeout=90,
                    check=lambda c, r: [("silent wrong", "p_within outside [0,1]")] if any(not 0 <= float(x["p_within"]) <= 1 for x in read_csv(c.work / "o/statistics.csv")) else []))
    out.append(Case("cmd-analyze-arm", "analyze a 2R URDF with j2.x, tool_joint.x +-50um: worst = t sqrt(2+2|cos q2|)", ("cmd:analyze", "fmt:urdf"),
                    argv=["analyze", "arm.urdf", "--grid", "5", "--tol", "j2.x=50um", "--tol", "tool_joint.x=50um", "--out", "o", "--quiet", "--in-process"],
                    setup=lambda c: c.write("arm.urdf", arm_urdf()), expect="ok", check=_chk_arm_analyze, timeout=90))
    out.append(Case("cmd-analyze-arm-failed-poses", "analyze with a pose file of which one row is out of limits: reported, aggregate finite",
                    ("cmd:analyze", "fmt:poses-csv"), argv=["analyze", "arm.urdf", "--poses", "p.csv", "--tol", "j2.x=50um", "--out", "o", "--quiet", "--in-process"],
                    setup=lambda c: (c.write("arm.urdf", arm_urdf()), c.write("p.csv", "j1_deg,j2_deg\n10,20\n10,400\n30,0\n")), expect="ok", timeout=90,
                    check=lambda c, r: [] if "left out" in r.stdout and "row 3" in r.stdout else [("misleading", "the failed row is not reported with its number")]))
    out.append(Case("cmd-compensate-arm", "compensate an as-built arm (j2.x = 300.5 mm): the commands put the as-built tool on the nominal point",
                    ("cmd:compensate", "fmt:urdf"), argv=["compensate", "arm.urdf", "--grid", "3", "--joint-range", "j1=-60deg:60deg", "--joint-range", "j2=20deg:120deg",
                                                          "--as-built-set", "j2.x=300.5mm", "--out", "c"],
                    setup=lambda c: c.write("arm.urdf", arm_urdf()), expect="ok", check=_chk_compensate_arm, timeout=90))
    out.append(Case("cmd-calibrate-delta", "calibrate the upper arms from exact measurements of a known as-built Delta (closed form)",
                    ("cmd:calibrate", "fmt:measurements-csv"), argv=["calibrate", D, "--measurements", "m.csv", "--out", "k",
                                                                      "--parameters", "upper_arm_1,upper_arm_2,upper_arm_3"],
                    setup=lambda c: c.write("m.csv", delta_measurements(CAL_POSES, upper=(0.4002, 0.3999, 0.4))), expect="ok", check=_chk_calibrate, timeout=120))
    out.append(Case("cmd-allocate-arm", "allocate j2.x and tool_joint.x for 0.1 mm on a 2R arm: 50 um each (closed form)", ("cmd:allocate", "fmt:urdf"),
                    argv=["allocate", "arm.urdf", "--grid", "5", "--free", "j2.x=2um:300um", "--free", "tool_joint.x=2um:300um", "--require", "0.1mm",
                          "--out", "a", "--quiet", "--in-process", "--no-figures"],
                    setup=lambda c: c.write("arm.urdf", arm_urdf()), expect="ok", check=_chk_alloc_arm, timeout=120))
    out.append(Case("cmd-allocate-delta", "allocate the upper arms of the Delta for 0.1 mm", ("cmd:allocate",),
                    argv=["allocate", D, "--grid", "3", "--free", "upper_arm_?=2um:300um", "--require", "0.1mm", "--out", "a", "--quiet", "--in-process"],
                    expect="ok", timeout=120,
                    check=lambda c, r: [("silent wrong", f"the allocation's worst case {w} m over the requirement")]
                    if (w := json.loads((c.work / "a/summary.json").read_text()).get("certificate", {}).get("worst", 0) or 0) and isinstance(w, float) and w > 1e-4 * 1.0005 else []))
    out.append(Case("cmd-variants-arm", "variants of a 2R URDF: each file's j2 origin equals the index's deviation", ("cmd:variants", "fmt:urdf"),
                    argv=["variants", "arm.urdf", "--tol", "j2.x=50um", "--mode", "sweep", "--count", "3", "--out", "v", "--in-process"],
                    setup=lambda c: c.write("arm.urdf", arm_urdf()), expect="ok", check=_chk_variants, timeout=60))
    for mode in ["corners", "sweep", "monte-carlo", "sobol"]:
        out.append(Case(f"cmd-variants-{mode}", f"variants --mode {mode} of the Delta", ("cmd:variants",),
                        argv=["variants", D, "--tol", "upper_arm_1=30um", "--tol", "lower_arm_2=-20um:40um", "--mode", mode, "--count", "4", "--out", "v", "--in-process"],
                        expect="ok", timeout=90))
    out.append(Case("cmd-view-html", "view --html writes one page and starts no server", ("cmd:view",), argv=["view", D, "--html", "s.html", "--q", "20deg,30deg,40deg"],
                    expect="ok", check=_chk_view_html, timeout=60))
    out.append(Case("cmd-view-study-analysis", "view --study of an analyze folder", ("cmd:view", "fmt:study-folder"),
                    argv=["view", D, "--study", "o", "--html", "s.html"], pre=[["analyze", D, "--grid", "3", "--tol", "upper_arm_?=30um", "--out", "o", "--quiet", "--in-process"]],
                    expect="ok", timeout=90))
    out.append(Case("cmd-view-study-other-robot", "view --study of a folder made for another geometry is refused, naming it", ("cmd:view", "fmt:study-folder"),
                    argv=["view", D, "--set", "upper_arm=0.35m", "--study", "o", "--html", "s.html"],
                    pre=[["analyze", D, "--grid", "3", "--tol", "upper_arm_?=30um", "--out", "o", "--quiet", "--in-process"]], words=("upper_arm",), timeout=90))
    SF = [("missing", None, ("nowhere",)), ("file", "file", ("st",)), ("empty", "empty", ("st",)),
          ("bad-json", {"summary.json": "{not json", "worst_case.csv": "x\n1\n"}, ("summary.json",)),
          ("json-array", {"summary.json": "[1,2]", "worst_case.csv": "x\n1\n"}, ("summary.json",)),
          ("nan-json", {"summary.json": '{"robot": NaN}', "worst_case.csv": "x\n1\n"}, ("summary.json|robot",)),
          ("csv-only", {"worst_case.csv": "motor_1_deg\n1\n"}, ("st",)),
          ("canary-link", "canary", ("summary.json|st",)), ("fifo-summary", "fifo", ("summary.json|st",)),
          ("binary", {"summary.json": "\x00\xff garbage"}, ("summary.json|st",))]
    for cid, content, w in SF:
        def setup(c, content=content):
            st = c.work / "st"
            if content is None:
                return
            if content == "file":
                c.write("st", "x")
            elif content == "empty":
                st.mkdir()
            elif content == "canary":
                st.mkdir()
                import os
                os.symlink(c.canary, st / "summary.json")
                c.write("st/worst_case.csv", "motor_1_deg\n1\n")
            elif content == "fifo":
                st.mkdir()
                import os
                os.mkfifo(st / "summary.json")
                c.write("st/worst_case.csv", "motor_1_deg\n1\n")
            else:
                for k, v in content.items():
                    c.write(f"st/{k}", v)
        out.append(Case(f"view-study-{cid}", f"view --study of a folder: {cid}", ("cmd:view", "fmt:study-folder"),
                        argv=["view", D, "--study", "nowhere" if content is None else "st", "--html", "s.html"], setup=setup, words=w, timeout=30))
    out.append(Case("view-study-tampered-csv", "an analyze folder whose worst_case.csv was edited to hold NaN", ("cmd:view", "fmt:study-folder"),
                    shell="$DT analyze delta_revolute --grid 3 --tol 'upper_arm_?=30um' --out o --quiet --in-process >/dev/null && "
                          "sed -i '2s/[0-9.]*e-\\?[0-9]*,/nan,/4' o/worst_case.csv && $DT view delta_revolute --study o --html s.html",
                    expect="any", words=("worst_case.csv|nan",), timeout=90))
    out.append(Case("view-study-truncated", "an analyze folder with worst_case.csv cut short", ("cmd:view", "fmt:study-folder"),
                    shell="$DT analyze delta_revolute --grid 3 --tol 'upper_arm_?=30um' --out o --quiet --in-process >/dev/null && "
                          "head -c 300 o/worst_case.csv > o/w && mv o/w o/worst_case.csv && $DT view delta_revolute --study o --html s.html",
                    expect="refuse", words=("worst_case.csv",), timeout=90))
    out.append(Case("cmd-study-delta-tolerance", "study delta-tolerance --grid 3", ("cmd:study",), argv=["study", "delta-tolerance", "--grid", "3", "--out", "s", "--quiet"],
                    expect="ok", timeout=200))
    out.append(Case("cmd-study-sensitivity", "study sensitivity --grid-plane 4", ("cmd:study",),
                    argv=["study", "sensitivity", D, "--grid-plane", "4", "--out", "s", "--quiet", "--in-process"], expect="ok", timeout=200))
    out.append(Case("cmd-study-serial", "study serial-links kuka_kr6 --points 2 --link-samples 5 --no-xlsx", ("cmd:study",),
                    argv=["study", "serial-links", "kuka_kr6", "--points", "2", "--link-samples", "5", "--no-xlsx", "--out", "s", "--quiet"], expect="ok", timeout=200))
    out.append(Case("cmd-reproduce-quick", "reproduce --quick --no-xlsx: a smoke run of every study", ("cmd:reproduce",),
                    argv=["reproduce", "--quick", "--no-xlsx", "--quiet", "--out", "r"], expect="ok", timeout=400))
    out.append(Case("cmd-analyze-workers", "analyze --workers 2 (a local Dask cluster): no process or file left", ("cmd:analyze", "concurrency"),
                    argv=["analyze", D, "--grid", "3", "--tol", "upper_arm_?=30um", "--samples", "100", "--require", "0.2mm", "--out", "o", "--quiet", "--workers", "2"],
                    expect="ok", timeout=200))
    out.extend(deprecated_cases())
    return out


# --- the old spellings of the redesign (deprecated aliases, kept for one release) --------------

def _warned(r, old, new):
    """(flags) unless stderr holds the one line `deltatol: warning: OLD is deprecated; use NEW`."""
    line = f"deltatol: warning: {old} is deprecated; use {new}"
    n = r.stderr.count(line)
    return [] if n == 1 else [("misleading", f"{n} lines {line!r} on stderr, not one")]


def _same_folder(c, a, b):
    """(flags) unless folders a and b (under work) hold the same files with the same bytes."""
    def files(rel):
        top = c.work / rel
        return {p.relative_to(top).as_posix(): p.read_bytes() for p in sorted(top.rglob("*")) if p.is_file()}
    fa, fb = files(a), files(b)
    if not fa:
        return [("silent wrong", f"{a} holds no file")]
    if fa.keys() != fb.keys():
        return [("silent wrong", f"{a} and {b} hold different files: {sorted(fa.keys() ^ fb.keys())[:4]}")]
    diff = [k for k in fa if fa[k] != fb[k]]
    return [("silent wrong", f"{a} and {b} differ in {diff[:4]}")] if diff else []


def deprecated_cases():
    out = []
    VN = ["variants", D, "--tol", "upper_arm_1=30um", "--mode", "sweep", "--in-process"]
    out.append(Case("deprecated-variants-n", "variants --n 3 warns once and writes the same folder as --count 3", ("cmd:variants", "deprecated"),
                    argv=VN + ["--n", "3", "--out", "v"], pre=[VN + ["--count", "3", "--out", "w"]], expect="ok", timeout=90,
                    check=lambda c, r: _warned(r, "--n", "--count") + _same_folder(c, "v", "w")))
    out.append(Case("deprecated-variants-n-twice", "variants --n 2 --n 3: one warning, the last value (as --count 3)", ("cmd:variants", "deprecated"),
                    argv=VN + ["--n", "2", "--n", "3", "--out", "v"], pre=[VN + ["--count", "3", "--out", "w"]], expect="ok", timeout=90,
                    check=lambda c, r: _warned(r, "--n", "--count") + _same_folder(c, "v", "w")))
    out.append(Case("deprecated-variants-n-zero", "variants --n 0 (the old spelling of a bad count) is refused, naming --count",
                    ("cmd:variants", "deprecated"), argv=VN[:5] + ["monte-carlo", "--in-process", "--n", "0", "--out", "v"],
                    words=("--count|samples", "0"), timeout=60, check=lambda c, r: _warned(r, "--n", "--count")))
    out.append(Case("deprecated-variants-n-text", "variants --n three: argparse's refusal, no traceback", ("cmd:variants", "deprecated"),
                    argv=VN + ["--n", "three", "--out", "v"], words=("--n", "three"), timeout=60))
    out.append(Case("deprecated-study-robot", "study sensitivity --robot delta_revolute warns and runs as the positional ROBOT",
                    ("cmd:study", "deprecated"), argv=["study", "sensitivity", "--robot", D, "--grid-plane", "4", "--out", "s", "--quiet", "--in-process"],
                    expect="ok", timeout=200, check=lambda c, r: _warned(r, "--robot", "the positional ROBOT")))
    out.append(Case("deprecated-study-robot-both-same", "study sensitivity delta_revolute --robot delta_revolute (the same robot twice) runs",
                    ("cmd:study", "deprecated"), argv=["study", "sensitivity", D, "--robot", D, "--grid-plane", "4", "--out", "s", "--quiet", "--in-process"],
                    expect="ok", timeout=200, check=lambda c, r: _warned(r, "--robot", "the positional ROBOT")))
    out.append(Case("deprecated-study-robot-conflict", "study sensitivity delta_revolute --robot delta_prismatic names two robots: refused",
                    ("cmd:study", "deprecated"), argv=["study", "sensitivity", D, "--robot", "delta_prismatic", "--out", "s", "--quiet"],
                    words=("ROBOT", "--robot", "delta_prismatic"), timeout=60))
    out.append(Case("deprecated-study-robot-unknown", "study sensitivity --robot ghost: refused, naming the choices",
                    ("cmd:study", "deprecated"), argv=["study", "sensitivity", "--robot", "ghost", "--out", "s", "--quiet"],
                    words=("ghost", D), timeout=60))
    out.append(Case("deprecated-study-robot-wrong-study", "study delta-tolerance --robot kuka_kr6: refused as with the positional ROBOT",
                    ("cmd:study", "deprecated"), argv=["study", "delta-tolerance", "--robot", "kuka_kr6", "--out", "s", "--quiet"],
                    words=("ROBOT",), timeout=60))
    out.append(Case("deprecated-study-samples", "study serial-links kuka_kr6 --samples 5 warns and runs as --link-samples 5",
                    ("cmd:study", "deprecated"), argv=["study", "serial-links", "kuka_kr6", "--points", "2", "--samples", "5", "--no-xlsx", "--out", "s", "--quiet"],
                    expect="ok", timeout=200, check=lambda c, r: _warned(r, "--samples", "--link-samples")))
    out.append(Case("deprecated-study-samples-huge", "study serial-links --samples 10^10 (old spelling): refused, naming --link-samples",
                    ("cmd:study", "deprecated"), argv=["study", "serial-links", "kuka_kr6", "--samples", "10000000000", "--out", "s", "--quiet"],
                    words=("--link-samples", "memory|bytes|limit"), timeout=60))
    FREE = '[free]\n"upper_arm_?" = "2um:300um"\n'
    AL = ["allocate", D, "--grid", "3", "--require", "0.1mm", "--out", "a", "--quiet", "--in-process", "--no-figures"]
    out.append(Case("deprecated-allocate-tol-file", "allocate --tol-file f.toml warns and allocates as --free-file f.toml",
                    ("cmd:allocate", "deprecated", "fmt:toml"), argv=AL + ["--tol-file", "f.toml"], pre=[AL[:7] + ["b", *AL[8:], "--free-file", "f.toml"]],
                    setup=lambda c: c.write("f.toml", FREE), expect="ok", timeout=150,
                    check=lambda c, r: _warned(r, "--tol-file", "--free-file") + _same_folder_csv(c, "a", "b", "allocation.csv")))
    out.append(Case("deprecated-allocate-tol-file-and-free", "allocate --tol-file with --free items: refused, naming --free-file",
                    ("cmd:allocate", "deprecated"), argv=AL + ["--free", "upper_arm_?=5um:100um", "--tol-file", "f.toml"],
                    setup=lambda c: c.write("f.toml", FREE), words=("--free-file|both",), timeout=60))
    out.append(Case("deprecated-allocate-tol-file-missing", "allocate --tol-file none.toml: refused, naming the file",
                    ("cmd:allocate", "deprecated"), argv=AL + ["--tol-file", "none.toml"], words=("none.toml",), timeout=60))
    for sub, argv in [("info", ["info", D, "--quiet"]), ("check", ["check", "--quiet"]),
                      ("view", ["view", D, "--html", "s.html", "--quiet"]),
                      ("compensate", ["compensate", D, "--grid", "3", "--as-built-set", "upper_arm_1=0.4001m", "--out", "c", "--quiet"])]:
        out.append(Case(f"quiet-{sub}", f"{sub} --quiet (every command takes it)", (f"cmd:{sub}", "opt:quiet"), argv=argv, expect="ok", timeout=120,
                        check=lambda c, r: [("misleading", "a warning printed with --quiet")] if "deltatol: warning" in r.stderr else []))
    return out


def _same_folder_csv(c, a, b, name):
    ta, tb = (c.work / a / name).read_text(), (c.work / b / name).read_text()
    return [] if ta == tb else [("silent wrong", f"{a}/{name} and {b}/{name} differ")]
