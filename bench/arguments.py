"""The command line's shared parts: the one-line parser and argument types.

Every subcommand's parser (the CLI's own and each experiment's ``main(argv)``) is a
``OneLineParser``: bad input is one ``UsageError`` line naming the option and value, exit
code 2, no usage dump. Kept apart from ``bench.cli.main`` so the experiments can use it without
importing the command line that dispatches to them.
"""

from __future__ import annotations

import argparse
from typing import Any, Callable, NoReturn

from .errors import OptionError, UsageError

PROG = "python -m bench"


class OneLineParser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one ``UsageError`` line, not usage + message
    (the experiments' parsers use it too)."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{self.prog}: {message} (see --help)")


def number(kind: type, valid: Callable[[Any], bool], expected: str) -> Callable[[str], Any]:
    """An argparse type: ``kind(text)`` that satisfies ``valid``, else 'expected ...'."""

    def parse(text: str) -> Any:
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        if not valid(v):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text}")
        return v

    return parse


def parse_cluster(text: str) -> int:
    """The worker count N of a ``--cluster`` value ``local:N``.

    Raises
    ------
    ValueError
        With the one-line reason, for anything but ``local:`` and a positive integer.
    """
    kind, _, n = text.partition(":")
    if kind != "local" or not n.isdigit() or int(n) < 1:
        raise OptionError(
            f"expected local:N with N a positive integer (a remote cluster: --scheduler "
            f"ADDRESS), got {text!r}"
        )
    return int(n)
