"""The reader of a claims file (``claims.toml``, ``literature_claims.toml``): a TOML file of
``[[claim]]`` entries, each with some string fields (an id, a scenario, a text, a kind, ...)
and the numbers its kind takes, and at most a few named tables beside them.

One reader for both files, so that both refuse the same bad input with the same words:
an unreadable or invalid file, a table the file does not hold, an entry that is not a
table, a field missing or not a non-empty string, an id used twice, an unknown kind. What
a kind's numbers mean, and their checks, stay with the module that judges them.
"""

from __future__ import annotations

import tomllib
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.errors import DataFileError

__all__ = ["ClaimEntry", "ClaimsFile", "check_param_keys", "read_claims"]


@dataclass(frozen=True)
class ClaimEntry:
    """One ``[[claim]]`` entry as read: ``where`` names the file, index and id for an
    error message; ``fields`` the string fields; ``params`` every other key."""

    index: int
    where: str
    fields: dict[str, str]
    params: dict[str, Any]

    @property
    def id(self) -> str:
        return self.fields["id"]

    @property
    def kind(self) -> str:
        return self.fields["kind"]


@dataclass(frozen=True)
class ClaimsFile:
    """A claims file read: its entries in order, and the other tables it may hold."""

    path: Path
    entries: list[ClaimEntry]
    tables: dict[str, Any]


def read_claims(
    path: Path | str,
    fields: Sequence[str],
    kinds: Collection[str],
    tables: Collection[str] = (),
) -> ClaimsFile:
    """Read ``path``: ``[[claim]]`` entries, each with every name of ``fields`` (``id``
    and ``kind`` among them) a non-empty string, a unique id and a kind of ``kinds``, and
    beside them only the tables named in ``tables``.

    Raises DataFileError (a ValueError) naming the file, the entry, the key and the value.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise DataFileError(f"{path}: unreadable claims file ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise DataFileError(f"{path}: not valid TOML ({exc})") from None
    for key in sorted(set(data) - {"claim", *tables}):
        held = ", ".join(f"[{t}]" for t in sorted(tables))
        raise DataFileError(
            f"{path}: {key} = {data[key]!r}; the file holds [[claim]]"
            + (f" and {held}" if held else " only")
        )
    entries: list[ClaimEntry] = []
    seen: set[str] = set()
    for i, entry in enumerate(data.get("claim", [])):
        where = f"{path}: claim[{i}]"
        if not isinstance(entry, dict):
            raise DataFileError(f"{where} = {entry!r}; a [[claim]] table")
        for key in fields:
            if key not in entry:
                raise DataFileError(f"{where} lacks {key!r}")
            if not (isinstance(entry[key], str) and entry[key]):
                raise DataFileError(f"{where}: {key} = {entry[key]!r}; a non-empty string")
        where = f"{where} ({entry['id']})"
        if entry["id"] in seen:
            raise DataFileError(f"{where}: id = {entry['id']!r} is used twice")
        seen.add(entry["id"])
        if entry["kind"] not in kinds:
            raise DataFileError(f"{where}: kind {entry['kind']!r}; valid: {', '.join(kinds)}")
        params = {k: v for k, v in entry.items() if k not in fields}
        entries.append(ClaimEntry(i, where, {k: entry[k] for k in fields}, params))
    return ClaimsFile(path, entries, {t: data.get(t, {}) for t in tables})


def check_param_keys(
    where: str,
    kind: str,
    params: dict[str, Any],
    required: Collection[str],
    optional: Collection[str],
) -> None:
    """Refuse a kind's missing key or a key the kind does not take (DataFileError)."""
    for key in sorted(set(required) - set(params)):
        raise DataFileError(f"{where}: kind {kind!r} needs {key!r}")
    for key in sorted(set(params) - set(required) - set(optional)):
        raise DataFileError(
            f"{where}: {key} = {params[key]!r} is not a key of kind {kind!r} "
            f"(keys: {', '.join(sorted({*required, *optional})) or 'none'})"
        )
