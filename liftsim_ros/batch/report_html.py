"""One static page for a demo or a set of runs: ``report/index.html``.

The page holds, in this order: the sway statement, each run's one-line verdict, the
comparison table (the same strings the console prints,
:func:`liftsim_ros.batch.findings.comparison_rows`), each run's findings text, and
every plot of every run (:func:`liftsim_ros.batch.report.make_report`, PNGs next to
the page, linked relatively so the folder can be moved or opened without a server).
"""

from __future__ import annotations

import html
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from liftsim_ros.batch.findings import Findings

CAPTIONS = {
    "displacement.png": "Rope displacement relative to the walls at the worst point of each section, "
    "with the clearances (dashed): beyond them the rope touches.",
    "envelopes.png": "Largest displacement at each height along each rope, with the clearances.",
    "orbits.png": "Whirling: in-plane against out-of-plane motion at the worst point.",
    "frequencies.png": "Natural frequencies of the ropes against the sway frequency: crossings are resonances.",
    "monitors.png": "Monitor levels per rope (green OK, yellow WARN, red ERROR) and node health.",
    "ride_quality.png": "Ride quality: the virtual car accelerometer.",
}

STYLE = """
body { font-family: sans-serif; max-width: 1250px; margin: 1em auto; padding: 0 1em; color: #222; }
h1 { font-size: 1.5em; } h2 { font-size: 1.2em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }
.verdict { font-size: 1.1em; padding: .5em .8em; background: #fff4e5; border-left: 4px solid #e67e22; }
.clear { background: #eafaf1; border-left-color: #27ae60; }
table { border-collapse: collapse; margin: .8em 0; } td, th { border: 1px solid #bbb; padding: .3em .7em; }
td.num { text-align: right; font-variant-numeric: tabular-nums; } th { background: #f0f0f0; }
pre { background: #f7f7f7; padding: .7em; white-space: pre-wrap; font-size: .85em; }
figure { margin: 1em 0; } figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: .9em; color: #555; }
"""


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def render_index(
    title: str,
    sway_lines: Sequence[str],
    runs: Sequence[tuple[str, Findings, Sequence[str]]],
    table: Sequence[Sequence[str]],
) -> str:
    """The page as a string. ``runs``: (label, findings, plot paths relative to the page)."""
    e = html.escape
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8">',
        f"<title>{e(title)}</title><style>{STYLE}</style></head><body>",
        f"<h1>{e(title)}</h1>",
        "<h2>The building's sway</h2>",
        "<pre id=\"sway\">" + e("\n".join(sway_lines)) + "</pre>",
        "<h2>Verdict</h2>",
    ]
    for label, f, _ in runs:
        css = "verdict" + ("" if f.ropes_hit() else " clear")
        parts.append(f'<p class="{css}" id="verdict-{_slug(label)}"><b>{e(label)}:</b> {e(f.verdict())}</p>')
    if len(runs) > 1 and table:
        parts.append("<h2>Before and after: what the controller changed on the same sway</h2>")
        parts.append('<table id="comparison">')
        parts.append("<tr>" + "".join(f"<th>{e(c)}</th>" for c in table[0]) + "</tr>")
        for row in table[1:]:
            cells = [f"<td>{e(row[0])}</td>"] + [f'<td class="num">{e(c)}</td>' for c in row[1:]]
            parts.append("<tr>" + "".join(cells) + "</tr>")
        parts.append("</table>")
    for label, f, plots in runs:
        slug = _slug(label)
        parts.append(f'<h2 id="run-{slug}">Run: {e(label)}</h2>')
        parts.append(f'<pre class="findings" id="findings-{slug}">{e(f.text())}</pre>')
        for rel in plots:
            name = Path(rel).name
            cap = CAPTIONS.get(name, name)
            parts.append(
                f'<figure><img src="{e(rel)}" alt="{e(label)}: {e(name)}">'
                f"<figcaption>{e(label)}: {e(cap)}</figcaption></figure>"
            )
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"


def _plot_run(bag: str, out_dir: str, clearances: Any, findings: Findings) -> list[str]:
    """One run's plots (:func:`~liftsim_ros.batch.report.make_report`): the files written."""
    from liftsim_ros.batch.report import make_report

    return [str(p) for p in make_report(bag, out_dir, clearances, findings=findings).files]


def write_index(
    out: str | Path,
    runs: Sequence[tuple[str, Path, Findings]],
    table: Sequence[Sequence[str]],
    sway_lines: Sequence[str],
    clearances: Any = None,
    title: str = "liftsim demo: the ropes under building sway, without and with the controller",
) -> Path:
    """Plots of every run into ``<out>/report/<run>/`` and ``<out>/report/index.html``; returns the page.
    Two or more runs are plotted side by side, one spawned process each (on a machine with 2+ cores)."""
    import os

    report = Path(out) / "report"
    report.mkdir(parents=True, exist_ok=True)
    jobs = [(str(bag), str(report / Path(bag).name), clearances, f) for _, bag, f in runs]
    if len(jobs) > 1 and (os.cpu_count() or 1) >= 2:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        ctx = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(max_workers=min(len(jobs), os.cpu_count() or 1), mp_context=ctx) as pool:
            files = list(pool.map(_plot_run, *zip(*jobs, strict=True)))
    else:
        files = [_plot_run(*job) for job in jobs]
    pages: list[tuple[str, Findings, list[str]]] = []
    for (label, _, f), run_files in zip(runs, files, strict=True):
        pages.append((label, f, [str(Path(p).relative_to(report)) for p in run_files]))
    index = report / "index.html"
    index.write_text(render_index(title, sway_lines, pages, table), encoding="utf-8")
    return index


__all__ = ["render_index", "write_index"]
