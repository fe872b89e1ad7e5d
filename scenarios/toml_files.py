"""Reading and writing the model's TOML files (scenarios, rule tables, families).

Errors name the file. The writer covers what these files hold (tables of numbers, strings,
booleans and lists of them, and arrays of tables) and writes floats by ``repr``, which
reads back to the same float.
"""

from __future__ import annotations

import json
import math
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
        text = path.read_text()
    except FileNotFoundError:
        raise ScenarioError(path, "(file)", str(path), "an existing file") from None
    return parse_toml(text, path)


def parse_toml(text: str, path: Path) -> dict[str, Any]:
    """Parse TOML ``text``; a syntax error is a ``ScenarioError`` naming ``path``."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(path, "(file)", str(exc), "valid TOML") from None


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # a JSON string is a TOML basic string
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"dump_toml: cannot write a {type(v).__name__} ({v!r})")


def _key(k: str) -> str:
    return k if k and all(c.isalnum() or c in "_-" for c in k) else json.dumps(k)


def dump_toml(data: dict[str, Any]) -> str:
    """TOML text of ``data`` (keys, then tables, then arrays of tables, in insertion order).

    ``parse_toml(dump_toml(d))`` equals ``d`` for the values these files hold.
    """
    scalars = {k: v for k, v in data.items() if not isinstance(v, dict) and not _is_tables(v)}
    lines = [f"{_key(k)} = {_value(v)}" for k, v in scalars.items()]
    for k, v in data.items():
        if isinstance(v, dict):
            lines += ["", f"[{_key(k)}]"] + [f"{_key(a)} = {_value(b)}" for a, b in v.items()]
    for k, v in data.items():
        if _is_tables(v):
            for table in v:
                lines += ["", f"[[{_key(k)}]]"]
                lines += [f"{_key(a)} = {_value(b)}" for a, b in table.items()]
    return "\n".join(lines) + "\n"


def _is_tables(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)
