"""Values people type on the command line: units, numbers, syntax (each refused before any heavy work)."""

from __future__ import annotations

from lib import Case

D = "delta_revolute"
ANA = ["analyze", D, "--grid", "3", "--out", "o", "--quiet", "--in-process"]


def c(cid, desc, areas, argv, expect="refuse", words=(), **kw):
    return Case(cid, desc, areas, argv=argv, expect=expect, words=words, **kw)


def cases():
    out = []
    # --set (info: cheap)
    SET = [
        ("bare", "upper_arm=0.35", ("upper_arm", "0.35", "unit|m"), "refuse"),
        ("bare-angle", "motor_upper=75", ("motor_upper", "75", "unit|deg|rad"), "refuse"),
        ("zero-bare", "upper_arm=0", ("upper_arm", "positive"), "refuse"),
        ("nan", "upper_arm=nan", ("upper_arm", "nan"), "refuse"),
        ("nan-unit", "upper_arm=nanm", ("upper_arm", "nan"), "refuse"),
        ("inf", "upper_arm=infmm", ("upper_arm", "inf"), "refuse"),
        ("huge", "upper_arm=1e400m", ("upper_arm", "1e400"), "refuse"),
        ("tiny", "upper_arm=1e-400m", ("upper_arm",), "refuse"),
        ("negative", "upper_arm=-0.35m", ("upper_arm", "positive"), "refuse"),
        ("wrong-unit", "upper_arm=0.35deg", ("upper_arm", "deg", "length"), "refuse"),
        ("angle-as-length", "motor_upper=75mm", ("motor_upper", "mm", "angle"), "refuse"),
        ("unknown-unit", "upper_arm=0.35xyz", ("upper_arm", "xyz"), "refuse"),
        ("area-unit", "upper_arm=0.35m**2", ("upper_arm",), "refuse"),
        ("speed-unit", "upper_arm=0.35m/s", ("upper_arm",), "refuse"),
        ("two-units", "upper_arm=0.35 m m", ("upper_arm",), "refuse"),
        ("text", "upper_arm=abc", ("upper_arm", "abc"), "refuse"),
        ("empty", "upper_arm=", ("upper_arm",), "refuse"),
        ("true", "upper_arm=True", ("upper_arm", "true"), "refuse"),
        ("hex", "upper_arm=0x1m", ("upper_arm", "0x1"), "refuse"),
        ("comma-decimal", "upper_arm=0,35m", ("upper_arm", "0,35"), "refuse"),
        ("unknown-param", "uper_arm=0.35m", ("uper_arm", "upper_arm"), "refuse"),
        ("no-equals", "upper_arm", ("--set", "upper_arm"), "refuse"),
        ("no-name", "=0.35m", ("--set",), "refuse"),
        ("cm-ok", "upper_arm=35cm", (), "ok"),
        ("space-ok", "upper_arm=350 mm", (), "ok"),
        ("micro-sign", "upper_arm=400000µm", (), "ok"),
        ("limit-reversed", "motor_lower=90deg", ("motor_lower", "motor_upper"), "refuse"),
        ("huge-length", "upper_arm=1e6m", ("upper_arm",), "any"),
        ("fullwidth-digits", "upper_arm=０.３５m", ("upper_arm",), "refuse"),
        ("percent", "upper_arm=35%", ("upper_arm", "%"), "refuse"),
    ]
    for cid, item, w, e in SET:
        out.append(c(f"set-{cid}", f"--set {item}", ("cmd:info", "opt:set"), ["info", D, "--set", item], e, w))
    out.append(c("set-twice", "--set the same parameter twice", ("cmd:info", "opt:set"),
                 ["info", D, "--set", "upper_arm=0.35m", "--set", "upper_arm=0.36m"], words=("upper_arm", "twice")))
    out.append(c("set-leader-and-follower", "--set upper_arm and upper_arm_1 together", ("cmd:info", "opt:set"),
                 ["info", D, "--set", "upper_arm=0.35m", "--set", "upper_arm_1=0.36m"], expect="any"))
    # --tol (analyze; refused before the analysis)
    TOL = [
        ("bare", "upper_arm_1=0.00003", ("upper_arm_1", "unit|um|m")),
        ("bare-large", "upper_arm_1=30", ("upper_arm_1", "30")),
        ("zero", "upper_arm_1=0um", ("upper_arm_1", "zero|width|0")),
        ("negative", "upper_arm_1=-30um", ("upper_arm_1", "-30")),
        ("reversed", "upper_arm_1=40um:-20um", ("upper_arm_1", "40um|-20um")),
        ("nan", "upper_arm_1=nanum", ("upper_arm_1", "nan")),
        ("inf", "upper_arm_1=infum", ("upper_arm_1", "inf")),
        ("wrong-unit", "upper_arm_1=30deg", ("upper_arm_1", "deg", "length")),
        ("bad-dist", "upper_arm_1=30um@weird", ("weird", "uniform|normal")),
        ("normal-nosigma", "upper_arm_1=30um@normal", ("sigma",)),
        ("normal-negsigma", "upper_arm_1=30um@normal(-1um)", ("sigma|-1um",)),
        ("truncnormal-zero", "upper_arm_1=30um@truncnormal(0um)", ("sigma|0um",)),
        ("sigma-wrong-unit", "upper_arm_1=30um@normal(1deg)", ("deg",)),
        ("glob-nomatch", "nomatch_*=30um", ("nomatch_*",)),
        ("bad-glob", "[=30um", ("[",)),
        ("double-count", "upper_arm=30um", ("upper_arm",)),
        ("limit-param", "motor_upper=1deg", ("motor_upper", "limit")),
        ("missing-bound", "upper_arm_1=", ("upper_arm_1",)),
        ("colon-only", "upper_arm_1=:30um", ("upper_arm_1",)),
        ("tiny", "upper_arm_1=1e-30um", ("upper_arm_1",)),
        ("bigger-than-part", "upper_arm_1=0.5m", ("upper_arm_1", "0.5|500")),
        ("no-equals", "upper_arm_1", ("upper_arm_1",)),
        ("star-all", "*=30um", ("motor|limit|*",)),
        ("spaces", " upper_arm_1 = 30 um ", ()),
    ]
    for cid, item, w in TOL:
        e = "ok" if cid == "spaces" else ("any" if cid in ("normal-nosigma", "tiny") else "refuse")
        if cid == "double-count":
            out.append(c(f"tol-{cid}", "--tol upper_arm with --tol upper_arm_1 (double counting)", ("cmd:analyze", "opt:tol"),
                         ANA + ["--tol", "upper_arm=30um", "--tol", "upper_arm_1=30um"], "refuse", ("upper_arm", "upper_arm_1"), timeout=60))
            continue
        out.append(c(f"tol-{cid}", f"--tol {item!r}", ("cmd:analyze", "opt:tol"), ANA + ["--tol", item], e, w, timeout=60))
    out.append(c("tol-twice", "the same parameter toleranced twice", ("cmd:analyze", "opt:tol"),
                 ANA + ["--tol", "upper_arm_1=30um", "--tol", "upper_arm_1=40um"], words=("upper_arm_1",), timeout=60))
    out.append(c("tol-none", "analyze without tolerances", ("cmd:analyze", "opt:tol"), ANA, words=("--tol",)))
    out.append(c("tol-and-file", "--tol and --tol-file together", ("cmd:analyze", "opt:tol"), ANA + ["--tol", "upper_arm_1=30um",
                 "--tol-file", "t.toml"], words=("--tol-file|both",), setup=lambda x: x.write("t.toml", '[tolerances]\n"upper_arm_1" = "30um"\n')))
    out.append(c("sigma-bare", "--sigma 0.00001 (bare)", ("cmd:analyze", "opt:sigma"),
                 ANA + ["--tol", "upper_arm_1=30um", "--distribution", "normal", "--sigma", "0.00001"], words=("sigma", "unit|um")))
    out.append(c("sigma-negative", "--sigma -5um", ("cmd:analyze", "opt:sigma"),
                 ANA + ["--tol", "upper_arm_1=30um", "--distribution", "normal", "--sigma", "-5um"], words=("sigma", "-5um|-5e-06")))
    out.append(c("distribution-bad", "--distribution cauchy", ("cmd:analyze", "opt:distribution"),
                 ANA + ["--tol", "upper_arm_1=30um", "--distribution", "cauchy"], words=("cauchy", "uniform")))
    T = ["--tol", "upper_arm_?=30um"]
    REQ = [("bare", "0.0001", ("--require", "unit|mm")), ("negative", "-0.1mm", ("require", "-0.1mm|-0.0001")), ("zero", "0mm", ("require", "0mm|0.0|positive")),
           ("nan", "nanmm", ("--require", "nan")), ("angle", "1deg", ("--require", "deg")), ("text", "tight", ("--require", "tight")),
           ("inf", "infmm", ("--require", "inf"))]
    for cid, v, w in REQ:
        out.append(c(f"require-{cid}", f"analyze --require {v}", ("cmd:analyze", "opt:require"), ANA + T + ["--require", v], words=w, timeout=60))
    GRID = [("zero", "0", ("grid|count", "0")), ("one", "1", ("--grid", "1")), ("negative", "-3", ("grid|count", "-3")),
            ("huge", "100000", ("--grid", "poses")), ("float", "3.5", ("--grid", "3.5")), ("text", "three", ("--grid", "three"))]
    for cid, v, w in GRID:
        argv = ["analyze", D, "--out", "o", "--quiet", "--in-process"] + T + ["--grid", v]
        out.append(c(f"grid-{cid}", f"--grid {v}", ("cmd:analyze", "opt:grid"), argv, "any" if cid == "one" else "refuse", w, timeout=60))
    JR = [("unknown", "ghost=0deg:10deg", ("ghost", "motor_1")), ("reversed", "motor_1=60deg:0deg", ("motor_1", "60deg|reversed|empty|lower")),
          ("bare", "motor_1=0:1", ("motor_1", "unit|deg")), ("wrong-unit", "motor_1=0mm:10mm", ("motor_1", "mm")),
          ("count-zero", "motor_1=0deg:10deg:0", ("motor_1|count", "0")), ("count-negative", "motor_1=0deg:10deg:-2", ("-2",)),
          ("count-huge", "motor_1=0deg:10deg:100000000", ("poses|limit",)), ("nan", "motor_1=nandeg:10deg", ("motor_1", "nan")),
          ("outside-limits", "motor_1=-90deg:100deg", ("motor_1", "limit|-90")), ("syntax", "motor_1=0deg", ("--joint-range",)),
          ("twice", None, ("motor_1", "twice"))]
    for cid, v, w in JR:
        extra = ["--joint-range", "motor_1=0deg:10deg", "--joint-range", "motor_1=0deg:20deg"] if v is None else ["--joint-range", v]
        argv = ["analyze", D, "--out", "o", "--quiet", "--in-process"] + T + extra
        out.append(c(f"joint-range-{cid}", f"--joint-range {v}", ("cmd:analyze", "opt:joint-range"), argv, words=w, timeout=60))
    BOX = [("syntax", ["--box", "0:1,0:1"], ("--box",)), ("bare", ["--box", "-0.1:0.1,-0.1:0.1,-1.2:-1.1"], ("--box", "unit|mm")),
           ("wrong-unit", ["--box", "0deg:1deg,0mm:1mm,-1200mm:-1100mm"], ("deg",)),
           ("unreachable", ["--box", "5m:6m,5m:6m,5m:6m", "--counts", "2"], ("pose|solved|reach",)),
           ("counts-zero", ["--box", "-10mm:10mm,-10mm:10mm,-1200mm:-1190mm", "--counts", "0"], ("--counts|count", "0")),
           ("counts-text", ["--box", "-10mm:10mm,-10mm:10mm,-1200mm:-1190mm", "--counts", "a,b"], ("--counts",)),
           ("counts-huge", ["--box", "-10mm:10mm,-10mm:10mm,-1200mm:-1190mm", "--counts", "100000"], ("poses|limit",)),
           ("nan", ["--box", "nanmm:10mm,-10mm:10mm,-1200mm:-1190mm", "--counts", "2"], ("nan",)),
           ("plane-no-xy", ["--plane", "-1200mm"], ("--xy",)), ("xy-no-plane", ["--xy", "0mm:1mm,0mm:1mm"], ("--plane",)),
           ("counts-alone", ["--counts", "3"], ("--counts",)), ("two-workspaces", ["--grid", "3", "--box", "0mm:1mm,0mm:1mm,-1200mm:-1190mm"], ("workspace",)),
           ("plane-bare", ["--plane", "-1.2", "--xy", "-10mm:10mm,-10mm:10mm", "--counts", "2"], ("--plane", "unit|mm")),
           ("samples-delta", ["--workspace-samples", "100"], ("--workspace-samples",))]
    for cid, extra, w in BOX:
        argv = ["analyze", D, "--out", "o", "--quiet", "--in-process"] + T + extra
        out.append(c(f"workspace-{cid}", f"workspace flags {' '.join(extra)}", ("cmd:analyze", "opt:workspace"), argv, words=w, timeout=60))
    SAM = [("negative", "-1", ("--samples", "-1")), ("huge", "1000000000", ("--samples|samples", "bytes|limit|memory")),
           ("float", "1e3", ("--samples", "1e3"))]
    for cid, v, w in SAM:
        out.append(c(f"samples-{cid}", f"analyze --samples {v}", ("cmd:analyze", "opt:samples"), ANA + T + ["--samples", v, "--require", "0.1mm"], words=w, timeout=60))
    out.append(c("seed-negative", "analyze --seed -1", ("cmd:analyze", "opt:seed"), ANA + T + ["--seed", "-1"], words=("--seed", "-1")))
    out.append(c("seed-huge", "analyze --seed 2**70 with samples", ("cmd:analyze", "opt:seed"),
                 ANA + T + ["--seed", str(2 ** 70), "--samples", "100", "--require", "0.2mm"], expect="any", words=("--seed",), timeout=90))
    WK = [("zero", ["--workers", "0"], ("--workers", "0")), ("negative", ["--workers", "-2"], ("--workers", "-2")),
          ("scheduler-garbage", ["--scheduler", "not-a-url"], ("not-a-url",)), ("scheduler-port", ["--scheduler", "tcp://127.0.0.1:99999"], ("99999",)),
          ("scheduler-refused", ["--scheduler", "tcp://127.0.0.1:9"], ("127.0.0.1:9",)), ("scheduler-http", ["--scheduler", "http://127.0.0.1:8786"], ("http",)),
          ("scheduler-empty", ["--scheduler", ""], ("--scheduler",)), ("scheduler-bad-host", ["--scheduler", "tcp://999.1.1.1:8786"], ("999.1.1.1",))]
    for cid, extra, w in WK:
        argv = ["analyze", D, "--grid", "3", "--out", "o", "--quiet"] + T + extra
        out.append(c(f"cluster-{cid}", f"analyze {' '.join(extra)}", ("cmd:analyze", "opt:cluster"), argv, "any" if cid == "scheduler-empty" else "refuse", w, timeout=60))
    out.append(Case("env-scheduler-garbage", "DELTATOL_SCHEDULER=garbage", ("cmd:analyze", "env"), argv=["analyze", D, "--grid", "3", "--out", "o", "--quiet"] + T,
                    env={"DELTATOL_SCHEDULER": "garbage://x"}, words=("DELTATOL_SCHEDULER|garbage",), timeout=60))
    out.append(Case("env-scheduler-refused", "DELTATOL_SCHEDULER at a closed port", ("cmd:analyze", "env"), argv=["analyze", D, "--grid", "3", "--out", "o", "--quiet"] + T,
                    env={"DELTATOL_SCHEDULER": "tcp://127.0.0.1:9"}, words=("127.0.0.1:9",), timeout=60))
    # allocate options
    AL = ["allocate", D, "--grid", "3", "--out", "a", "--quiet", "--in-process", "--no-figures"]
    F = ["--free", "upper_arm_?=5um:100um"]
    ALLOC = [("free-reversed", ["--free", "upper_arm_?=100um:5um", "--require", "0.1mm"], ("upper_arm", "100um|5um")),
             ("free-zero", ["--free", "upper_arm_?=0um:100um", "--require", "0.1mm"], ("upper_arm", "0um|positive|zero")),
             ("free-bare", ["--free", "upper_arm_?=0.000005:0.0001", "--require", "0.1mm"], ("upper_arm", "unit|um")),
             ("free-nan", ["--free", "upper_arm_?=nanum:100um", "--require", "0.1mm"], ("nan",)),
             ("free-wrong-unit", ["--free", "upper_arm_?=5deg:10deg", "--require", "0.1mm"], ("deg",)),
             ("free-syntax", ["--free", "upper_arm_?=5um", "--require", "0.1mm"], ("upper_arm", "tightest|:")),
             ("free-none", ["--require", "0.1mm"], ("--free",)),
             ("require-bare", F + ["--require", "0.0001"], ("--require", "unit|mm")),
             ("require-negative", F + ["--require", "-0.1mm"], ("require",)),
             ("probability-zero", F + ["--require", "0.1mm", "--probability", "0"], ("probability", "0")),
             ("probability-one", F + ["--require", "0.1mm", "--probability", "1"], ("probability", "1")),
             ("probability-big", F + ["--require", "0.1mm", "--probability", "1.5"], ("probability", "1.5")),
             ("probability-nan", F + ["--require", "0.1mm", "--probability", "nan"], ("probability", "nan")),
             ("probability-percent", F + ["--require", "0.1mm", "--probability", "99.73"], ("probability", "99.73")),
             ("along-bad", F + ["--require", "0.1mm", "--along", "w"], ("--along", "w")),
             ("along-double-sign", F + ["--require", "0.1mm", "--along", "+-z"], ("--along", "+-z")),
             ("along-double-letter", F + ["--require", "0.1mm", "--along", "zz"], ("--along", "zz")),
             ("cost-k-zero", F + ["--require", "0.1mm", "--cost-k", "0"], ("--cost-k|k", "0")),
             ("cost-k-negative", F + ["--require", "0.1mm", "--cost-k", "-1"], ("--cost-k|k", "-1")),
             ("cost-k-nan", F + ["--require", "0.1mm", "--cost-k", "nan"], ("--cost-k|k", "nan")),
             ("cost-k-inf", F + ["--require", "0.1mm", "--cost-k", "inf"], ("--cost-k|k", "inf")),
             ("samples-small", F + ["--require", "0.1mm", "--probability", "0.99", "--samples", "10"], ("--samples", "10")),
             ("limit-param", ["--free", "motor_upper=1deg:2deg", "--require", "0.1mm"], ("motor_upper", "limit")),
             ("tol-and-free", F + ["--free-file", "x.toml", "--require", "0.1mm"], ("--free-file|both",)),
             ("distribution-bad", F + ["--require", "0.1mm", "--distribution", "truncnormal"], ("truncnormal",)),
             ("impossible", ["--free", "upper_arm_?=50um:100um", "--require", "1um"], ("1um|0.001|requirement|tightest",))]
    for cid, extra, w in ALLOC:
        out.append(c(f"allocate-{cid}", f"allocate {' '.join(extra)}", ("cmd:allocate", "opt:allocate"), AL + extra, words=w, timeout=90,
                     setup=(lambda x: x.write("x.toml", '[free]\n"upper_arm_1" = "5um:10um"\n')) if cid == "tol-and-free" else None))
    # view options (always --html: no server)
    V = ["view", D, "--html", "s.html"]
    VQ = [("count", "20deg,30deg", ("--q", "3")), ("bare", "0.3,0.4,0.5", ("--q", "unit|deg")), ("wrong-unit", "20mm,30mm,40mm", ("mm",)),
          ("outside", "20deg,30deg,100deg", ("motor_3", "limit")), ("nan", "nandeg,30deg,40deg", ("nan",)), ("text", "a,b,c", ("a",)),
          ("empty", "", ("--q",)), ("spaces", " 20deg , 30deg , 40deg ", ()), ("huge", "1e300deg,0deg,0deg", ("motor_1",))]
    for cid, v, w in VQ:
        out.append(c(f"view-q-{cid}", f"view --q {v!r}", ("cmd:view", "opt:q"), V + [f"--q={v}"], "ok" if cid == "spaces" else ("any" if cid == "empty" else "refuse"), w, timeout=60))
    HOSTS = [("bad-ip", "999.999.999.999"), ("empty", ""), ("port-junk", "127.0.0.1:abc"), ("url", "http://127.0.0.1"), ("dash", "-1")]
    for cid, h in HOSTS:
        out.append(c(f"view-host-{cid}", f"view --host {h!r} (served: must be refused, no server left)", ("cmd:view", "opt:host"),
                     ["view", D, f"--host={h}"], "refuse", ("host",), timeout=25))
    out.append(c("view-host-html", "view --html with a bogus --host: no server, the page is written", ("cmd:view", "opt:host"),
                 V + ["--host", "999.1.1.1"], "any", ("host",), timeout=60))
    out.append(c("view-html-folder", "view --html naming a folder", ("cmd:view", "opt:html"), ["view", D, "--html", "."], words=("--html", "folder")))
    out.append(c("view-html-nofolder", "view --html into a missing folder", ("cmd:view", "opt:html"), ["view", D, "--html", "no/s.html"], words=("--html", "no")))
    out.append(c("view-html-empty", "view --html ''", ("cmd:view", "opt:html"), ["view", D, "--html", ""], words=("--html",)))
    # study options
    S = [("dt-grid-1", ["delta-tolerance", "--grid", "1"], ("--grid", "1")), ("dt-grid-huge", ["delta-tolerance", "--grid", "1000"], ("--grid", "poses")),
         ("dt-robot", ["delta-tolerance", "kuka_kr6"], ("ROBOT",)), ("sens-norobot", ["sensitivity"], ("ROBOT",)),
         ("sens-plane-0", ["sensitivity", D, "--grid-plane", "0"], ("--grid-plane", "0")),
         ("sens-plane-huge", ["sensitivity", D, "--grid-plane", "100000"], ("--grid-plane",)),
         ("sens-arm", ["sensitivity", "kuka_kr6"], ("kuka_kr6",)), ("serial-delta", ["serial-links", D], ("ROBOT", D)),
         ("serial-points-0", ["serial-links", "kuka_kr6", "--points", "0"], ("--points", "0")),
         ("serial-samples-huge", ["serial-links", "kuka_kr6", "--link-samples", "10000000000"], ("--link-samples", "memory|bytes|limit")),
         ("serial-seed-neg", ["serial-links", "kuka_kr6", "--seed", "-1"], ("--seed",)),
         ("cal-grid", ["calibration", "--grid", "5"], ("--grid",)), ("name-bad", ["tolerance"], ("tolerance",)),
         ("cal-workers", ["calibration", "--workers", "2"], ("--workers",)), ("sens-workers-0", ["sensitivity", D, "--workers", "0"], ("--workers", "0"))]
    for cid, extra, w in S:
        out.append(c(f"study-{cid}", f"study {' '.join(extra)}", ("cmd:study", "opt:study"), ["study", *extra, "--out", "s", "--quiet"], words=w, timeout=60))
    # variants options
    VA = ["variants", D, "--out", "v", "--in-process"]
    VAR = [("n-zero", ["--tol", "upper_arm_1=30um", "--mode", "monte-carlo", "--count", "0"], ("--count|samples", "0")),
           ("n-negative", ["--tol", "upper_arm_1=30um", "--mode", "sweep", "--count", "-3"], ("--count|samples", "-3")),
           ("n-huge", ["--tol", "upper_arm_1=30um", "--mode", "monte-carlo", "--count", "10000000"], ("--count|files", "limit|65,536|too")),
           ("corners-many", ["--tol", "*.x=1um", "--tol", "*.y=1um", "--tol", "*.z=1um", "--tol", "*.roll=1urad", "--tol", "*.pitch=1urad", "--tol", "*.yaw=1urad"],
            ("corners", "2^18|262,144|262144")),
           ("mode-bad", ["--tol", "upper_arm_1=30um", "--mode", "grid"], ("grid", "corners")),
           ("seed-neg", ["--tol", "upper_arm_1=30um", "--mode", "monte-carlo", "--count", "3", "--seed", "-5"], ("--seed",)),
           ("tol-bare", ["--tol", "upper_arm_1=0.00003"], ("upper_arm_1", "unit|um")),
           ("sobol-n1", ["--tol", "upper_arm_1=30um", "--mode", "sobol", "--count", "1"], ("--count|sobol",))]
    for cid, extra, w in VAR:
        e = "any" if cid == "sobol-n1" else "refuse"
        argv = (["variants", "arm.urdf", "--out", "v", "--in-process"] + extra) if cid == "corners-many" else VA + extra
        out.append(c(f"variants-{cid}", f"variants {' '.join(extra)}", ("cmd:variants", "opt:variants"), argv, e, w, timeout=60,
                     setup=(lambda x: x.write("arm.urdf", __import__("cases.fixtures", fromlist=["x"]).arm_urdf())) if cid == "corners-many" else None))
    # compensate / calibrate options
    CO = ["compensate", D, "--grid", "3", "--out", "c"]
    COMP = [("none", [], ("--as-built",)), ("bare", ["--as-built-set", "upper_arm_1=0.4001"], ("upper_arm_1", "unit|m")),
            ("unknown", ["--as-built-set", "ghost=1m"], ("ghost",)), ("nan", ["--as-built-set", "upper_arm_1=nanm"], ("upper_arm_1", "nan")),
            ("wrong-unit", ["--as-built-set", "upper_arm_1=1deg"], ("upper_arm_1", "deg")), ("limit", ["--as-built-set", "motor_upper=70deg"], ("motor_upper",)),
            ("syntax", ["--as-built-set", "upper_arm_1"], ("--as-built-set",)),
            ("twice", ["--as-built-set", "upper_arm_1=0.4001m", "--as-built-set", "upper_arm_1=0.4002m"], ("upper_arm_1",)),
            ("negative", ["--as-built-set", "upper_arm_1=-0.4m"], ("upper_arm_1", "positive")),
            ("unassemblable", ["--as-built-set", "lower_arm=0.1m"], ("lower_arm|assembl",))]
    for cid, extra, w in COMP:
        out.append(c(f"compensate-{cid}", f"compensate {' '.join(extra)}", ("cmd:compensate", "opt:as-built"), CO + extra, words=w, timeout=90))
    out.append(c("calibrate-params-unknown", "calibrate --parameters ghost", ("cmd:calibrate", "opt:parameters"),
                 ["calibrate", D, "--measurements", "m.csv", "--out", "k", "--parameters", "ghost"], words=("ghost",),
                 setup=lambda x: x.write("m.csv", "motor_1_deg,motor_2_deg,motor_3_deg,x_mm,y_mm,z_mm\n0,0,0,0,0,-1000\n")))
    out.append(c("calibrate-params-empty", "calibrate --parameters ','", ("cmd:calibrate", "opt:parameters"),
                 ["calibrate", D, "--measurements", "m.csv", "--out", "k", "--parameters", ","], words=("--parameters",),
                 setup=lambda x: x.write("m.csv", "motor_1_deg,motor_2_deg,motor_3_deg,x_mm,y_mm,z_mm\n0,0,0,0,0,-1000\n")))
    out.append(c("calibrate-params-limit", "calibrate --parameters motor_upper", ("cmd:calibrate", "opt:parameters"),
                 ["calibrate", D, "--measurements", "m.csv", "--out", "k", "--parameters", "motor_upper"], words=("motor_upper",),
                 setup=lambda x: x.write("m.csv", "motor_1_deg,motor_2_deg,motor_3_deg,x_mm,y_mm,z_mm\n0,0,0,0,0,-1000\n")))
    # argparse-level
    out.append(c("cli-no-command", "deltatol with no command", ("cmd:help",), [], words=("command|required",)))
    out.append(c("cli-unknown-command", "deltatol analyse (British spelling)", ("cmd:help",), ["analyse", D], words=("analyse",)))
    out.append(c("cli-check-extra", "deltatol check with an extra argument", ("cmd:check",), ["check", "extra"], words=("extra",)))
    out.append(c("reproduce-out-file", "reproduce --out onto an existing file", ("cmd:reproduce", "out"), ["reproduce", "--quick", "--out", "f.txt"],
                 words=("--out", "f.txt"), setup=lambda x: x.sentinel("f.txt")))
    out.append(c("reproduce-out-userdir", "reproduce --out onto a user's non-empty folder", ("cmd:reproduce", "out"),
                 ["reproduce", "--quick", "--quiet", "--out", "mine"], words=("mine",), setup=lambda x: x.sentinel_dir("mine"), timeout=200))
    return out
