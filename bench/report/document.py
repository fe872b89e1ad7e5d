"""A report as a list of blocks, written as Markdown and as one self-contained HTML file.

Markdown tables are for diffing two runs (qpbenchmark style): a one-line title before each
table, cells already formatted by the caller, no padding (a wider cell never re-aligns the
other lines). HTML embeds every image (base64) and links to nothing outside itself.
Inline markup understood in text and cells: ``code`` and **bold**.
"""

from __future__ import annotations

import base64
import html
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence, Union


@dataclass
class Heading:
    level: int
    text: str

    @property
    def anchor(self) -> str:
        return re.sub(r"[^a-z0-9]+", "-", self.text.lower()).strip("-")


@dataclass
class Para:
    text: str


@dataclass
class Bullets:
    items: list[str]


@dataclass
class Table:
    title: str
    header: list[str]
    rows: list[list[str]]
    #: one of "l", "r" per column (default: first column left, the rest right)
    align: list[str] | None = None
    note: str = ""

    def aligns(self) -> list[str]:
        return self.align or ["l"] + ["r"] * (len(self.header) - 1)


@dataclass
class Figure:
    """An image file (relative to the report's folder) with its caption."""

    path: Path
    caption: str
    #: other formats of the same figure, linked from the Markdown (e.g. the SVG)
    alternates: list[Path] = field(default_factory=list)


Block = Union[Heading, Para, Bullets, Table, Figure]


# ------------------------------------------------------------------ Markdown


def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def to_markdown(blocks: Sequence[Block]) -> str:
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out.append("#" * b.level + " " + b.text)
        elif isinstance(b, Para):
            out.append(b.text)
        elif isinstance(b, Bullets):
            out.append("\n".join(f"- {item}" for item in b.items))
        elif isinstance(b, Table):
            lines = [f"**{b.title}**", ""]
            lines.append("| " + " | ".join(_md_cell(h) for h in b.header) + " |")
            lines.append("|" + "|".join(":---" if a == "l" else "---:" for a in b.aligns()) + "|")
            lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in b.rows]
            if b.note:
                lines += ["", b.note]
            out.append("\n".join(lines))
        elif isinstance(b, Figure):
            alt = "".join(f" ([{p.suffix[1:].upper()}]({p.as_posix()}))" for p in b.alternates)
            out.append(f"![{_md_cell(b.caption)}]({b.path.as_posix()})\n\n*{b.caption}*{alt}")
        else:  # pragma: no cover - the Block union is closed
            raise TypeError(f"unknown block {type(b).__name__}")
    return "\n\n".join(out) + "\n"


# ------------------------------------------------------------------ HTML

_CSS = (
    "\n"
    "body{font-family:system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;max-width:1200px;"
    "margin:1em auto;padding:0 1em;color:#222;line-height:1.4}\n"
    "table{border-collapse:collapse;margin:.3em 0 1.2em;font-size:.85em}\n"
    "th,td{border:1px solid #ccc;padding:.2em .5em}\n"
    "th{background:#f2f2f2}\n"
    "td.r{text-align:right;font-variant-numeric:tabular-nums}\n"
    "td.l{text-align:left}\n"
    ".ttl{font-weight:600;margin-top:1em}\n"
    "figure{margin:1em 0}\n"
    "figure img{max-width:100%;height:auto;border:1px solid #eee}\n"
    "figcaption{font-style:italic;font-size:.9em;color:#444}\n"
    "code{background:#f5f5f5;padding:0 .2em}\n"
    "pre{background:#f5f5f5;padding:.5em;overflow-x:auto}\n"
    "nav ul{columns:2}\n"
)

_MIME = {".png": "image/png", ".gif": "image/gif", ".svg": "image/svg+xml", ".jpg": "image/jpeg"}


def _inline(text: str) -> str:
    s = html.escape(str(text), quote=False)
    s = re.sub(r"`([^`]+)`", r"<code>\1</code>", s)
    s = re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", s)
    return s


def _data_uri(path: Path) -> str:
    mime = _MIME.get(path.suffix.lower())
    if mime is None:
        raise ValueError(f"cannot embed {path}: unknown image type {path.suffix!r}")
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


def to_html(blocks: Sequence[Block], title: str, base: Path) -> str:
    """The whole page; images (``Figure.path`` relative to ``base``) are embedded."""
    heads = [b for b in blocks if isinstance(b, Heading) and b.level == 2]
    toc = "".join(f'<li><a href="#{h.anchor}">{_inline(h.text)}</a></li>' for h in heads)
    body: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            body.append(f'<h{b.level} id="{b.anchor}">{_inline(b.text)}</h{b.level}>')
        elif isinstance(b, Para):
            body.append(f"<p>{_inline(b.text)}</p>")
        elif isinstance(b, Bullets):
            body.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b.items) + "</ul>")
        elif isinstance(b, Table):
            al = b.aligns()
            head = "".join(f"<th>{_inline(h)}</th>" for h in b.header)
            rows = "".join(
                "<tr>"
                + "".join(f'<td class="{a}">{_inline(c)}</td>' for a, c in zip(al, row))
                + "</tr>"
                for row in b.rows
            )
            note = f"<p>{_inline(b.note)}</p>" if b.note else ""
            body.append(
                f'<div class="ttl">{_inline(b.title)}</div><table><thead><tr>{head}</tr></thead>'
                f"<tbody>{rows}</tbody></table>{note}"
            )
        elif isinstance(b, Figure):
            body.append(
                f'<figure><img alt="{html.escape(b.caption)}" src="{_data_uri(base / b.path)}">'
                f"<figcaption>{_inline(b.caption)}</figcaption></figure>"
            )
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title>"
        f"<style>{_CSS}</style></head><body>\n<nav><ul>{toc}</ul></nav>\n"
        + "\n".join(body)
        + "\n</body></html>\n"
    )
