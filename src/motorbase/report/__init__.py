"""Reports of scenario runs: a static HTML page (figures as PNG) and an interactive one (plotly).

``write_report`` needs only the standard library; ``write_interactive_report`` needs the
``report`` extra (plotly) and writes one self-contained file (plotly.js inlined, no network).
``load_results`` reads a run folder back, so either report can be written again later.
"""

from ._results import load_results
from .html import render_report, write_report
from .interactive import render_interactive_report, write_interactive_report

__all__ = [
    "load_results",
    "render_interactive_report",
    "render_report",
    "write_interactive_report",
    "write_report",
]
