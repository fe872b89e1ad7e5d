"""``python -m bench report DIR [--out PATH]``: a results folder -> report.md + report.html.

``write_report`` assembles the report (``build``) from the results reader
(``bench.results.reader``), the tables (``tables``), the paper's claims (``claims`` and
``claims.toml``), the figures (``figures``) and the animation (``animation``), and writes
it through the document model (``document``). Number formats are in ``formats``.
"""

from .build import find_work_precision, out_paths, read_work_precision, write_report

__all__ = ["find_work_precision", "out_paths", "read_work_precision", "write_report"]
