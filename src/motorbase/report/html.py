"""A self-contained HTML report of scenario runs: targets first, then text, figures, metrics.

``write_report(results, out_dir)`` writes ``out_dir/report.html``. The page opens with one
summary row per scenario (targets met, wall time); each scenario's section then shows, in
order: its targets (metric, measured value, bound, source, passed), a paragraph saying what
it reproduces and how to read its figures (the scenario module's ``ABOUT``), a note with the
sizes when the run was ``--small``, the figures with captions (``CAPTIONS``), and every
metric rounded to three significant digits with its unit in a column of its own. Per-item
metrics (an error per shape, one row per held-out clip) are collapsible, sortable tables.

Figures are embedded as base64 PNG (``embed=True``, default: the file stands alone and can be
mailed) or linked by paths relative to ``out_dir``. Only the standard library is used; every
string is HTML-escaped.
"""

from __future__ import annotations

import base64
import datetime as _dt
import html
import os
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from ..scenarios._base import ScenarioResult, to_jsonable
from ._format import SORT_SCRIPT, format_value, metrics_html, split_unit

__all__ = ["failure_sections", "page_top", "render_report", "run_sizes", "scenario_texts",
           "section_intro", "targets_html", "write_report", "write_text_atomic"]

_CSS = """
body { font-family: system-ui, -apple-system, 'Segoe UI', sans-serif; margin: 2em auto;
       max-width: 1200px; color: #222; line-height: 1.4; padding: 0 1em; }
h1 { border-bottom: 2px solid #0072B2; padding-bottom: .2em; }
h2 { margin-top: 2em; color: #0072B2; }
h3 { margin-bottom: .3em; }
table { border-collapse: collapse; margin: .6em 0; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: .25em .7em; text-align: left; vertical-align: top; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
thead th { background: #f0f4f8; cursor: pointer; }
tbody th { font-weight: normal; font-family: ui-monospace, monospace; font-size: .95em; }
tr.passed td.verdict { color: #1b7f3b; font-weight: bold; }
tr.failed td.verdict, .failed { color: #b00020; font-weight: bold; }
figure { margin: 1em 0; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: .9em; color: #444; }
details { margin: .4em 0; }
summary { cursor: pointer; font-family: ui-monospace, monospace; }
.meta { color: #666; font-size: .9em; }
.small-run { background: #fff6d5; border-left: 4px solid #e0a800; padding: .4em .8em; }
.about { max-width: 60em; }
nav a { margin-right: 1em; }
"""


def scenario_texts(name: str) -> tuple[str, dict[str, str], list[str]]:
    """The scenario module's ``ABOUT`` paragraph, ``CAPTIONS`` and ``SIZES`` (empty if absent).

    Unregistered names (results built by hand) give empty texts.
    """
    from ..errors import MotorbaseError
    from ..scenarios._base import get_scenario

    try:
        module = get_scenario(name)
    except (MotorbaseError, ImportError):
        return "", {}, []
    return (str(getattr(module, "ABOUT", "")), dict(getattr(module, "CAPTIONS", {})),
            list(getattr(module, "SIZES", [])))


def run_sizes(result: ScenarioResult, keys: list[str] | None = None) -> dict[str, Any]:
    """The sizes a run used: the metrics named in ``keys``, else the counts ``n_*`` / ``*_n_*``."""
    metrics = result.metrics
    if keys:
        return {k: metrics[k] for k in keys if k in metrics}
    return {k: v for k, v in metrics.items()
            if isinstance(v, int) and not isinstance(v, bool)
            and (k.startswith("n_") or "_n_" in k or k in ("clips", "recordings"))}


def targets_html(result: ScenarioResult) -> str:
    """The scenario's targets as a table (one row each) with a one-line verdict above it."""
    if not result.targets:
        return "<p class=\"meta\">This scenario declares no targets.</p>"
    met = sum(o.passed for o in result.targets)
    verdict = ("all targets met" if met == len(result.targets)
               else f"{len(result.targets) - met} target(s) missed")
    rows = []
    for o in result.targets:
        _, unit = split_unit(o.target.metric)
        unit_text = f" {unit}" if unit else ""
        value = "missing" if o.value is None else format_value(o.value)
        cls = "passed" if o.passed else "failed"
        rows.append(
            f'<tr class="target {cls}" data-metric="{html.escape(o.target.metric)}">'
            f"<th>{html.escape(o.target.metric)}</th>"
            f"<td>{html.escape(o.target.description)}</td>"
            f'<td class="num">{html.escape(value + unit_text)}</td>'
            f'<td class="num">{html.escape(o.target.comparison)} '
            f"{html.escape(format_value(o.target.threshold) + unit_text)}</td>"
            f"<td>{html.escape(o.target.source)}</td>"
            f'<td class="verdict">{"passed" if o.passed else "FAILED"}</td></tr>')
    cls = "" if met == len(result.targets) else ' class="failed"'
    return (f"<h3>Targets</h3><p{cls}>{met} of {len(result.targets)} met: {verdict}.</p>"
            '<table class="targets"><thead><tr><th>metric</th><th>what</th><th>measured</th>'
            "<th>target</th><th>source</th><th>result</th></tr></thead>"
            f"<tbody>{''.join(rows)}</tbody></table>")


def _small_note(result: ScenarioResult, size_keys: list[str]) -> str:
    if not result.small:
        return ""
    sizes = run_sizes(result, size_keys)
    said = ", ".join(f"{k} = {format_value(v)}" for k, v in sizes.items())
    return ("<p class=\"small-run\"><b>Small run</b> (<code>--small</code>): the scenario ran its "
            "SMALL_CONFIG, a reduced problem that finishes in seconds"
            f"{': ' + html.escape(said) if said else ''}. Targets that hold only at full size "
            "are left out; run <code>motorbase demo</code> without <code>--small</code> for the "
            "full experiment.</p>")


def _image_src(path: Path, out_dir: Path, embed: bool) -> str | None:
    if not path.is_file():
        return None
    if embed:
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        return f"data:image/png;base64,{data}"
    return Path(os.path.relpath(path.resolve(), out_dir.resolve())).as_posix()


def _caption(fig_name: str, captions: Mapping[str, str]) -> str:
    return captions.get(fig_name) or fig_name.replace("_", " ").capitalize() + "."


def _figures_html(result: ScenarioResult, out_dir: Path, embed: bool,
                  captions: Mapping[str, str]) -> list[str]:
    figures = []
    for number, (fig_name, path) in enumerate(result.figures.items(), start=1):
        src = _image_src(Path(path), out_dir, embed)
        caption = html.escape(_caption(fig_name, captions))
        if src is None:
            figures.append(f"<p class=\"failed\">figure {html.escape(fig_name)}: file "
                           f"{html.escape(str(path))} is missing</p>")
            continue
        figures.append(f'<figure data-figure="{html.escape(fig_name)}"><img src="'
                       f'{html.escape(src)}" alt="{caption}"><figcaption><b>Figure {number}.</b> '
                       f"{caption}</figcaption></figure>")
    return figures


def section_intro(result: ScenarioResult, title: str | None) -> list[str]:
    """A section's opening, shared by both reports: heading, title, wall time, targets,
    the scenario's paragraph and the small-run note (the ``<section>`` is left open)."""
    name = result.name or "scenario"
    about, _, size_keys = scenario_texts(name)
    parts = [f"<section id=\"{html.escape(name)}\"><h2>{html.escape(name)}</h2>"]
    if title:
        parts.append(f"<p><b>{html.escape(title)}</b></p>")
    if result.wall_time_s is not None:
        parts.append(f"<p class=\"meta\">ran in {result.wall_time_s:.1f} s</p>")
    parts.append(targets_html(result))
    if about:
        parts.append(f"<p class=\"about\">{html.escape(about)}</p>")
    parts.append(_small_note(result, size_keys))
    return parts


def page_top(results: list[ScenarioResult], failures: Mapping[str, str], heading: str,
             note: str) -> list[str]:
    """Heading, a meta line ending in ``note``, the overview table and the navigation."""
    from .. import __version__

    names = [r.name or "scenario" for r in results] + list(failures)
    nav = " ".join(f"<a href=\"#{html.escape(n)}\">{html.escape(n)}</a>" for n in names)
    small = " Small run (--small)." if any(r.small for r in results) else ""
    meta = (f"<p class=\"meta\">motorbase {html.escape(__version__)}, {html.escape(note)}"
            f"{small}</p>")
    return [f"<h1>{html.escape(heading)}</h1>", meta, _overview(results, failures),
            f"<nav>{nav}</nav>"]


def failure_sections(failures: Mapping[str, str]) -> list[str]:
    """One section per scenario that did not run, with its error message."""
    return [f"<section id=\"{html.escape(name)}\"><h2>{html.escape(name)}</h2>"
            f"<p class=\"failed\">failed: {html.escape(message)}</p></section>"
            for name, message in failures.items()]


def _section(result: ScenarioResult, out_dir: Path, embed: bool, title: str | None) -> str:
    parts = section_intro(result, title)
    _, captions, _ = scenario_texts(result.name or "scenario")
    parts.extend(_figures_html(result, out_dir, embed, captions))
    parts.append("<h3>All metrics</h3>")
    parts.append(metrics_html(to_jsonable(result.metrics)))
    parts.append("</section>")
    return "\n".join(p for p in parts if p)


def _overview(results: list[ScenarioResult], failures: Mapping[str, str]) -> str:
    rows = []
    for r in results:
        met = sum(o.passed for o in r.targets)
        cls = "passed" if r.passed else "failed"
        verdict = "passed" if r.passed else "FAILED"
        time_s = "" if r.wall_time_s is None else f"{r.wall_time_s:.1f}"
        rows.append(f'<tr class="{cls}"><th><a href="#{html.escape(r.name)}">'
                    f"{html.escape(r.name)}</a></th><td class=\"num\">{met} / {len(r.targets)}"
                    f'</td><td class="num">{time_s}</td><td class="verdict">{verdict}</td></tr>')
    for name in failures:
        rows.append(f'<tr class="failed"><th><a href="#{html.escape(name)}">{html.escape(name)}'
                    '</a></th><td class="num">–</td><td class="num"></td>'
                    '<td class="verdict">did not run</td></tr>')
    return ('<table class="overview"><thead><tr><th>scenario</th><th>targets met</th>'
            "<th>time (s)</th><th>result</th></tr></thead>"
            f"<tbody>{''.join(rows)}</tbody></table>")


def render_report(results: Iterable[ScenarioResult], out_dir: str | Path, embed: bool = True,
                  failures: Mapping[str, str] | None = None,
                  titles: Mapping[str, str] | None = None,
                  heading: str = "motorbase scenario report") -> str:
    """The report as an HTML string (see :func:`write_report`)."""
    out_dir = Path(out_dir)
    results = list(results)
    failures = dict(failures or {})
    titles = dict(titles or {})
    stamp = _dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    body = page_top(results, failures, heading, f"generated {stamp}.")
    body += [_section(r, out_dir, embed, titles.get(r.name)) for r in results]
    body += failure_sections(failures)
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(heading)}</title><style>{_CSS}</style></head>"
            f"<body>\n{chr(10).join(body)}\n<script>{SORT_SCRIPT}</script></body></html>\n")


def write_text_atomic(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file (never a half-written report)."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path


def write_report(results: Iterable[ScenarioResult], out_dir: str | Path, embed: bool = True,
                 failures: Mapping[str, str] | None = None,
                 titles: Mapping[str, str] | None = None,
                 filename: str = "report.html") -> Path:
    """Write ``out_dir/report.html`` for a list of scenario results; return its path.

    Parameters
    ----------
    results : iterable of ScenarioResult
        As returned by :func:`motorbase.scenarios.run_scenario`.
    out_dir : path
        Folder of the report (created); relative image links are relative to it.
    embed : bool, default True
        Embed figures as base64 (self-contained file) instead of linking them.
    failures : dict of str to str, optional
        Scenario name -> error message, listed as failed sections.
    titles : dict of str to str, optional
        Scenario name -> one-line description shown under its heading.
    filename : str
        Name of the file inside ``out_dir``.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    text = render_report(results, out_dir, embed=embed, failures=failures, titles=titles)
    return write_text_atomic(out_dir / filename, text)
