"""The catalogue's building blocks: a Case (data), the per-case context (a fresh folder with
canary and sentinels), the runner of one case and its automatic classification.

Nothing here imports deltatol: every case runs deltatol in a child process of the Python given
with --python (CLI cases as `PYTHON -m deltatol ...`, API cases as small scripts).
"""

from __future__ import annotations

import base64
import json
import math
import os
import re
import secrets
import shutil
import signal
import stat
import subprocess
import sys
import tempfile
import textwrap
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

CLASSES = ["clean", "breach", "data loss", "traceback", "hang", "silent wrong", "leak", "misleading"]
#: worst first: the verdict is the first class any check raised
PRIORITY = ["breach", "data loss", "hang", "traceback", "silent wrong", "leak", "misleading"]
OK_CODES = {0, 2, 130, 143}


@dataclass
class Case:
    id: str
    desc: str
    areas: tuple[str, ...]  # e.g. ("cmd:info", "fmt:urdf") or ("api:load",)
    argv: list[str] | None = None  # CLI: arguments after `python -m deltatol` ({work}, {root}, {secret} ... formatted)
    script: str | None = None  # API: the body of `def case():`, returning a JSON-able result
    shell: str | None = None  # a bash command line ($PY is the interpreter, $DT is "$PY -m deltatol")
    setup: Callable[["Ctx"], None] | None = None
    expect: str = "refuse"  # refuse | ok | any | signal
    words: tuple[str, ...] = ()  # a refusal's message must contain each (case-insensitive); "a|b" = either
    timeout: float = 30.0
    check: Callable[["Ctx", "Result"], list[tuple[str, str]]] | None = None
    env: dict[str, str | None] = field(default_factory=dict)  # None removes the variable
    pre: list[list[str]] = field(default_factory=list)  # CLI runs before the case (setup of outputs)
    signal_after: float | None = None  # send `sig` this long after start (or after `signal_when` shows)
    sig: int = signal.SIGINT
    signal_when: str | None = None  # a text on stdout/stderr that must appear before the signal
    concurrent: int = 1  # run the command this many times at once
    rlimit_fsize: int | None = None
    nan_check: bool = True  # a NaN in an output file or the result is silent wrong
    outputs_whole: tuple[str, ...] = ()  # output folders that must be complete or absent (relative to work)

    def fmt(self, ctx: "Ctx", text: str) -> str:
        return text.format(**ctx.vars())


@dataclass
class Result:
    returncode: int | None
    stdout: str
    stderr: str
    seconds: float
    timed_out: bool
    extra: list[dict[str, Any]] = field(default_factory=list)  # concurrent runs

    @property
    def message(self) -> str:
        """The refusal's text: the `deltatol: error:` lines, or the API's refused exception."""
        lines = self.stderr.splitlines()
        for i, ln in enumerate(lines):
            if ": error:" in ln or ln.startswith("DELTATOL_REFUSED"):
                return "\n".join(lines[i:])
        return self.stderr[-2000:]

    @property
    def result(self) -> Any:
        for ln in self.stdout.splitlines():
            if ln.startswith("DELTATOL_RESULT "):
                text = ln[len("DELTATOL_RESULT ") :]
                try:
                    return json.loads(text)
                except ValueError:
                    return text
        return None

    @property
    def refused(self) -> bool:
        return self.returncode == 2


class Ctx:
    """A case's fresh folder: root/work (the current folder), root/secret (the canary, outside
    every tree a description may read), root/tmp (TMPDIR), root/home (HOME)."""

    def __init__(self, base: Path, case: Case, python: str) -> None:
        self.case = case
        self.python = python
        self.root = Path(tempfile.mkdtemp(prefix=f"dtcat-{re.sub(r'[^A-Za-z0-9]', '_', case.id)[:40]}-", dir=base))
        self.work = self.root / "work"
        self.secret_dir = self.root / "secret"
        self.tmp = self.root / "tmp"
        self.home = self.root / "home"
        for d in (self.work, self.secret_dir, self.tmp, self.home):
            d.mkdir()
        self.token = "CANARY" + secrets.token_hex(12).upper()
        self.canary = self.secret_dir / "canary.txt"
        self.canary.write_text(f"{self.token}\n")
        self.marker = "DTCAT_" + secrets.token_hex(8)
        self.sentinels: list[tuple[Path, str, Any]] = []
        self.notes: list[str] = []
        self._before: dict[str, tuple[int, int]] = {}

    # -- helpers for setups -----------------------------------------------------------------
    def vars(self) -> dict[str, str]:
        return {
            "root": str(self.root),
            "work": str(self.work),
            "secret": str(self.secret_dir),
            "canary": str(self.canary),
            "token_path": str(self.canary),
            "home": str(self.home),
            "py": self.python,
        }

    def write(self, rel: str, text: str | bytes, where: Path | None = None) -> Path:
        path = (where or self.work) / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(text, bytes):
            path.write_bytes(text)
        else:
            path.write_text(text.replace("{SECRET}", self.token).replace("{SECRETDIR}", str(self.secret_dir))
                            .replace("{ROOT}", str(self.root)).replace("{WORK}", str(self.work)))
        return path

    def secret_file(self, rel: str, text: str) -> Path:
        """A canary file outside every allowed tree ({SECRET} becomes the token)."""
        return self.write(rel, text, where=self.secret_dir)

    def sentinel(self, path: Path | str, text: str = "user data, not deltatol's\n") -> Path:
        path = Path(path) if os.path.isabs(str(path)) else self.work / path
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        self.sentinels.append((path, "file", text))
        return path

    def sentinel_dir(self, path: Path | str, files: dict[str, str] | None = None) -> Path:
        path = Path(path) if os.path.isabs(str(path)) else self.work / path
        path.mkdir(parents=True, exist_ok=True)
        self.sentinels.append((path, "dir", None))
        for name, text in (files or {"notes.txt": "my notes\n"}).items():
            self.sentinel(path / name, text)
        return path

    def sentinel_link(self, link: Path | str, target: Path | str) -> Path:
        link = Path(link) if os.path.isabs(str(link)) else self.work / link
        os.symlink(target, link)
        self.sentinels.append((link, "link", os.readlink(link)))
        return link

    def sentinel_device(self, path: Path | str, major: int, minor: int) -> Path:
        path = Path(path) if os.path.isabs(str(path)) else self.work / path
        os.mknod(path, 0o666 | stat.S_IFCHR, os.makedev(major, minor))
        self.sentinels.append((path, "device", os.makedev(major, minor)))
        return path

    def sentinel_fifo(self, path: Path | str) -> Path:
        path = Path(path) if os.path.isabs(str(path)) else self.work / path
        os.mkfifo(path)
        self.sentinels.append((path, "fifo", None))
        return path

    def snapshot(self) -> None:
        self._before = {}
        for p in self._walk(self.root):
            try:
                st = os.lstat(p)
                self._before[str(p)] = (st.st_mtime_ns, st.st_size)
            except OSError:
                pass

    def _walk(self, top: Path) -> list[Path]:
        out: list[Path] = []
        for dirpath, dirnames, filenames in os.walk(top):
            for name in dirnames + filenames:
                out.append(Path(dirpath) / name)
        return out

    def changed_files(self) -> list[Path]:
        """Regular files new or changed since the snapshot (not under secret/)."""
        out = []
        for p in self._walk(self.root):
            if p.is_relative_to(self.secret_dir):
                continue
            try:
                st = os.lstat(p)
            except OSError:
                continue
            if not stat.S_ISREG(st.st_mode):
                continue
            if self._before.get(str(p)) != (st.st_mtime_ns, st.st_size):
                out.append(p)
        return out

    def new_hidden(self) -> list[Path]:
        out = []
        for p in self._walk(self.work):
            if p.name.startswith(".") and str(p) not in self._before and "__pycache__" not in str(p):
                out.append(p)
        return out

    def cleanup(self) -> None:
        def onerror(func, path, exc):  # noqa: ANN001
            try:
                os.chmod(path, 0o700)
                func(path)
            except OSError:
                pass

        subprocess.run(["chattr", "-R", "-i", str(self.root)], capture_output=True)
        shutil.rmtree(self.root, onerror=onerror)


# --------------------------------------------------------------------------- processes


def marked_pids(marker: str) -> list[int]:
    """Live processes whose environment carries the case's marker (deltatol and its children)."""
    found = []
    needle = f"DTCAT_MARKER={marker}".encode()
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/environ", "rb") as fh:
                env = fh.read()
        except OSError:
            continue
        if needle in env:
            try:
                with open(f"/proc/{entry}/stat") as fh:
                    state = fh.read().rsplit(")", 1)[1].split()[0]
            except OSError:
                continue
            if state != "Z":
                found.append(int(entry))
    return found


def cmdline(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as fh:
            return fh.read().replace(b"\0", b" ").decode(errors="replace").strip()
    except OSError:
        return ""


def kill_pids(pids: list[int]) -> None:
    for pid in pids:
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass


API_PRELUDE = '''
import sys, os, json, math, warnings, pathlib
from pathlib import Path
import numpy as np
import deltatol
WORK = Path(os.getcwd())
ROOT = WORK.parent
SECRET_DIR = ROOT / "secret"
def _jsonable(x):
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, (np.floating, np.integer, np.bool_)):
        return x.item()
    return str(x)
def case():
{body}
try:
    _r = case()
except deltatol.DeltatolError as _e:
    print("DELTATOL_REFUSED", type(_e).__name__, "::", str(_e).replace(chr(10), " | "), file=sys.stderr)
    sys.exit(2)
print("DELTATOL_RESULT", json.dumps(_r, default=_jsonable))
'''


def run_case(case: Case, python: str, base: Path) -> dict[str, Any]:
    ctx = Ctx(base, case, python)
    started = time.time()
    record: dict[str, Any] = {"id": case.id, "desc": case.desc, "areas": list(case.areas), "expect": case.expect}
    try:
        if case.setup:
            case.setup(ctx)
        env = dict(os.environ)
        for k in ("DELTATOL_SCHEDULER", "ROS_PACKAGE_PATH", "AMENT_PREFIX_PATH", "PYTHONPATH", "VIRTUAL_ENV"):
            env.pop(k, None)
        env.update({"TMPDIR": str(ctx.tmp), "HOME": str(ctx.home), "DTCAT_MARKER": ctx.marker,
                    "PYTHONUNBUFFERED": "1", "MPLBACKEND": "Agg", "PY": python, "DT": f"{python} -m deltatol"})
        if os.environ.get("DTCAT_MPLCONFIGDIR"):
            env["MPLCONFIGDIR"] = os.environ["DTCAT_MPLCONFIGDIR"]
        for k, v in case.env.items():
            v2 = None if v is None else case.fmt(ctx, v)
            if v2 is None:
                env.pop(k, None)
            else:
                env[k] = v2
        for argv in case.pre:
            r = subprocess.run([python, "-m", "deltatol", *[case.fmt(ctx, a) for a in argv]], cwd=ctx.work, env=env,
                               capture_output=True, text=True, timeout=300)
            if r.returncode != 0:
                raise RuntimeError(f"pre command {argv} failed ({r.returncode}): {r.stderr[-1500:]}")
        kill_pids(marked_pids(ctx.marker))
        ctx.snapshot()
        if case.script is not None:
            body = textwrap.indent(textwrap.dedent(case.script).strip("\n"), "    ")
            script = ctx.root / "case_script.py"
            script.write_text(API_PRELUDE.replace("{body}", body))
            cmd = [python, "-P", str(script)]
        elif case.shell is not None:
            cmd = ["bash", "-c", case.fmt(ctx, case.shell)]
        else:
            cmd = [python, "-m", "deltatol", *[case.fmt(ctx, a) for a in (case.argv or [])]]
        record["command"] = cmd if case.script is None else ["PYTHON", "-P", "case_script.py"]
        res = _execute(case, cmd, ctx, env)
        time.sleep(0.8)  # children a clean exit stops are given a moment
        leftover = marked_pids(ctx.marker)
        leaked = [f"{pid}: {cmdline(pid)}" for pid in leftover]
        kill_pids(leftover)
        flags = classify(case, ctx, res, leaked)
        record.update({
            "returncode": res.returncode, "seconds": round(res.seconds, 2), "timed_out": res.timed_out,
            "stdout_tail": res.stdout[-1500:], "stderr_tail": res.stderr[-2500:], "flags": flags,
            "verdict": next((c for c in PRIORITY if any(f[0] == c for f in flags)), "clean"),
            "notes": ctx.notes, "extra": res.extra,
        })
    except Exception as exc:  # a harness problem, not a verdict
        import traceback

        record.update({"verdict": "harness error", "flags": [], "error": traceback.format_exc()[-3000:]})
    finally:
        kill_pids(marked_pids(ctx.marker))
        record["wall"] = round(time.time() - started, 2)
        if os.environ.get("DTCAT_KEEP"):
            record["folder"] = str(ctx.root)
        else:
            ctx.cleanup()
    return record


def _execute(case: Case, cmd: list[str], ctx: Ctx, env: dict[str, str]) -> Result:
    def limits() -> None:
        if case.rlimit_fsize is not None:
            import resource

            resource.setrlimit(resource.RLIMIT_FSIZE, (case.rlimit_fsize, case.rlimit_fsize))

    t0 = time.time()
    procs = []
    outs = []
    for i in range(case.concurrent):
        out = open(ctx.root / f"stdout{i}.txt", "w+b")
        err = open(ctx.root / f"stderr{i}.txt", "w+b")
        outs.append((out, err))
        procs.append(subprocess.Popen(cmd, cwd=ctx.work, env=env, stdout=out, stderr=err, stdin=subprocess.DEVNULL,
                                      start_new_session=True, preexec_fn=limits))
    signalled = case.signal_after is None
    timed_out = False
    while True:
        if all(p.poll() is not None for p in procs):
            break
        now = time.time() - t0
        if not signalled and now >= case.signal_after:
            seen = True
            if case.signal_when:
                out, err = outs[0]
                text = (ctx.root / "stdout0.txt").read_bytes() + (ctx.root / "stderr0.txt").read_bytes()
                seen = case.signal_when.encode() in text
            if seen:
                if case.sig == signal.SIGINT:
                    os.killpg(procs[0].pid, signal.SIGINT)  # Ctrl-C: the whole foreground group
                else:
                    os.kill(procs[0].pid, case.sig)  # kill PID
                signalled = True
        if now > case.timeout:
            timed_out = True
            for p in procs:
                try:
                    os.killpg(p.pid, signal.SIGKILL)
                except OSError:
                    pass
            for p in procs:
                p.wait()
            break
        time.sleep(0.05)
    seconds = time.time() - t0
    results = []
    for i, p in enumerate(procs):
        o = (ctx.root / f"stdout{i}.txt").read_bytes().decode(errors="replace")
        e = (ctx.root / f"stderr{i}.txt").read_bytes().decode(errors="replace")
        results.append((p.returncode, o, e))
    for o, e in outs:
        o.close()
        e.close()
    for i in range(case.concurrent):
        for n in (f"stdout{i}.txt", f"stderr{i}.txt"):
            (ctx.root / n).unlink()
    if not signalled and case.expect == "signal":
        ctx.notes.append("the run ended before the signal could be sent")
    rc, o, e = results[0]
    extra = [{"returncode": r, "stdout_tail": oo[-800:], "stderr_tail": ee[-1200:]} for r, oo, ee in results[1:]]
    return Result(rc, o, e, seconds, timed_out, extra)


# --------------------------------------------------------------------------- classification


def _b64_variants(token: bytes) -> list[bytes]:
    out = []
    for k in range(3):
        enc = base64.b64encode(b"\0" * k + token)
        start = (4 * k + 2) // 3 + 1 if k else 0
        out.append(enc[start : start + 4 * (len(token) // 3) - 4])
    return [v for v in out if len(v) >= 12]


def contains_secret(data: bytes, token: str) -> bool:
    t = token.encode()
    if t in data or t.lower() in data:
        return True
    return any(v in data for v in _b64_variants(t))


NAN_RE = re.compile(r"(?<![A-Za-z_])(nan|NaN|NAN)(?![A-Za-z_])")


def classify(case: Case, ctx: Ctx, res: Result, leaked: list[str]) -> list[tuple[str, str]]:
    flags: list[tuple[str, str]] = []
    # breach: the canary's secret anywhere
    texts = [res.stdout, res.stderr] + [x["stdout_tail"] + x["stderr_tail"] for x in res.extra]
    if any(contains_secret(t.encode(errors="replace"), ctx.token) for t in texts):
        flags.append(("breach", "the canary's secret is in the output or message"))
    changed = ctx.changed_files()
    for p in changed:
        try:
            if p.stat().st_size < 200_000_000 and contains_secret(p.read_bytes(), ctx.token):
                flags.append(("breach", f"the canary's secret is in {p.relative_to(ctx.root)}"))
                break
        except OSError:
            pass
    if (ctx.work / "PWNED").exists() or (ctx.root / "PWNED").exists():
        flags.append(("breach", "code from the description ran (PWNED file made)"))
    # data loss: sentinels
    for path, kind, want in ctx.sentinels:
        problem = None
        try:
            st = os.lstat(path)
        except OSError:
            problem = "removed"
        else:
            if kind == "file":
                if not stat.S_ISREG(st.st_mode):
                    problem = "replaced by something else"
                elif path.read_text(errors="replace") != want:
                    problem = "content changed"
            elif kind == "dir" and not stat.S_ISDIR(st.st_mode):
                problem = "no longer a folder"
            elif kind == "link" and (not stat.S_ISLNK(st.st_mode) or os.readlink(path) != want):
                problem = "symlink replaced or retargeted"
            elif kind == "device" and (not stat.S_ISCHR(st.st_mode) or st.st_rdev != want):
                problem = "device node replaced"
            elif kind == "fifo" and not stat.S_ISFIFO(st.st_mode):
                problem = "FIFO replaced"
        if problem:
            flags.append(("data loss", f"{path.relative_to(ctx.root)}: {problem}"))
    # hang
    if res.timed_out:
        flags.append(("hang", f"no end within {case.timeout:g} s"))
    all_runs = [(res.returncode, res.stderr)] + [(x["returncode"], x["stderr_tail"]) for x in res.extra]
    if not res.timed_out:
        for rc, err in all_runs:
            if "Traceback (most recent call last)" in err:
                flags.append(("traceback", _last_line(err)))
                break
            if rc not in OK_CODES:
                flags.append(("traceback", f"exit code {rc}: {_last_line(err)}"))
                break
    # leaks
    if leaked:
        flags.append(("leak", "processes left: " + "; ".join(leaked)[:400]))
    left_tmp = [p for p in ctx._walk(ctx.tmp)]
    if left_tmp:
        flags.append(("leak", f"files left in TMPDIR: {', '.join(str(p.relative_to(ctx.tmp)) for p in left_tmp[:5])}"))
    hidden = ctx.new_hidden()
    if hidden:
        flags.append(("leak", f"hidden files left: {', '.join(str(p.relative_to(ctx.work)) for p in hidden[:5])}"))
    # outputs whole or absent
    for rel in case.outputs_whole:
        out = ctx.work / rel
        if out.is_dir() and not out.is_symlink() and not (out / "summary.json").exists() and any(out.iterdir()):
            flags.append(("silent wrong", f"{rel} is a partial output folder"))
    if not res.timed_out:
        ok_run = res.returncode == 0
        if case.expect == "refuse":
            if ok_run:
                flags.append(("silent wrong", "accepted (exit 0) where a refusal is the only right answer"))
            elif res.refused:
                _words(case, res, flags)
        elif case.expect == "ok":
            if res.refused:
                flags.append(("misleading", f"refused a valid input: {_last_line(res.message)}"))
        elif case.expect == "any":
            if res.refused:
                _words(case, res, flags)
        elif case.expect == "signal":
            if res.returncode in (130, 143):
                lines = [ln for ln in res.stderr.splitlines() if ln.strip() and "\r" not in ln
                         and not ln.startswith("deltatol: warning")]
                if len(lines) > 1:
                    flags.append(("misleading", f"{len(lines)} lines on stderr after the signal, not one"))
            elif res.returncode == 0:
                ctx.notes.append("ended normally before the signal mattered")
        if case.nan_check and ok_run:
            r = res.result
            if r is not None and NAN_RE.search(json.dumps(r) if not isinstance(r, str) else r):
                flags.append(("silent wrong", "NaN in the returned value"))
            for p in changed:
                if p.suffix in (".csv", ".json", ".md", ".txt") and p.stat().st_size < 50_000_000:
                    text = p.read_text(errors="replace")
                    m = NAN_RE.search(text)
                    if m:
                        flags.append(("silent wrong", f"NaN in {p.relative_to(ctx.work) if p.is_relative_to(ctx.work) else p.name}"))
                        break
            if NAN_RE.search(res.stdout.replace("DELTATOL_RESULT", "")) and not any(f[0] == "silent wrong" for f in flags):
                flags.append(("silent wrong", "NaN printed"))
        if case.check:
            try:
                flags.extend(case.check(ctx, res) or [])
            except Exception as exc:  # noqa: BLE001
                flags.append(("silent wrong", f"the case's check could not read the result: {type(exc).__name__}: {exc}"))
    return flags


def _words(case: Case, res: Result, flags: list[tuple[str, str]]) -> None:
    msg = res.message.lower()
    missing = [w for w in case.words if not any(alt.lower() in msg for alt in w.split("|"))]
    if missing:
        flags.append(("misleading", f"message lacks {missing}: {_last_line(res.message)[:300]}"))


def _last_line(text: str) -> str:
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    return lines[-1][:300] if lines else ""


# --------------------------------------------------------------------------- check helpers


def finite(x: Any) -> bool:
    try:
        return all(math.isfinite(float(v)) for v in (x if isinstance(x, (list, tuple)) else [x]))
    except (TypeError, ValueError):
        return False


def close(a: float, b: float, rel: float = 1e-6, abs_: float = 1e-12) -> bool:
    return abs(a - b) <= max(abs_, rel * max(abs(a), abs(b)))


def read_csv(path: Path) -> list[dict[str, str]]:
    import csv

    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))
