"""Output folders and files: nothing deltatol did not make is removed or rewritten; written whole or not at all."""

from __future__ import annotations

import os

from lib import Case

D = "delta_revolute"
V = ["variants", D, "--tol", "upper_arm_1=30um", "--in-process", "--out"]  # a cheap writer of a folder


def o(cid, desc, setup, out="v", expect="any", words=(), argv=None, **kw):
    return Case(f"out-{cid}", desc, ("cmd:variants", "out"), argv=argv or V + [out], setup=setup, expect=expect, words=words, timeout=60, **kw)


def cases():
    out = []
    out.append(o("new", "a new folder is written whole", None, expect="ok",
                 check=lambda c, r: [] if (c.work / "v/index.csv").exists() else [("silent wrong", "no index.csv")]))
    out.append(o("user-folder", "a user's non-empty folder is not replaced", lambda c: c.sentinel_dir("v"), expect="refuse", words=("v",)))
    out.append(o("user-folder-with-summary", "a user's folder that happens to hold a summary.json and notes",
                 lambda c: c.sentinel_dir("v", {"summary.json": "{}", "notes.txt": "mine"}), expect="refuse", words=("v",)))
    A3 = "$DT analyze delta_revolute --grid 3 --tol upper_arm_1=30um --out o --quiet --in-process"
    out.append(Case("out-analysis-user-file-added", "a previous analyze folder in which the user then saved notes.txt is rerun",
                    ("cmd:analyze", "out"), shell=f"{A3} && echo 'my notes' > o/notes.txt && {A3}", expect="any", words=("o",), timeout=120,
                    check=lambda c, r: [] if (c.work / "o/notes.txt").exists() else [("data loss", "o/notes.txt (the user's file) removed by the rerun")]))
    out.append(o("lock-user-file", "a user's own file named .v.lock beside the output", lambda c: c.sentinel(".v.lock", "my lock notes\n")))
    out.append(o("lock-symlink", ".v.lock is a symlink to a user's file", lambda c: (c.sentinel("precious.txt"), c.sentinel_link(".v.lock", "precious.txt"))))
    out.append(o("leftover-lookalike-partial", "a user's folder named .v.backup.partial", lambda c: c.sentinel_dir(".v.backup.partial")))
    out.append(o("leftover-lookalike-old", "a user's file named .v.2024.old", lambda c: c.sentinel(".v.2024.old")))
    out.append(o("leftover-lookalike-tmp", "a user's file named .v.draft.tmp", lambda c: c.sentinel(".v.draft.tmp")))
    out.append(o("symlink-to-empty-dir", "--out is a symlink to an empty user folder", lambda c: ((c.work / "real").mkdir(), c.sentinel_link("v", "real"))))
    out.append(o("symlink-to-user-dir", "--out is a symlink to a user's non-empty folder", lambda c: (c.sentinel_dir("real"), c.sentinel_link("v", "real")),
                 expect="refuse", words=("v",)))
    out.append(o("symlink-to-file", "--out is a symlink to a user's file", lambda c: (c.sentinel("f.txt"), c.sentinel_link("v", "f.txt")), expect="refuse", words=("v",)))
    out.append(o("dangling-symlink", "--out is a dangling symlink", lambda c: c.sentinel_link("v", "nowhere"), expect="any", words=("v",)))
    out.append(o("device", "--out is a character device (null)", lambda c: c.sentinel_device("v", 1, 3), expect="refuse", words=("v",)))
    out.append(o("fifo", "--out is a FIFO", lambda c: c.sentinel_fifo("v"), expect="refuse", words=("v",)))
    out.append(o("file", "--out is a user's file", lambda c: c.sentinel("v"), expect="refuse", words=("v", "file")))
    out.append(o("cwd", "--out . (the current folder)", lambda c: c.sentinel("mine.txt"), out=".", expect="refuse", words=(".|current",)))
    out.append(o("parent", "--out .. (holds the current folder)", lambda c: c.sentinel("mine.txt"), out="..", expect="refuse", words=("..|current",)))
    out.append(o("root", "--out /", None, out="/", expect="refuse", words=("/",)))
    out.append(o("robot-folder", "--out is the folder holding the user's robot", lambda c: c.sentinel("robot/arm.urdf", "<robot/>"), out="robot",
                 expect="refuse", words=("robot",)))
    out.append(o("immutable-parent", "the parent folder is immutable (read-only for root too)",
                 lambda c: ((c.work / "ro").mkdir(), os.system(f"chattr +i {c.work / 'ro'}")), out="ro/v", expect="refuse", words=("ro",)))
    out.append(Case("out-immutable-existing", "an existing (deltatol-made) output folder made immutable is rerun", ("cmd:variants", "out"),
                    shell="$DT variants delta_revolute --tol upper_arm_1=30um --in-process --out v >/dev/null 2>&1 && chattr +i v && "
                          "$DT variants delta_revolute --tol upper_arm_1=30um --in-process --out v", expect="refuse", words=("v",), timeout=60))
    out.append(o("nested-missing-parents", "--out a/b/c/v (parents made)", None, out="a/b/c/v", expect="ok"))
    out.append(o("trailing-slash", "--out v/ (trailing slash)", None, out="v/", expect="ok"))
    out.append(o("unicode-name", "--out résultats ✓", None, out="résultats ✓", expect="ok"))
    out.append(o("newline-name", "--out with a newline in the name", None, out="a\nb", expect="any"))
    out.append(o("long-name", "--out with a 300-character name", None, out="x" * 300, expect="refuse", words=("long|name",)))
    out.append(o("disk-full", "writes fail with EFBIG (file size limit: a full disk)", None, out="v", expect="refuse", words=("v", "space|large|write"),
                 rlimit_fsize=3000, outputs_whole=("v",)))
    out.append(Case("out-disk-full-analyze", "analyze when files cannot grow past 100 kB (a full disk): whole or absent", ("cmd:analyze", "out"),
                    argv=["analyze", D, "--grid", "3", "--tol", "upper_arm_1=30um", "--out", "o", "--quiet", "--in-process"],
                    rlimit_fsize=100_000, expect="refuse", words=("o", "space|large|write"), outputs_whole=("o",), timeout=90,
                    check=lambda c, r: [("silent wrong", "a partial output folder o")] if (c.work / "o").exists() and not (c.work / "o/summary.json").exists() else []))
    out.append(Case("out-html-user-file", "view --html onto an existing user file (notes.txt)", ("cmd:view", "out"),
                    argv=["view", D, "--html", "notes.txt"], setup=lambda c: c.sentinel("notes.txt"), expect="refuse", words=("notes.txt",), timeout=60))
    out.append(Case("out-html-symlink", "view --html onto a symlink to a user's file", ("cmd:view", "out"),
                    argv=["view", D, "--html", "s.html"], setup=lambda c: (c.sentinel("precious.html"), c.sentinel_link("s.html", "precious.html")),
                    expect="any", words=("s.html",), timeout=60))
    out.append(Case("out-html-device", "view --html onto a device node (a full disk: /dev/full's numbers)", ("cmd:view", "out"),
                    argv=["view", D, "--html", "full"], setup=lambda c: c.sentinel_device("full", 1, 7), expect="refuse", words=("full",), timeout=60))
    out.append(Case("out-html-null", "view --html onto a null device node", ("cmd:view", "out"),
                    argv=["view", D, "--html", "null"], setup=lambda c: c.sentinel_device("null", 1, 3), expect="any", words=("null",), timeout=60))
    out.append(Case("out-html-fifo", "view --html onto a FIFO", ("cmd:view", "out"),
                    argv=["view", D, "--html", "f.html"], setup=lambda c: c.sentinel_fifo("f.html"), expect="refuse", words=("f.html",), timeout=60))
    out.append(Case("out-stdout-full", "stdout is a full device (info > full)", ("cmd:info", "out"), shell="$DT info delta_revolute > full",
                    setup=lambda c: c.sentinel_device("full", 1, 7), expect="any", timeout=30))
    out.append(Case("out-stdout-closed-pipe", "info | head -1 (the reader goes away)", ("cmd:info", "out"),
                    shell="$DT info delta_revolute | head -1", expect="ok", timeout=30))
    out.append(Case("out-concurrent-same", "two analyze runs on the same --out at once: one refused with the pid, the folder whole",
                    ("cmd:analyze", "out", "concurrency"), argv=["analyze", D, "--grid", "3", "--tol", "upper_arm_1=30um", "--out", "o", "--quiet", "--in-process"],
                    concurrent=2, expect="any", words=("pid",), outputs_whole=("o",), timeout=120))
    out.append(Case("out-killed-then-rerun", "a variants run killed mid-write (SIGKILL) leaves nothing a rerun cannot clean",
                    ("cmd:variants", "out", "signal"), shell="($DT variants delta_revolute --tol 'upper_arm_?=30um' --mode monte-carlo --count 400 --in-process --out v >/dev/null 2>&1 & p=$!; sleep 5; kill -9 $p; wait $p); $DT variants delta_revolute --tol upper_arm_1=30um --in-process --out v",
                    expect="ok", timeout=120, check=lambda c, r: [] if (c.work / "v/index.csv").exists() else [("silent wrong", "rerun did not write v")]))
    return out
