"""A self-contained HTML report of scenario runs: one section per scenario, metrics and figures.

``write_report(results, out_dir)`` writes ``out_dir/report.html``. Scalar metrics go into
one table per scenario; dict-valued metrics (e.g. an error per shape) into a collapsible
table below it. Figures are embedded as base64 PNG (``embed=True``, default: the file stands
alone and can be mailed) or linked by paths relative to ``out_dir``. Only the standard
library is used; every string is HTML-escaped.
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

__all__ = ["write_report", "render_report"]

_CSS = """
body { font-family: system-ui, -apple-system, 'Segoe UI', sans-serif; margin: 2em auto;
       max-width: 1200px; color: #222; line-height: 1.4; padding: 0 1em; }
h1 { border-bottom: 2px solid #0072B2; padding-bottom: .2em; }
h2 { margin-top: 2em; color: #0072B2; }
table { border-collapse: collapse; margin: .6em 0; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: .25em .7em; text-align: left; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
th { background: #f0f4f8; }
figure { margin: 1em 0; }
figure img { max-width: 100%; border: 1px solid #ddd; }
figcaption { font-size: .9em; color: #555; }
.failed { color: #b00020; font-weight: bold; }
.meta { color: #666; font-size: .9em; }
nav a { margin-right: 1em; }
"""


def _format(value: Any) -> tuple[str, bool]:
    """Cell text and whether it is numeric."""
    if isinstance(value, bool) or value is None:
        return str(value), False
    if isinstance(value, int):
        return str(value), True
    if isinstance(value, float):
        return f"{value:.4g}", True
    if isinstance(value, (list, tuple)):
        return ", ".join(_format(v)[0] for v in value), False
    return str(value), False


def _metrics_tables(metrics: Mapping[str, Any]) -> str:
    scalars = {k: v for k, v in metrics.items() if not isinstance(v, Mapping)}
    nested = {k: v for k, v in metrics.items() if isinstance(v, Mapping)}
    rows = []
    for key, value in scalars.items():
        text, numeric = _format(value)
        cls = ' class="num"' if numeric else ""
        rows.append(f"<tr><th>{html.escape(key)}</th><td{cls}>{html.escape(text)}</td></tr>")
    parts = [f"<table>{''.join(rows)}</table>"] if rows else []
    for key, table in nested.items():
        body = "".join(
            f"<tr><th>{html.escape(str(k))}</th><td class=\"num\">"
            f"{html.escape(_format(v)[0])}</td></tr>" for k, v in table.items()
        )
        parts.append(f"<details><summary>{html.escape(key)} ({len(table)} entries)</summary>"
                     f"<table>{body}</table></details>")
    return "\n".join(parts)


def _image_src(path: Path, out_dir: Path, embed: bool) -> str | None:
    if not path.is_file():
        return None
    if embed:
        data = base64.b64encode(path.read_bytes()).decode("ascii")
        return f"data:image/png;base64,{data}"
    return Path(os.path.relpath(path.resolve(), out_dir.resolve())).as_posix()


def _section(result: ScenarioResult, out_dir: Path, embed: bool, title: str | None) -> str:
    name = result.name or "scenario"
    head = f"<h2 id=\"{html.escape(name)}\">{html.escape(name)}</h2>"
    if title:
        head += f"<p>{html.escape(title)}</p>"
    if result.wall_time_s is not None:
        head += f"<p class=\"meta\">ran in {result.wall_time_s:.1f} s</p>"
    figures = []
    for fig_name, path in result.figures.items():
        src = _image_src(Path(path), out_dir, embed)
        label = html.escape(fig_name)
        if src is None:
            figures.append(f"<p class=\"failed\">figure {label}: file {html.escape(str(path))} "
                           "is missing</p>")
            continue
        figures.append(f"<figure><img src=\"{html.escape(src)}\" alt=\"{label}\">"
                       f"<figcaption>{label} ({html.escape(Path(path).name)})</figcaption>"
                       "</figure>")
    return "\n".join([head, _metrics_tables(to_jsonable(result.metrics)), *figures])


def render_report(results: Iterable[ScenarioResult], out_dir: str | Path, embed: bool = True,
                  failures: Mapping[str, str] | None = None,
                  titles: Mapping[str, str] | None = None,
                  heading: str = "motorbase scenario report") -> str:
    """The report as an HTML string (see :func:`write_report`)."""
    out_dir = Path(out_dir)
    results = list(results)
    failures = dict(failures or {})
    titles = dict(titles or {})
    names = [r.name or "scenario" for r in results] + list(failures)
    nav = " ".join(f"<a href=\"#{html.escape(n)}\">{html.escape(n)}</a>" for n in names)
    stamp = _dt.datetime.now().astimezone().strftime("%Y-%m-%d %H:%M %Z")
    from .. import __version__

    body = [f"<h1>{html.escape(heading)}</h1>",
            f"<p class=\"meta\">motorbase {html.escape(__version__)}, generated {stamp}</p>",
            f"<nav>{nav}</nav>"]
    body += [_section(r, out_dir, embed, titles.get(r.name)) for r in results]
    for name, message in failures.items():
        body.append(f"<h2 id=\"{html.escape(name)}\">{html.escape(name)}</h2>"
                    f"<p class=\"failed\">failed: {html.escape(message)}</p>")
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(heading)}</title><style>{_CSS}</style></head>"
            f"<body>\n{chr(10).join(body)}\n</body></html>\n")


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
    path = out_dir / filename
    text = render_report(results, out_dir, embed=embed, failures=failures, titles=titles)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path
