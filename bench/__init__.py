"""The benchmark: ``python -m bench`` (see ``bench.cli.main``)."""

from .errors import BenchError

__all__ = ["BenchError"]
