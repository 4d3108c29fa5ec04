"""Number formatting, units read from metric names, and HTML tables shared by both reports.

Metric names carry their unit (``rmse_mm_mean``, ``onset_error_s_median``,
``force_reduction_pct``); :func:`split_unit` reads it back so that tables can put the unit in
the column header and show the number rounded to a few significant digits.
Only the standard library is used; every string is HTML-escaped.
"""

from __future__ import annotations

import html
import math
from collections.abc import Mapping, Sequence
from typing import Any

__all__ = [
    "SORT_SCRIPT",
    "format_number",
    "format_value",
    "header",
    "metrics_html",
    "split_unit",
    "table_html",
]

# unit tokens of metric names -> how the report writes them (longest patterns first)
_UNITS: list[tuple[tuple[str, ...], str]] = [
    (("n", "per", "m"), "N/m"), (("m", "s3"), "m/s³"), (("per", "s"), "1/s"),
    (("mps2",), "m/s²"), (("mm",), "mm"), (("m",), "m"), (("ms",), "ms"), (("us",), "µs"),
    (("s",), "s"), (("n",), "N"), (("pct",), "%"), (("deg",), "°"), (("rad",), "rad"),
    (("hz",), "Hz"), (("rel",), "relative"),
]
_NOT_UNITS = {"n_", "n"}            # a leading "n_" is a count (n_shapes), not newtons


def split_unit(key: str) -> tuple[str, str]:
    """``"rmse_mm_mean"`` -> ``("rmse mean", "mm")``; no unit found -> ``(label, "")``.

    A leading ``n_`` (a count, ``n_shapes``) is not read as newtons.
    """
    tokens = str(key).split("_")
    for pattern, unit in _UNITS:
        width = len(pattern)
        for i in range(len(tokens) - width + 1):
            if tuple(t.lower() for t in tokens[i:i + width]) != pattern:
                continue
            if pattern == ("n",) and i == 0:
                continue
            label = tokens[:i] + tokens[i + width:]
            return " ".join(label) or str(key), unit
    return " ".join(tokens), ""


def header(key: str) -> str:
    """Column header text: the label with its unit in parentheses (``rmse mean (mm)``)."""
    label, unit = split_unit(key)
    return f"{label} ({unit})" if unit else label


def format_number(value: float, digits: int = 3) -> str:
    """``value`` rounded to ``digits`` significant digits, without float noise.

    Integers keep all their digits with thousands separators (``98,890``); magnitudes from
    1e-3 to 1e5 are written plainly (``155``, ``0.00453``), others in scientific notation
    (``4.44e-15``). Non-finite values read ``nan`` / ``inf``.
    """
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return f"{value:,}"
    v = float(value)
    if not math.isfinite(v):
        return str(v)
    if v == 0:
        return "0"
    if v.is_integer() and abs(v) < 1e15 and abs(v) >= 10 ** (digits - 1):
        return f"{int(v):,}"
    magnitude = math.floor(math.log10(abs(v)))
    if -3 <= magnitude < 5:
        decimals = digits - 1 - magnitude
        text = f"{round(v, decimals):,.{max(decimals, 0)}f}"
        if "." in text:
            text = text.rstrip("0").rstrip(".")
        return text
    mantissa, exponent = f"{v:.{digits - 1}e}".split("e")
    if "." in mantissa:
        mantissa = mantissa.rstrip("0").rstrip(".")
    return f"{mantissa}e{int(exponent)}"


def format_value(value: Any, digits: int = 3) -> str:
    """Cell text for a metric value: numbers rounded, lists joined, ``None`` as a dash."""
    if value is None:
        return "–"
    if isinstance(value, (bool, int, float)):
        return format_number(value, digits)
    if isinstance(value, Sequence) and not isinstance(value, str):
        return ", ".join(format_value(v, digits) for v in value)
    return str(value)


def _numeric(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _cell(value: Any) -> str:
    """A ``<td>`` with the rounded text and the exact value as the sort key."""
    text = html.escape(format_value(value))
    if _numeric(value) and math.isfinite(float(value)):
        return f'<td class="num" data-v="{float(value)!r}">{text}</td>'
    return f"<td>{text}</td>"


def table_html(columns: Sequence[str], rows: Sequence[Sequence[Any]],
               sortable: bool = True) -> str:
    """A table with escaped headers ``columns`` (units already in them) and value rows."""
    cls = ' class="sortable"' if sortable else ""
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = []
    for row in rows:
        first, *rest = row
        body.append(f"<tr><th>{html.escape(format_value(first))}</th>"
                    f"{''.join(_cell(v) for v in rest)}</tr>")
    return f"<table{cls}><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def _collapsible(key: str, summary: str, table: str) -> str:
    return (f'<details class="metric-table" data-metric="{html.escape(key)}"><summary>'
            f"{html.escape(key)} <span class=\"meta\">({html.escape(summary)})</span></summary>"
            f"{table}</details>")


def _is_record_list(value: Any) -> bool:
    return (isinstance(value, Sequence) and not isinstance(value, str) and len(value) > 0
            and all(isinstance(v, Mapping) for v in value))


def _long_list(value: Any) -> bool:
    return (isinstance(value, Sequence) and not isinstance(value, str) and len(value) > 12
            and all(_numeric(v) for v in value))


def _item_table(key: str, value: Any) -> str:
    """A collapsible sortable table of a per-item metric (dict, list of dicts, long list)."""
    if isinstance(value, Mapping) and value and all(isinstance(v, Mapping)
                                                     for v in value.values()):
        columns = list(dict.fromkeys(k for v in value.values() for k in v))
        rows = [[name, *(v.get(c) for c in columns)] for name, v in value.items()]
        table = table_html(["item", *(header(c) for c in columns)], rows)
        return _collapsible(key, f"{len(rows)} items", table)
    if isinstance(value, Mapping):
        _, unit = split_unit(key)
        rows = [[name, v] for name, v in value.items()]
        table = table_html(["item", f"value ({unit})" if unit else "value"], rows)
        return _collapsible(key, f"{len(rows)} entries", table)
    if _is_record_list(value):
        columns = list(dict.fromkeys(k for v in value for k in v))
        first, rest = columns[0], columns[1:]
        rows = [[v.get(first), *(v.get(c) for c in rest)] for v in value]
        table = table_html([header(first), *(header(c) for c in rest)], rows)
        return _collapsible(key, f"{len(rows)} rows", table)
    _, unit = split_unit(key)
    rows = [[i, v] for i, v in enumerate(value)]
    table = table_html(["index", f"value ({unit})" if unit else "value"], rows)
    return _collapsible(key, f"{len(rows)} values", table)


def metrics_html(metrics: Mapping[str, Any]) -> str:
    """Scalar metrics as one table (metric, value, unit); per-item metrics as collapsibles."""
    scalar_rows, tables = [], []
    for key, value in metrics.items():
        if key == "targets":
            continue
        if isinstance(value, Mapping) or _is_record_list(value) or _long_list(value):
            tables.append(_item_table(key, value))
            continue
        _, unit = split_unit(key)
        scalar_rows.append(f"<tr><th>{html.escape(key)}</th>{_cell(value)}"
                           f"<td>{html.escape(unit)}</td></tr>")
    parts = []
    if scalar_rows:
        parts.append('<table class="sortable metrics"><thead><tr><th>metric</th><th>value</th>'
                     f"<th>unit</th></tr></thead><tbody>{''.join(scalar_rows)}</tbody></table>")
    parts.extend(tables)
    return "\n".join(parts)


SORT_SCRIPT = """
document.querySelectorAll('table.sortable').forEach(function (table) {
  table.querySelectorAll('thead th').forEach(function (th, col) {
    th.title = 'click to sort';
    th.addEventListener('click', function () {
      var body = table.tBodies[0];
      var rows = Array.prototype.slice.call(body.rows);
      var dir = th.dataset.dir === 'asc' ? -1 : 1;
      th.dataset.dir = dir === 1 ? 'asc' : 'desc';
      function key(row) {
        var cell = row.cells[col];
        if (cell && cell.dataset.v !== undefined) { return parseFloat(cell.dataset.v); }
        return cell ? cell.textContent : '';
      }
      rows.sort(function (a, b) {
        var x = key(a), y = key(b);
        if (typeof x === 'number' && typeof y === 'number') { return dir * (x - y); }
        return dir * String(x).localeCompare(String(y));
      });
      rows.forEach(function (row) { body.appendChild(row); });
    });
  });
});
"""
