"""The benchmark: ``python -m bench`` (see ``bench.cli``)."""

from .errors import BenchError

__all__ = ["BenchError"]
