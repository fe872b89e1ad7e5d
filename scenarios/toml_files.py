"""Reading the model's TOML files (scenarios, rule tables) with errors that name the file."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

from .errors import ScenarioError


def read_toml(path: Path) -> dict[str, Any]:
    """Parse a TOML file.

    Parameters
    ----------
    path : Path
        The file to read.

    Returns
    -------
    dict
        Its tables and keys, as ``tomllib`` gives them.

    Raises
    ------
    ScenarioError
        If the file is missing or is not valid TOML (naming the file).
    """
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ScenarioError(path, "(file)", str(path), "an existing file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(path, "(file)", str(exc), "valid TOML") from None
