"""Reports: one self-contained HTML page for a run directory or a paper output.

:func:`write_report` writes ``DIR/report.html`` (``reactionless report DIR``): the resolved
scenario, the provenance (model, strategy and parameters, integrator and tolerances,
versions), the metrics, the figures and, where ``reactionless animate`` left one, the
animation; for a ``reactionless paper`` output, the paper's claims with their numbers and
the summary table too. Figures are embedded as ``data:`` URIs and the style sheet is
inline: the page needs no network and no JavaScript.

Layer: above :mod:`reactionless.scenario` (it reads run directories back) and
:mod:`reactionless.plots` (it draws a run's figures), below the CLI.
"""

from reactionless.report.build import (
    REPORT_FILE,
    ReportError,
    build_report,
    report_kind,
    write_report,
)

__all__ = ["REPORT_FILE", "ReportError", "build_report", "report_kind", "write_report"]
