"""The report's sections, one module each (``bench.report.build.SECTIONS`` lists them in
order). Helpers several sections share (tables, aggregates, findings, figures) stay in
``bench.report``."""
