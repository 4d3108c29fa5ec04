"""Reports of scenario runs: a self-contained HTML page with metrics tables and figures."""

from .html import render_report, write_report

__all__ = ["write_report", "render_report"]
