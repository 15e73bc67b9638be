"""The pages of ``deltatol reproduce``'s report (its sections as ``index.html`` and ``report.md``)
and ``compensate``'s ``report.html`` with its figure."""

from __future__ import annotations

import html
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from deltatol._format import seconds
from deltatol.io.output import GENERATOR_META, save_figure, write_text

if TYPE_CHECKING:
    from deltatol.analysis.compensation import Compensation
    from deltatol.kinematics.robot import Robot


@dataclass(frozen=True)
class Section:
    """One part of the report: a title, a paragraph, tables, and figures shown beside them."""

    title: str
    text: str
    header: Sequence[str]
    rows: Sequence[Sequence[object]]
    figures: Sequence[tuple[str, str]] = ()  # (path relative to the report, caption)
    wide: bool = False  # the figures below the table, full width (wide figures)


STYLE = (
    "body{font-family:sans-serif;max-width:1400px;margin:auto;padding:1em;color:#222}"
    "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #ccc;padding:3px 8px;font-size:13px}"
    "th{background:#f3f4f6}td{font-variant-numeric:tabular-nums}"
    "div.pair{display:flex;flex-wrap:wrap;gap:1em;align-items:flex-start}div.pair>div{flex:1 1 480px;min-width:0}"
    "div.pair>div:last-child figure{max-width:720px}"
    "figure{margin:0 0 1em 0}figure img{max-width:100%}figcaption{font-size:13px;color:#555}p{max-width:70em}"
    ".no{color:#b91c1c}"
)


def _cell(value: object) -> str:
    text = html.escape(str(value))
    return (
        f"<td class='no'>{text}</td>"
        if str(value) in ("no", "False") or str(value).endswith(" fails")
        else (f"<td>{text}</td>")
    )


def _html_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    head = "".join(f"<th>{html.escape(str(c))}</th>" for c in header)
    body = "".join("<tr>" + "".join(_cell(v) for v in r) + "</tr>" for r in rows)
    return f"<table><tr>{head}</tr>{body}</table>"


def _md_table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    m = "| " + " | ".join(header) + " |\n|" + "---|" * len(header) + "\n"
    return m + "".join("| " + " | ".join(str(v) for v in r) + " |\n" for r in rows)


def html_page(
    sections: Sequence[Section], settings: dict[str, str], timings: dict[str, float], scenes_ok: bool, out: Path
) -> str:
    """``index.html``: each section's table beside its figures (those present in ``out``), the scenes, the settings."""
    body = [
        "<h1>deltatol: the three papers reproduced</h1>",
        f"<p>Mode: {html.escape(settings['mode'])}. Each section: what was computed, the table against the "
        "paper, and the figures beside it; the study folders beside this page hold every CSV and PNG.</p>",
    ]
    for s in sections:
        figures = "".join(
            f"<figure><img src='{html.escape(p)}' alt='{html.escape(c)}'><figcaption>{html.escape(c)}</figcaption>"
            "</figure>"
            for p, c in s.figures
            if (out / p).exists()
        )
        table = _html_table(s.header, s.rows)
        body.append(f"<h2>{html.escape(s.title)}</h2><p>{html.escape(s.text)}</p>")
        if s.wide or not figures:
            body.append(table + figures)
        else:
            body.append(f"<div class='pair'><div>{table}</div><div>{figures}</div></div>")
    if scenes_ok:
        body.append(
            "<h2>meshcat scenes</h2><p><a href='scene_delta_workspace.html'>Delta workspace under tolerance</a> "
            "(error colours, desired vs deviated, animation) - <a href='scene_abb_irb2600.html'>ABB IRB 2600</a></p>"
            "<iframe src='scene_delta_workspace.html' style='width:100%;height:600px;border:0'></iframe>"
        )
    body.append("<h2>Settings and timings</h2>")
    body.append(_html_table(["setting", "value"], [[k, v] for k, v in settings.items()]))
    body.append(_html_table(["step", "time"], [[k, seconds(v)] for k, v in timings.items()]))
    return (
        f"<!doctype html><html><head><meta charset='utf-8'>{GENERATOR_META}"
        "<title>deltatol: the three papers reproduced</title>"
        f"<style>{STYLE}</style></head><body>" + "".join(body) + "</body></html>\n"
    )


def markdown_page(sections: Sequence[Section], settings: dict[str, str], timings: dict[str, float], out: Path) -> str:
    """``report.md``: the sections, their tables and figures (those present in ``out``), settings and timings."""
    md = f"# deltatol: the three papers reproduced\n\nMode: {settings['mode']}.\n\n"
    for s in sections:
        md += f"## {s.title}\n\n{s.text}\n\n{_md_table(s.header, s.rows)}\n"
        md += "".join(f"![{c}]({p})\n\n" for p, c in s.figures if (out / p).exists())
    md += "## Settings\n\n" + "".join(f"- {k}: {v}\n" for k, v in settings.items())
    md += "\n## Timings\n\n" + "".join(f"- {k}: {seconds(v)}\n" for k, v in timings.items())
    return md


def write_compensation_report(
    folder: Path, result: Compensation, robot: Robot, as_built: Mapping[str, float]
) -> list[Path]:
    """``compensation.png`` and ``report.html`` (the figure inlined) of a compensation in ``folder``;
    ``as_built``: parameter -> as-built value [m or rad]."""
    from deltatol.view import compensation_report

    png = save_figure(compensation_report.compensation_figure(result, robot), folder / "compensation.png")
    page = compensation_report.report_html(result, robot, as_built, png.read_bytes())
    return [png, write_text(folder / "report.html", page)]
