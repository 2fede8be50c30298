"""Reports and output files: atomic writing, tables, plots, the HTML report.

:func:`write_report` writes the report of a :class:`~modalink.analyses.run.RunResult`.
"""

from modalink.reports.html import write_report

__all__ = ["write_report"]
