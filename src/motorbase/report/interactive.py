"""The interactive report: one self-contained HTML file with zoomable plotly figures.

``write_interactive_report(results, out_dir)`` writes ``out_dir/report_interactive.html``
(extra ``motorbase[report]``: plotly). plotly.js is inlined once, so the file opens offline
and makes no network request. Each scenario section shows its targets, its paragraph, then:

* the scenario's **series** (``ScenarioResult.series``, saved as ``NAME/series.json``):
  trajectories to zoom into, and series whose traces carry a ``step`` (a database level, a
  shape, a trial) browsable with a slider -- e.g. the discovery database's tree and
  transition graph level by level;
* one figure per per-item metric: a numeric list (a learning curve over repetitions or
  trials) as a line, a dict of numbers (an error per shape) as bars; hover shows the values;
* the per-item tables of the static report (collapsible, sortable).

Series format (plain JSON, written by the scenarios)::

    {"title": str, "caption": str, "xlabel": "x (mm)", "ylabel": "y (mm)",
     "equal": bool,                      # equal axis scales (paths in the plane)
     "step_label": "level",              # slider prefix when traces carry "step"
     "traces": [{"name": str, "x": [...], "y": [...], "mode": "lines" | "markers" | ...,
                 "step": str | None, "dash": bool, "text": [...] | None,
                 "color": "#rrggbb", "width": float, "size": float,
                 "showlegend": bool}, ...]}      # all keys after "mode" optional
"""

from __future__ import annotations

import html
import json
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..errors import MissingExtraError
from ..scenarios._base import ScenarioResult, to_jsonable
from ._format import SORT_SCRIPT, header, metrics_html, split_unit
from .html import _CSS, failure_sections, page_top, section_intro, write_text_atomic

__all__ = ["render_interactive_report", "series_figure", "write_interactive_report"]

_PALETTE = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#F0E442",
            "#000000"]
_CONFIG = {"displaylogo": False, "responsive": True, "scrollZoom": True}


def _plotly() -> Any:
    try:
        import plotly.graph_objects as go
        import plotly.offline
    except ModuleNotFoundError as exc:
        raise MissingExtraError(exc.name or "plotly", "report", "the interactive report") from None
    return go, plotly.offline


def _trace(go: Any, spec: Mapping[str, Any], color: str) -> Any:
    mode = spec.get("mode", "lines")
    style = {"color": spec.get("color", color)}
    kwargs: dict[str, Any] = {"x": spec["x"], "y": spec["y"], "name": spec.get("name", ""),
                              "mode": mode, "hovertemplate": "%{x:.4g}, %{y:.4g}",
                              "legendgroup": spec.get("name", "")}
    if "showlegend" in spec:
        kwargs["showlegend"] = bool(spec["showlegend"])
    if spec.get("text") is not None:
        kwargs["text"] = spec["text"]
        kwargs["hovertemplate"] = "%{text}<br>%{x:.4g}, %{y:.4g}"
    if "lines" in mode:
        kwargs["line"] = {**style, "dash": "dash" if spec.get("dash") else "solid",
                          "width": spec.get("width", 1.6)}
    if "markers" in mode:
        kwargs["marker"] = {**style, "size": spec.get("size", 5)}
    kwargs["hovertemplate"] += f"<extra>{html.escape(str(spec.get('name', '')))}</extra>"
    return go.Scatter(**kwargs)


def series_figure(spec: Mapping[str, Any]) -> Any:
    """A plotly Figure for one series (format in the module docstring).

    Traces with a ``step`` are shown one step at a time, chosen with a slider; traces
    without one are always shown.
    """
    go, _ = _plotly()
    fig = go.Figure()
    steps: list[str] = []
    colors: dict[str, str] = {}
    for spec_trace in spec["traces"]:
        name = str(spec_trace.get("name", ""))
        color = colors.setdefault(name, _PALETTE[len(colors) % len(_PALETTE)])
        fig.add_trace(_trace(go, spec_trace, color))
        step = spec_trace.get("step")
        if step is not None and str(step) not in steps:
            steps.append(str(step))
    layout: dict[str, Any] = {
        "title": {"text": spec.get("title", "")}, "template": "plotly_white",
        "xaxis": {"title": {"text": spec.get("xlabel", "")}},
        "yaxis": {"title": {"text": spec.get("ylabel", "")}},
        "height": spec.get("height", 480), "margin": {"l": 60, "r": 20, "t": 50, "b": 50},
        "hovermode": "closest", "legend": {"font": {"size": 11}},
    }
    if spec.get("equal"):
        layout["yaxis"]["scaleanchor"] = "x"
    if steps:
        trace_steps = [None if t.get("step") is None else str(t["step"]) for t in spec["traces"]]
        label = spec.get("step_label", "step")
        slider_steps = []
        for s in steps:
            visible = [ts is None or ts == s for ts in trace_steps]
            slider_steps.append({"method": "restyle", "label": s, "args": [{"visible": visible}]})
        for trace, ts in zip(fig.data, trace_steps):
            trace.visible = ts is None or ts == steps[0]
        layout["sliders"] = [{"active": 0, "steps": slider_steps, "pad": {"t": 40},
                              "currentvalue": {"prefix": f"{label}: "}}]
        layout["height"] = spec.get("height", 560)
    fig.update_layout(**layout)
    return fig


def _numeric(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _metric_series(metrics: Mapping[str, Any]) -> list[tuple[str, dict[str, Any]]]:
    """Automatic figures: numeric lists (>= 3 values) as lines, dicts of numbers as bars."""
    out = []
    for key, value in metrics.items():
        label, unit = split_unit(key)
        ylabel = header(key)
        if (isinstance(value, Sequence) and not isinstance(value, str) and len(value) >= 3
                and all(_numeric(v) for v in value)):
            out.append((key, {"title": key, "xlabel": "repetition / trial (index)",
                              "ylabel": ylabel, "height": 340, "kind": "line",
                              "caption": f"{label} over repetitions or trials"
                                         f"{f' ({unit})' if unit else ''}; hover for values.",
                              "traces": [{"name": label, "x": list(range(len(value))),
                                          "y": list(value), "mode": "lines+markers"}]}))
        elif (isinstance(value, Mapping) and len(value) >= 3
              and all(_numeric(v) for v in value.values())):
            out.append((key, {"title": key, "ylabel": ylabel, "height": 380, "kind": "bar",
                              "names": [str(k) for k in value], "values": list(value.values()),
                              "caption": f"{label} per item{f' ({unit})' if unit else ''}; "
                                         "hover for values."}))
    return out


def _bar_figure(spec: Mapping[str, Any]) -> Any:
    go, _ = _plotly()
    fig = go.Figure(go.Bar(x=spec["names"], y=spec["values"], marker_color=_PALETTE[0],
                           hovertemplate="%{x}: %{y:.4g}<extra></extra>"))
    fig.update_layout(title={"text": spec["title"]}, template="plotly_white",
                      yaxis={"title": {"text": spec["ylabel"]}}, height=spec["height"],
                      margin={"l": 60, "r": 20, "t": 50, "b": 110})
    return fig


def _figure_div(fig: Any, div_id: str, caption: str, number: int) -> str:
    data = json.dumps(to_jsonable(json.loads(fig.to_json()))).replace("</", "<\\/")
    return (f'<figure class="interactive" data-figure="{html.escape(div_id)}">'
            f'<div id="{html.escape(div_id)}" class="plot"></div>'
            f"<figcaption><b>Figure {number}.</b> {html.escape(caption)}</figcaption></figure>"
            f'<script type="application/json" class="plot-data" data-target="'
            f'{html.escape(div_id)}">{data}</script>')


def _section(result: ScenarioResult, title: str | None) -> str:
    name = result.name or "scenario"
    parts = section_intro(result, title)
    number = 0
    for key, spec in result.series.items():
        number += 1
        parts.append(_figure_div(series_figure(spec), f"{name}-series-{key}",
                                 spec.get("caption") or spec.get("title", key), number))
    metrics = to_jsonable(result.metrics)
    for key, spec in _metric_series(metrics):
        number += 1
        fig = _bar_figure(spec) if spec["kind"] == "bar" else series_figure(spec)
        parts.append(_figure_div(fig, f"{name}-metric-{key}", spec["caption"], number))
    parts.append("<h3>All metrics</h3>")
    parts.append(metrics_html(metrics))
    parts.append("</section>")
    return "\n".join(p for p in parts if p)


_DRAW_SCRIPT = """
document.querySelectorAll('script.plot-data').forEach(function (node) {
  var fig = JSON.parse(node.textContent);
  Plotly.newPlot(node.dataset.target, fig.data, fig.layout, %s);
});
"""


def render_interactive_report(results: Iterable[ScenarioResult],
                              failures: Mapping[str, str] | None = None,
                              titles: Mapping[str, str] | None = None,
                              heading: str = "motorbase interactive report") -> str:
    """The interactive report as an HTML string (see :func:`write_interactive_report`)."""
    _go, offline = _plotly()
    results = list(results)
    failures = dict(failures or {})
    titles = dict(titles or {})
    body = page_top(results, failures, heading, "interactive: zoom by dragging, double-click "
                    "to reset, hover for values, use the sliders to browse levels.")
    body += [_section(r, titles.get(r.name)) for r in results]
    body += failure_sections(failures)
    plotly_js = offline.get_plotlyjs()
    css = _CSS + "figure.interactive { border: 1px solid #ddd; padding: .3em; }\n"
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<title>{html.escape(heading)}</title><style>{css}</style>"
            f"<script>{plotly_js}</script></head><body>\n{chr(10).join(body)}\n"
            f"<script>{_DRAW_SCRIPT % json.dumps(_CONFIG)}{SORT_SCRIPT}</script>"
            "</body></html>\n")


def write_interactive_report(results: Iterable[ScenarioResult], out_dir: str | Path,
                             failures: Mapping[str, str] | None = None,
                             titles: Mapping[str, str] | None = None,
                             filename: str = "report_interactive.html") -> Path:
    """Write ``out_dir/report_interactive.html`` (one file, plotly.js inlined); return its path.

    Parameters
    ----------
    results : iterable of ScenarioResult
        As returned by :func:`motorbase.scenarios.run_scenario` (or read back with
        :func:`motorbase.report.load_results`).
    out_dir : path
        Folder of the report (created).
    failures, titles : dict of str to str, optional
        As for :func:`motorbase.report.write_report`.
    filename : str
        Name of the file inside ``out_dir``.

    Raises
    ------
    MissingExtraError
        Without plotly (``pip install 'motorbase[report]'``).
    """
    text = render_interactive_report(results, failures=failures, titles=titles)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    return write_text_atomic(out_dir / filename, text)
