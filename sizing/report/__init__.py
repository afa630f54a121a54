"""Reports: the study report, the UT-SEA reproduction, and the machinery behind them.

Public API
----------
- :func:`write_study_report` (``sizing report DIR``; ``sizing run ... --out DIR``
  calls it): reads a study's output folder, writes ``report.html`` (one
  self-contained file) and ``report.md`` (+ ``figures/``).
- :func:`reproduce_ut_sea` (``sizing reproduce ut-sea --out DIR``): builds the
  UT-SEA from its design file, runs the bench and the paper's design questions,
  writes ``metrics.json``, ``validation.csv`` and ``report.html``.
- :class:`~sizing.report.document.Document`, :func:`~sizing.report.html.write_html`,
  :func:`~sizing.report.html.check_html`, :func:`~sizing.report.markdown.write_markdown`,
  :func:`~sizing.report.browser.browser_check`: the machinery (docs/report.md).

Submodules import matplotlib lazily (figures only), so importing this package
stays light.
"""

from __future__ import annotations

from sizing.report.document import Document, fmt
from sizing.report.html import check_html, render_html, write_html
from sizing.report.markdown import render_markdown, write_markdown

__all__ = ["Document", "fmt", "check_html", "render_html", "write_html", "render_markdown",
           "write_markdown", "write_study_report", "reproduce_ut_sea", "browser_check"]


def write_study_report(out_dir, **kwargs):
    """Write ``report.html`` and ``report.md`` for a study output folder (see :mod:`sizing.report.study`)."""
    from sizing.report.study import write_study_report as _write
    return _write(out_dir, **kwargs)


def reproduce_ut_sea(out_dir, design_file=None, **kwargs):
    """Reproduce the UT-SEA paper's results with the models (see :mod:`sizing.report.reproduce`)."""
    from sizing.report.reproduce import reproduce_ut_sea as _reproduce
    return _reproduce(out_dir, design_file, **kwargs)


def browser_check(html_path, **kwargs):
    """Open a report in headless Chromium (see :mod:`sizing.report.browser`)."""
    from sizing.report.browser import browser_check as _check
    return _check(html_path, **kwargs)
