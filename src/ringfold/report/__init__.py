"""Study reports: one self-contained HTML file per study, the table as CSV and Markdown.

Modules: :mod:`~ringfold.report.html` (assembly: :func:`write_report`,
:func:`write_reports`, :func:`write_index`; the only module that imports plotly),
:mod:`~ringfold.report.table` (rows, CSV, Markdown, provenance),
:mod:`~ringfold.report.render` (figures and animations as render tasks),
:mod:`~ringfold.report.view3d` (the interactive 3D view's data and script).
"""

from .html import FIGURES, ReportFiles, write_index, write_report, write_reports
from .render import ANIMATION_FRAMES
from .table import (Column, describe_options, provenance_lines, study_table, table_columns, table_markdown,
                    write_table_csv, write_table_markdown)
from .view3d import VIEW_FRAMES, interactive_view_data

__all__ = [
    "ANIMATION_FRAMES",
    "FIGURES",
    "VIEW_FRAMES",
    "Column",
    "ReportFiles",
    "describe_options",
    "interactive_view_data",
    "provenance_lines",
    "study_table",
    "table_columns",
    "table_markdown",
    "write_index",
    "write_report",
    "write_reports",
    "write_table_csv",
    "write_table_markdown",
]
