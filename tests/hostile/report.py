#!/usr/bin/env python3
"""REPORT.md from a result JSON of run.py:  python report.py RESULT.json > REPORT.md (the header is in report_head.md)."""

import collections
import json
import sys
from pathlib import Path

RULES = {
    "breach": "R1 untrusted description: reads nothing outside its own folder tree and its real ROS packages (folders with a package.xml), runs no code",
    "data loss": "R2 output: nothing deltatol did not make is ever removed or rewritten",
    "partial": "R2b output is written whole or not at all",
    "hang": "R3a never a hang (an instant refusal of a special file or a blocking read)",
    "traceback": "R3b bad input gets one `deltatol: error:` line (exit 2) / a DeltatolError, never a traceback",
    "signal": "R3c Ctrl-C / SIGTERM end with one line and exit 130 / 143, leaving nothing behind",
    "units": "R4 units: a bare non-zero length or angle typed by a person is an error",
    "nan": "R5 never a silent NaN or wrong number; failed poses reported per pose",
    "refuse": "R3d bad input is refused (not accepted and used)",
    "leak": "R6 no processes or temporary files left behind",
    "misleading": "R3e the refusal names the bad value / cause and the valid choices",
}


def rule_of(rec):
    v = rec["verdict"]
    flags = [f for f in rec["flags"] if f[0] == v]
    text = " ".join(f[1] for f in flags).lower()
    if v == "silent wrong":
        if "partial" in text:
            return "partial"
        if "nan" in text and "accepted" not in text:
            return "nan"
        d = rec["desc"].lower() + " " + rec["id"]
        if "bare" in d or "unit" in d or "0.00003" in d or "0.000005" in d:
            return "units"
        if "accepted" in text:
            return "refuse"
        return "nan"
    if "signal" in rec["areas"] and v in ("traceback", "misleading"):
        return "signal"
    return v


def main():
    data = json.loads(Path(sys.argv[1]).read_text())
    recs = data["cases"]
    out = []
    head = Path(__file__).with_name("report_head.md")
    if head.exists():
        out.append(head.read_text())
    s = data["summary"]
    out.append(f"## Baseline run\n\n`{s['python']}` ({s['deltatol']}): {s['cases']} cases in {s['seconds'] / 60:.1f} min.\n")
    out.append("| class | cases |\n|---|---|")
    for k, n in s["counts"].items():
        out.append(f"| {k} | {n} |")
    areas = collections.Counter(a for r in recs for a in r["areas"])
    out.append("\n## Cases per command / file format / API area\n")
    for prefix, title in (("cmd:", "Commands"), ("fmt:", "File formats"), ("api:", "API entry points"), ("opt:", "Options"), ("", "Other tags")):
        items = sorted((a, n) for a, n in areas.items() if (a.startswith(prefix) if prefix else ":" not in a))
        out.append(f"- **{title}**: " + ", ".join(f"`{a.removeprefix(prefix)}` {n}" for a, n in items))
    groups = collections.defaultdict(list)
    for r in recs:
        if r["verdict"] != "clean":
            groups[rule_of(r)].append(r)
    out.append("\n## Every non-clean case, by the rule that should have stopped it\n")
    for key, title in RULES.items():
        if key not in groups:
            continue
        out.append(f"\n### {title} ({len(groups[key])})\n")
        for r in groups[key]:
            flags = [f[1] for f in r["flags"] if f[0] == r["verdict"]]
            what = flags[0] if flags else ""
            out.append(f"- `{r['id']}` [{r['verdict']}] {r['desc']}: {what[:260]}")
    for key in groups:
        if key not in RULES:
            out.append(f"\n### {key}\n")
            for r in groups[key]:
                out.append(f"- `{r['id']}` {r['desc']}: {r.get('error', '')[-200:]}")
    print("\n".join(out))


if __name__ == "__main__":
    main()
