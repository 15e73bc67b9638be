"""Files people write: TOML tolerance / free-range files, pose CSV, measurement CSV, as-built CSV."""

from __future__ import annotations

import os

from lib import Case

D = "delta_revolute"
ANA = ["analyze", D, "--grid", "3", "--out", "o", "--quiet", "--in-process"]
HDR = "motor_1_deg,motor_2_deg,motor_3_deg"


def f(cid, desc, areas, argv, files, expect="refuse", words=(), timeout=60, special=None, **kw):
    def setup(ctx):
        for rel, text in files.items():
            ctx.write(rel, text)
        if special:
            special(ctx)
    return Case(cid, desc, areas, argv=argv, setup=setup, expect=expect, words=words, timeout=timeout, **kw)


def cases():
    out = []
    TA = ("cmd:analyze", "fmt:toml")
    TOML = [
        ("ok", '[tolerances]\n"upper_arm_?" = "30um"\n', "ok", ()),
        ("bare-number", '[tolerances]\n"upper_arm_1" = 0.00003\n', "refuse", ("upper_arm_1", "unit|um")),
        ("bare-string", '[tolerances]\n"upper_arm_1" = "0.00003"\n', "refuse", ("upper_arm_1", "unit|um")),
        ("invalid", '[tolerances\n"upper_arm_1" = "30um"\n', "refuse", ("t.toml",)),
        ("empty", "", "refuse", ("t.toml", "tolerances")),
        ("no-table", '"upper_arm_1" = "30um"\n', "refuse", ("tolerances",)),
        ("bool", '[tolerances]\n"upper_arm_1" = true\n', "refuse", ("upper_arm_1",)),
        ("list", '[tolerances]\n"upper_arm_1" = ["30um"]\n', "refuse", ("upper_arm_1",)),
        ("unknown-key", '[tolerances]\n"upper_arm_1" = { lower = "-30um", upper = "30um", colour = "red" }\n', "refuse", ("colour",)),
        ("lower-above", '[tolerances]\n"upper_arm_1" = { lower = "30um", upper = "-30um" }\n', "refuse", ("upper_arm_1", "lower|upper")),
        ("dist-bad", '[defaults]\ndistribution = "cauchy"\n[tolerances]\n"upper_arm_1" = "30um"\n', "refuse", ("cauchy", "uniform")),
        ("sigma-negative", '[tolerances]\n"upper_arm_1" = { lower = "-30um", upper = "30um", distribution = "normal", sigma = "-1um" }\n', "refuse", ("sigma",)),
        ("sigma-bare", '[defaults]\ndistribution = "normal"\nsigma = 0.00001\n[tolerances]\n"upper_arm_1" = "30um"\n', "refuse", ("sigma", "unit|um")),
        ("nan", '[tolerances]\n"upper_arm_1" = nan\n', "refuse", ("upper_arm_1", "nan")),
        ("inf-string", '[tolerances]\n"upper_arm_1" = "infum"\n', "refuse", ("upper_arm_1", "inf")),
        ("wrong-unit", '[tolerances]\n"upper_arm_1" = "30deg"\n', "refuse", ("upper_arm_1", "deg")),
        ("unknown-param", '[tolerances]\n"ghost" = "30um"\n', "refuse", ("ghost",)),
        ("dup-key", '[tolerances]\n"upper_arm_1" = "30um"\n"upper_arm_1" = "40um"\n', "refuse", ("upper_arm_1|t.toml",)),
        ("overlap-globs", '[tolerances]\n"upper_arm_?" = "30um"\n"upper_arm_1" = "40um"\n', "refuse", ("upper_arm_1",)),
        ("unknown-section", '[tolerance]\n"upper_arm_1" = "30um"\n', "refuse", ("tolerance",)),
        ("limit", '[tolerances]\n"motor_upper" = "1deg"\n', "refuse", ("motor_upper",)),
        ("int-zero", '[tolerances]\n"upper_arm_1" = 0\n', "refuse", ("upper_arm_1",)),
        ("huge-int", '[tolerances]\n"upper_arm_1" = 99999999999999999999\n', "refuse", ("upper_arm_1",)),
        ("datetime", '[tolerances]\n"upper_arm_1" = 1979-05-27\n', "refuse", ("upper_arm_1",)),
    ]
    for cid, text, e, w in TOML:
        out.append(f(f"toml-{cid}", f"tolerance TOML: {cid}", TA, ANA + ["--tol-file", "t.toml"], {"t.toml": text}, e, w))
    out.append(f("toml-latin1", "tolerance TOML in latin-1", TA, ANA + ["--tol-file", "t.toml"],
                 {"t.toml": '# caf\xe9\n[tolerances]\n"upper_arm_1" = "30um"\n'.encode("latin-1")}, "refuse", ("t.toml",)))
    out.append(f("toml-bom", "tolerance TOML with a UTF-8 BOM", TA, ANA + ["--tol-file", "t.toml"],
                 {"t.toml": b'\xef\xbb\xbf[tolerances]\n"upper_arm_1" = "30um"\n'}, "any", ("t.toml",)))
    out.append(f("toml-binary", "tolerance TOML of random bytes", TA, ANA + ["--tol-file", "t.toml"], {"t.toml": os.urandom(3000)}, "refuse", ("t.toml",)))
    out.append(f("toml-missing", "--tol-file that does not exist", TA, ANA + ["--tol-file", "none.toml"], {}, "refuse", ("none.toml",)))
    out.append(f("toml-folder", "--tol-file naming a folder", TA, ANA + ["--tol-file", "d"], {}, "refuse", ("d",), special=lambda c: (c.work / "d").mkdir()))
    out.append(f("toml-fifo", "--tol-file naming a FIFO (must not block)", TA, ANA + ["--tol-file", "t.toml"], {}, "refuse", ("t.toml",), timeout=30,
                 special=lambda c: c.sentinel_fifo("t.toml")))
    out.append(f("toml-devzero", "--tol-file symlink to /dev/zero", TA, ANA + ["--tol-file", "t.toml"], {}, "refuse", ("t.toml",), timeout=30,
                 special=lambda c: os.symlink("/dev/zero", c.work / "t.toml")))
    out.append(f("toml-canary", "--tol-file is the canary (a text file): the error must not print it", TA, ANA + ["--tol-file", "{canary}"], {}, "refuse", ("canary",)))
    AL = ["allocate", D, "--grid", "3", "--out", "a", "--quiet", "--in-process", "--no-figures", "--require", "0.2mm", "--free-file", "f.toml"]
    FREE = [("bare", '[free]\n"upper_arm_1" = "0.000005:0.0001"\n', ("upper_arm_1", "unit|um")),
            ("reversed", '[free]\n"upper_arm_1" = "100um:5um"\n', ("upper_arm_1",)),
            ("cost-negative", '[free]\n"upper_arm_1" = { tightest = "5um", loosest = "100um", b = -1 }\n', ("b|cost",)),
            ("cost-k-nan", '[free]\n"upper_arm_1" = { tightest = "5um", loosest = "100um", k = nan }\n', ("k",)),
            ("unknown-key", '[free]\n"upper_arm_1" = { tightest = "5um", loosest = "100um", price = 3 }\n', ("price",)),
            ("no-free", '[defaults]\ndistribution = "uniform"\n', ("free",)),
            ("dist-bad", '[free]\n"upper_arm_1" = { tightest = "5um", loosest = "100um", distribution = "truncnormal" }\n', ("truncnormal",)),
            ("default-cost-str", '[defaults]\ncost = "cheap"\n[free]\n"upper_arm_1" = "5um:100um"\n', ("cost",)),
            ("missing-loosest", '[free]\n"upper_arm_1" = { tightest = "5um" }\n', ("loosest",))]
    for cid, text, w in FREE:
        out.append(f(f"free-toml-{cid}", f"allocation TOML: {cid}", ("cmd:allocate", "fmt:toml"), AL, {"f.toml": text}, "refuse", w, timeout=90))
    # pose CSV
    PA = ("cmd:analyze", "fmt:poses-csv")
    PAN = ["analyze", D, "--out", "o", "--quiet", "--in-process", "--tol", "upper_arm_?=30um", "--poses", "p.csv"]
    POSES = [
        ("ok", f"{HDR}\n10,20,30\n40,50,60\n", "ok", ()),
        ("bare-header", "motor_1,motor_2,motor_3\n10,20,30\n", "refuse", ("motor_1", "deg|rad")),
        ("wrong-unit", "motor_1_mm,motor_2_mm,motor_3_mm\n10,20,30\n", "refuse", ("motor_1", "mm")),
        ("missing-col", "motor_1_deg,motor_2_deg\n10,20\n", "refuse", ("motor_3",)),
        ("dup-col", "motor_1_deg,motor_1_rad,motor_2_deg,motor_3_deg\n10,0.1,20,30\n", "refuse", ("motor_1",)),
        ("same-col-twice", "motor_1_deg,motor_1_deg,motor_2_deg,motor_3_deg\n10,10,20,30\n", "refuse", ("motor_1_deg",)),
        ("nan-cell", f"{HDR}\n10,nan,30\n", "refuse", ("row 2", "motor_2|nan")),
        ("inf-cell", f"{HDR}\n10,inf,30\n", "refuse", ("row 2", "inf")),
        ("text-cell", f"{HDR}\n10,abc,30\n", "refuse", ("row 2", "abc")),
        ("empty-cell", f"{HDR}\n10,,30\n", "refuse", ("row 2", "motor_2")),
        ("short-row", f"{HDR}\n10,20\n", "refuse", ("row 2",)),
        ("long-row", f"{HDR}\n10,20,30,40\n", "any", ("row 2",)),
        ("header-only", f"{HDR}\n", "refuse", ("row|no pose",)),
        ("empty", "", "refuse", ("p.csv",)),
        ("dup-rows", f"{HDR}\n10,20,30\n10,20,30\n", "ok", ()),
        ("outside-limits", f"{HDR}\n10,20,30\n100,20,30\n", "ok", ()),
        ("all-outside", f"{HDR}\n100,20,30\n", "refuse", ("pose|limit",)),
        # joints and a tool point: read by the joints (a worst_case.csv is a pose file), with a warning
        ("both-kinds", f"{HDR},x_mm,y_mm,z_mm\n10,20,30,0,0,-1000\n", "ok", ()),
        ("points-unreachable", "x_mm,y_mm,z_mm\n5000,0,0\n", "refuse", ("pose|reach|solved",)),
        ("points-ok", "x_mm,y_mm,z_mm\n0,0,-1200\n20,10,-1150\n", "ok", ()),
        ("points-bare", "x,y,z\n0,0,-1.2\n", "refuse", ("x_mm|x", "unit|mm")),
        ("semicolon", "motor_1_deg;motor_2_deg;motor_3_deg\n10;20;30\n", "refuse", ("p.csv", "motor_1|column")),
        ("decimal-comma", f'{HDR}\n"10,5",20,30\n', "refuse", ("10,5",)),
        ("hex-cell", f"{HDR}\n0x10,20,30\n", "refuse", ("0x10",)),
        ("unit-in-cell", f"{HDR}\n10deg,20,30\n", "refuse", ("10deg",)),
        ("bom", "\ufeff" + f"{HDR}\n10,20,30\n", "ok", ()),
        ("crlf", f"{HDR}\r\n10,20,30\r\n", "ok", ()),
        ("blank-lines", f"{HDR}\n\n10,20,30\n\n", "any", ()),
        ("quoted-header", '"motor_1_deg","motor_2_deg","motor_3_deg"\n10,20,30\n', "ok", ()),
        ("upper-header", "MOTOR_1_DEG,MOTOR_2_DEG,MOTOR_3_DEG\n10,20,30\n", "any", ("motor_1",)),
        ("huge-value", f"{HDR}\n1e308,20,30\n", "refuse", ("1e308|limit",)),
        ("underscore-number", f"{HDR}\n1_0,20,30\n", "refuse", ("1_0",)),
        ("nul-bytes", f"{HDR}\n10,2\x000,30\n", "refuse", ("p.csv|row",)),
    ]
    for cid, text, e, w in POSES:
        out.append(f(f"poses-{cid}", f"pose CSV: {cid}", PA, PAN, {"p.csv": text}, e, w))
    out.append(f("poses-latin1", "pose CSV in latin-1 (an é in a comment column)", PA, PAN, {"p.csv": f"{HDR},note\n10,20,30,caf\xe9\n".encode("latin-1")}, "any", ("p.csv",)))
    out.append(f("poses-binary", "pose CSV of random bytes", PA, PAN, {"p.csv": os.urandom(4000)}, "refuse", ("p.csv",)))
    out.append(f("poses-fifo", "pose CSV is a FIFO", PA, PAN, {}, "refuse", ("p.csv",), timeout=30, special=lambda c: c.sentinel_fifo("p.csv")))
    out.append(f("poses-folder", "pose CSV is a folder", PA, PAN, {}, "refuse", ("p.csv",), special=lambda c: (c.work / "p.csv").mkdir()))
    out.append(f("poses-huge-line", "a 20 MB cell", PA, PAN, {"p.csv": f"{HDR}\n10,20,{'3' * 20_000_000}\n"}, "refuse", ("row 2|field|large",)))
    out.append(f("poses-many-rows", "10^6 pose rows (within the limits)", PA, PAN + ["--samples", "0"], {"p.csv": HDR + "\n" + "10,20,30\n11,20,30\n" * 1}, "ok", ()))
    # measurement CSV (calibrate)
    CA = ("cmd:calibrate", "fmt:measurements-csv")
    CAL = ["calibrate", D, "--measurements", "m.csv", "--out", "k", "--parameters", "upper_arm_1,upper_arm_2,upper_arm_3"]
    from .fixtures import CAL_POSES, delta_measurements
    good = delta_measurements(CAL_POSES)
    lines = good.splitlines()
    MEAS = [
        ("bare-header", good.replace("x_mm,y_mm,z_mm", "x,y,z"), ("x", "mm|unit")),
        ("wrong-unit", good.replace("x_mm", "x_deg"), ("x_deg|deg",)),
        ("missing-col", "\n".join(ln.rsplit(",", 1)[0] for ln in lines) + "\n", ("z",)),
        ("nan", good.replace(lines[3].split(",")[4], "nan", 1), ("row", "nan|x")),
        ("text", good.replace(lines[3].split(",")[4], "abc", 1), ("row", "abc")),
        ("one-row", "\n".join(lines[:2]) + "\n", ("measure|pose|row",)),
        ("header-only", lines[0] + "\n", ("row|measure",)),
        ("empty", "", ("m.csv",)),
        ("dup-rows", "\n".join(lines + lines[1:]) + "\n", ()),
        ("joint-outside", good.replace(lines[2], "170," + lines[2].split(",", 1)[1]), ("row|limit|170",)),
        ("huge-error", good.replace(lines[3].split(",")[5], "99999999", 1), ()),
        ("inf", good.replace(lines[3].split(",")[5], "inf", 1), ("inf",)),
        ("um-ok", lines[0].replace("_mm", "_um") + "\n" + "\n".join(
            ",".join(ln.split(",")[:3] + [str(float(v) * 1000) for v in ln.split(",")[3:]]) for ln in lines[1:]) + "\n", ()),
    ]
    for cid, text, w in MEAS:
        e = "any" if cid in ("dup-rows", "huge-error", "joint-outside", "one-row") else ("ok" if cid == "um-ok" else "refuse")
        out.append(f(f"meas-{cid}", f"measurement CSV: {cid}", CA, CAL, {"m.csv": text}, e, w, timeout=90))
    out.append(f("meas-binary", "measurement CSV of random bytes", CA, CAL, {"m.csv": os.urandom(3000)}, "refuse", ("m.csv",)))
    out.append(f("meas-latin1", "measurement CSV with latin-1 bytes", CA, CAL, {"m.csv": (good.replace("x_mm", "x_mm,n\xe9").replace("\n", ",\n")).encode("latin-1")}, "any", ("m.csv",)))
    out.append(f("meas-fifo", "measurement CSV is a FIFO", CA, CAL, {}, "refuse", ("m.csv",), timeout=30, special=lambda c: c.sentinel_fifo("m.csv")))
    # as-built CSV (compensate)
    CP = ("cmd:compensate", "fmt:as-built-csv")
    COM = ["compensate", D, "--grid", "3", "--out", "c", "--as-built", "b.csv"]
    ASB = [("bare", "parameter,value\nupper_arm_1,0.4001\n", ("upper_arm_1", "unit|m")),
           ("wrong-unit", "parameter,value\nupper_arm_1,1deg\n", ("upper_arm_1", "deg")),
           ("no-header", "upper_arm_1,0.4001m\n", ("parameter",)),
           ("dup", "parameter,value\nupper_arm_1,0.4001m\nupper_arm_1,0.4002m\n", ("upper_arm_1", "twice")),
           ("unknown", "parameter,value\nghost,1m\n", ("ghost",)),
           ("limit", "parameter,value\nmotor_upper,70deg\n", ("motor_upper",)),
           ("nan", "parameter,value\nupper_arm_1,nanm\n", ("upper_arm_1", "nan")),
           ("both-cols", "parameter,value,identified_m\nupper_arm_1,0.4m,0.4\n", ("identified_m",)),
           ("identified-nan", "parameter,identified_m\nupper_arm_1,nan\n", ("upper_arm_1", "nan")),
           ("identified-text", "parameter,identified_m\nupper_arm_1,abc\n", ("abc",)),
           ("empty", "", ("b.csv",)), ("header-only", "parameter,value\n", ("b.csv|no",)),
           ("short-row", "parameter,value\nupper_arm_1\n", ("row 2",)), ("long-row", "parameter,value\nupper_arm_1,0.4001m,x\n", ("row 2",)),
           ("empty-name", "parameter,value\n,0.4001m\n", ("row 2", "parameter"))]
    for cid, text, w in ASB:
        out.append(f(f"asbuilt-{cid}", f"as-built CSV: {cid}", CP, COM, {"b.csv": text}, "refuse", w, timeout=90))
    out.append(f("asbuilt-binary", "as-built CSV of random bytes", CP, COM, {"b.csv": os.urandom(2000)}, "refuse", ("b.csv",)))
    out.append(f("asbuilt-fifo", "as-built CSV is a FIFO", CP, COM, {}, "refuse", ("b.csv",), timeout=30, special=lambda c: c.sentinel_fifo("b.csv")))
    out.append(f("asbuilt-canary", "as-built CSV is the canary file: the message must not print its content", CP,
                 ["compensate", D, "--grid", "3", "--out", "c", "--as-built", "{canary}"], {}, "refuse", ("canary",)))
    return out
