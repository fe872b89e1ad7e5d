"""A report as a list of blocks, written as Markdown and as one self-contained HTML file.

Markdown tables are for diffing two runs (qpbenchmark style): a one-line title before each
table, cells already formatted by the caller, no padding (a wider cell never re-aligns the
other lines). HTML embeds every image (base64, or an interactive figure's SVG inline)
and links to nothing outside itself; its script (plain JavaScript written here, no
library, no network) makes tables sortable (click a header) and filterable (the box above
a table), and interactive figures zoomable (wheel, drag; double-click resets) with a
check box per solver to hide or show its lines. An ``Html`` block carries a fragment
that brings its own inline script (``figures.arm3d.interactive_view``). Tables and
figures with an ``anchor`` can be linked to (``[text](#anchor)``). Inline markup
understood in text and cells:
``code``, **bold** and [text](#anchor) or [text](relative/file) links (never a URL).
Both writers parse that markup in one place and escape every other character for their
format (attributes and ids included), so text from a results folder (names, meta.json,
ledger messages) is shown as text, never as a tag, a heading or a link elsewhere.
"""

from __future__ import annotations

import base64
import html
import re
import urllib.parse
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence, Union

from ..errors import ReportError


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
    #: id to link to (``#anchor``); "" for none
    anchor: str = ""

    def aligns(self) -> list[str]:
        return self.align or ["l"] + ["r"] * (len(self.header) - 1)


@dataclass
class Figure:
    """An image file (relative to the report's folder) with its caption."""

    path: Path
    caption: str
    #: other formats of the same figure, linked from the Markdown (e.g. the SVG)
    alternates: list[Path] = field(default_factory=list)
    #: id to link to (``#anchor``); "" for none
    anchor: str = ""
    #: the solvers drawn (SVG groups ``solver:<name>``): the HTML embeds the SVG
    #: alternate inline with a check box per solver and zoom; empty: a plain image
    solvers: list[str] = field(default_factory=list)


@dataclass
class Details:
    """Blocks shown on demand: folded in HTML (``<details>``), and in Markdown too."""

    summary: str
    blocks: list["Block"]


@dataclass
class Html:
    """A self-contained HTML fragment (e.g. ``figures.arm3d.interactive_view``) for
    report.html, with its caption; Markdown shows ``markdown`` (and the caption) instead.
    The fragment must fetch nothing: the writer of the fragment guarantees it."""

    fragment: str
    caption: str
    #: what the Markdown report says in its place (e.g. where to find the view)
    markdown: str
    #: id to link to (``#anchor``); "" for none
    anchor: str = ""


Block = Union[Heading, Para, Bullets, Table, Figure, Details, Html]


# ------------------------------------------------------------------ inline markup
#
# Every text of a block (headings, paragraphs, items, cells, captions, titles, notes) is
# parsed once here into plain text, ``code``, **bold** and [text](target) spans, and each
# writer escapes the plain text and the code for its format. So a string that came from a
# file or a folder (a scenario name, meta.json's CPU model or command, a ledger message)
# is written as text in both report.md and report.html whatever it holds: it may form
# one of the spans above, never a tag, an attribute, a heading or a link to a URL.

#: a link target the report may hold: an anchor of the page, or a relative file path made
#: of the characters of part names (so no scheme of any case: no colon), not starting with
#: a slash or a backslash, with no double slash
_ANCHOR = r"#[A-Za-z0-9_.:=+~-]+"
_TARGET = re.compile(rf"{_ANCHOR}|(?![/\\])(?!.*//)[A-Za-z0-9_./~%=+-]+(?:{_ANCHOR})?")
#: the spans, leftmost first: a code span, bold text, a link
_SPAN = re.compile(r"`([^`]+)`|\*\*(.+?)\*\*|\[([^\[\]]+)\]\(([^()\s]+)\)", re.S)


def _spans(text: str) -> list[tuple[str, str, str]]:
    """``text`` as (kind, body, target) spans: kind ``text``, ``code``, ``bold`` or
    ``link``; a link whose target ``_TARGET`` refuses stays text."""
    out: list[tuple[str, str, str]] = []
    pos = 0
    for m in _SPAN.finditer(text):
        code, bold, label, target = m.groups()
        if label is not None and not _TARGET.fullmatch(target):
            continue  # a URL or an odd target: the whole of it is text
        if m.start() > pos:
            out.append(("text", text[pos : m.start()], ""))
        if code is not None:
            out.append(("code", code, ""))
        elif bold is not None:
            out.append(("bold", bold, ""))
        else:
            out.append(("link", label, target))
        pos = m.end()
    if pos < len(text):
        out.append(("text", text[pos:], ""))
    return out


def _one_line(text: object) -> str:
    """Inline text never breaks a line: a newline in a name must not start a block."""
    return re.sub(r"[\r\n]+", " ", str(text))


def _html_inline(text: object) -> str:
    """``text`` (inline markup) as HTML: every character escaped, quotes included."""
    out = []
    for kind, body, target in _spans(_one_line(text)):
        if kind == "code":
            out.append(f"<code>{html.escape(body)}</code>")
        elif kind == "bold":
            out.append(f"<b>{_html_inline(body)}</b>")
        elif kind == "link":
            out.append(f'<a href="{html.escape(target)}">{_html_inline(body)}</a>')
        else:
            out.append(html.escape(body))
    return "".join(out)


#: characters Markdown may read as markup anywhere in a line (``_`` apart: see below)
_MD_SPECIAL = re.compile(r"([\\`*\[\]<&~#])")


def _md_escape(text: str) -> str:
    """Plain text for Markdown: markup characters backslash-escaped; ``_`` only where it
    could open or close emphasis (not between two letters or digits, as in ``case_i``)."""
    text = _MD_SPECIAL.sub(r"\\\1", text)
    return re.sub(r"(?<![A-Za-z0-9])_|_(?![A-Za-z0-9])", r"\\_", text)


def _md_code(body: str) -> str:
    """A code span holding ``body`` literally: fenced by more backticks than any run in it."""
    fence = "`" * (max((len(r) for r in re.findall(r"`+", body)), default=0) + 1)
    pad = " " if body.startswith("`") or body.endswith("`") else ""
    return f"{fence}{pad}{body}{pad}{fence}"


def _md_inline(text: object) -> str:
    """``text`` (inline markup) as Markdown: the spans kept, the plain text escaped."""
    out = []
    for kind, body, target in _spans(_one_line(text)):
        if kind == "code":
            out.append(_md_code(body))
        elif kind == "bold":
            out.append(f"**{_md_inline(body)}**")
        elif kind == "link":
            out.append(f"[{_md_inline(body)}]({target})")
        else:
            out.append(_md_escape(body))
    return "".join(out)


def _md_block(text: object) -> str:
    """``_md_inline`` for text that starts a line: a leading list marker, quote, rule or
    list number of the data escaped too (it would make a list, a quote or a heading)."""
    md = _md_inline(text).lstrip()
    md = re.sub(r"^([-+>=])", r"\\\1", md)
    return re.sub(r"^(\d+)([.)])", r"\1\\\2", md)


def _attr(value: object) -> str:
    """A value for an HTML attribute (an id, a ``data-`` value): escaped, quotes too."""
    return html.escape(_one_line(value))


# ------------------------------------------------------------------ Markdown


def _md_cell(text: str) -> str:
    return _md_inline(text).replace("|", "\\|")


def _md_anchor(anchor: str) -> str:
    return f'<a id="{_attr(anchor)}"></a>\n\n' if anchor else ""


def _md_path(path: Path) -> str:
    """A relative file path as a Markdown link destination (percent-encoded)."""
    return urllib.parse.quote(path.as_posix())


def to_markdown(blocks: Sequence[Block]) -> str:
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out.append("#" * b.level + " " + _md_block(b.text))
        elif isinstance(b, Para):
            out.append(_md_block(b.text))
        elif isinstance(b, Bullets):
            out.append("\n".join(f"- {_md_block(item)}" for item in b.items))
        elif isinstance(b, Table):
            lines = [_md_anchor(b.anchor) + f"**{_md_inline(b.title)}**", ""]
            lines.append("| " + " | ".join(_md_cell(h) for h in b.header) + " |")
            lines.append("|" + "|".join(":---" if a == "l" else "---:" for a in b.aligns()) + "|")
            lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in b.rows]
            if b.note:
                lines += ["", _md_block(b.note)]
            out.append("\n".join(lines))
        elif isinstance(b, Figure):
            alt = "".join(f" ([{p.suffix[1:].upper()}]({_md_path(p)}))" for p in b.alternates)
            out.append(
                f"{_md_anchor(b.anchor)}![{_md_cell(b.caption)}]({_md_path(b.path)})"
                f"\n\n*{_md_inline(b.caption)}*{alt}"
            )
        elif isinstance(b, Html):
            out.append(
                f"{_md_anchor(b.anchor)}{_md_block(b.markdown)}\n\n*{_md_inline(b.caption)}*"
            )
        elif isinstance(b, Details):
            inner = to_markdown(b.blocks).rstrip("\n")
            summary = _html_inline(b.summary)  # inside an HTML block: HTML, not Markdown
            out.append(f"<details><summary>{summary}</summary>\n\n{inner}\n\n</details>")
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
    "th{background:#f2f2f2;cursor:pointer;user-select:none}\n"
    "th.asc::after{content:' \\25B2'}th.desc::after{content:' \\25BC'}\n"
    "td.r{text-align:right;font-variant-numeric:tabular-nums}\n"
    "td.l{text-align:left}\n"
    ".ttl{font-weight:600;margin-top:1em}\n"
    "input.flt{margin:.2em 0;font-size:.85em;width:18em}\n"
    "figure{margin:1em 0}\n"
    "figure img{max-width:100%;height:auto;border:1px solid #eee}\n"
    ".zoom{border:1px solid #eee;overflow:hidden;cursor:grab}\n"
    ".zoom svg{width:100%;height:auto;display:block}\n"
    ".pick{font-size:.8em;columns:4;margin:.3em 0}\n"
    ".pick label{display:block;white-space:nowrap}\n"
    "figcaption{font-style:italic;font-size:.9em;color:#444}\n"
    "code{background:#f5f5f5;padding:0 .2em}\n"
    "details{margin:.5em 0}summary{cursor:pointer;font-weight:600}\n"
    ":target{outline:3px solid #fc6}\n"
    "nav ul{columns:2}\n"
)

#: sortable / filterable tables, zoomable figures with per-solver check boxes
_JS = r"""
function num(t){t=t.replace(/\*/g,'').replace('%','').trim();
 if(t==='-'||t==='')return NaN;var x=parseFloat(t);
 return (isNaN(x)||!/^[-+0-9.]/.test(t))?NaN:x;}
document.querySelectorAll('table.data').forEach(function(tb){
 var ths=tb.querySelectorAll('th');
 ths.forEach(function(th,j){th.addEventListener('click',function(){
  var asc=!th.classList.contains('asc');ths.forEach(function(h){h.classList.remove('asc','desc');});
  th.classList.add(asc?'asc':'desc');var body=tb.tBodies[0];var rows=Array.from(body.rows);
  rows.sort(function(a,b){var x=a.cells[j].textContent,y=b.cells[j].textContent;
   var nx=num(x),ny=num(y);var c;
   if(!isNaN(nx)||!isNaN(ny)){if(isNaN(nx))return 1;if(isNaN(ny))return -1;c=nx-ny;}
   else c=x.localeCompare(y);return asc?c:-c;});
  rows.forEach(function(r){body.appendChild(r);});});});});
document.querySelectorAll('input.flt').forEach(function(inp){
 var tb=document.getElementById(inp.dataset.table);
 inp.addEventListener('input',function(){var q=inp.value.toLowerCase();
  Array.from(tb.tBodies[0].rows).forEach(function(r){
   r.style.display=r.textContent.toLowerCase().indexOf(q)>=0?'':'none';});});});
document.querySelectorAll('figure.ia').forEach(function(fg){
 var svg=fg.querySelector('svg');var vb=svg.viewBox.baseVal;var v0=[vb.x,vb.y,vb.width,vb.height];
 function set(v){svg.setAttribute('viewBox',v.join(' '));}
 svg.addEventListener('wheel',function(e){e.preventDefault();var r=svg.getBoundingClientRect();
  var b=svg.viewBox.baseVal;var f=e.deltaY<0?0.8:1.25;
  var px=b.x+(e.clientX-r.left)/r.width*b.width,py=b.y+(e.clientY-r.top)/r.height*b.height;
  set([px-(px-b.x)*f,py-(py-b.y)*f,b.width*f,b.height*f]);},{passive:false});
 var drag=null;svg.addEventListener('mousedown',function(e){drag=[e.clientX,e.clientY];});
 window.addEventListener('mouseup',function(){drag=null;});
 svg.addEventListener('mousemove',function(e){if(!drag)return;var r=svg.getBoundingClientRect();
  var b=svg.viewBox.baseVal;var dx=(e.clientX-drag[0])/r.width*b.width,
  dy=(e.clientY-drag[1])/r.height*b.height;drag=[e.clientX,e.clientY];
  set([b.x-dx,b.y-dy,b.width,b.height]);});
 svg.addEventListener('dblclick',function(){set(v0);});
 fg.querySelectorAll('input[data-solver]').forEach(function(cb){cb.addEventListener('change',
  function(){fg.querySelectorAll('[data-solver="'+cb.dataset.solver+'"]').forEach(function(g){
   if(g!==cb)g.style.display=cb.checked?'':'none';});});});
 fg.querySelectorAll('button[data-all]').forEach(function(bt){bt.addEventListener('click',
  function(){var on=bt.dataset.all==='1';fg.querySelectorAll('input[data-solver]').forEach(
   function(cb){if(cb.checked!==on){cb.checked=on;cb.dispatchEvent(new Event('change'));}});});});
});
"""

_MIME = {".png": "image/png", ".gif": "image/gif", ".svg": "image/svg+xml", ".jpg": "image/jpeg"}


def _inline(text: str) -> str:
    """Inline markup as HTML (``_html_inline``)."""
    return _html_inline(text)


def _data_uri(path: Path) -> str:
    mime = _MIME.get(path.suffix.lower())
    if mime is None:
        raise ReportError(f"cannot embed {path}: unknown image type {path.suffix!r}")
    return f"data:{mime};base64," + base64.b64encode(path.read_bytes()).decode("ascii")


#: the SVG group id of a solver's artists (``bench.report.figures.GID_PREFIX``)
_SOLVER_ID = re.compile(r'id="solver:([^"]+)"')


def _inline_svg(path: Path) -> str:
    """An SVG file's ``<svg>`` element for inlining: no XML prolog, metadata or namespace
    URIs (HTML's parser knows SVG and xlink without them), no fixed size, each solver's
    group marked ``data-solver``."""
    text = path.read_text()
    text = text[text.index("<svg") :]
    text = re.sub(r"<metadata>.*?</metadata>", "", text, count=1, flags=re.S)
    head, rest = text.split(">", 1)
    head = re.sub(r'\s(width|height|xmlns(:\w+)?)="[^"]*"', "", head)
    return _SOLVER_ID.sub(r'data-solver="\1"', head + ">" + rest)


def _figure_html(b: Figure, base: Path) -> str:
    anchor = f' id="{_attr(b.anchor)}"' if b.anchor else ""
    cap = f"<figcaption>{_inline(b.caption)}</figcaption>"
    svg = next((p for p in b.alternates if p.suffix.lower() == ".svg"), None)
    if not b.solvers or svg is None:
        return (
            f'<figure{anchor}><img alt="{_attr(b.caption)}" '
            f'src="{_data_uri(base / b.path)}">{cap}</figure>'
        )
    boxes = "".join(
        f'<label><input type="checkbox" checked data-solver="{_attr(n)}"> {html.escape(n)}</label>'
        for n in b.solvers
    )
    return (
        f'<figure class="ia"{anchor}><div class="zoom">{_inline_svg(base / svg)}</div>'
        f"{cap}<div>Solvers shown (wheel: zoom, drag: pan, double-click: reset) "
        '<button data-all="1">all</button> <button data-all="0">none</button></div>'
        f'<div class="pick">{boxes}</div></figure>'
    )


def _body(blocks: Sequence[Block], base: Path, counter: list[int]) -> list[str]:
    body: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            body.append(f'<h{b.level} id="{b.anchor}">{_inline(b.text)}</h{b.level}>')
        elif isinstance(b, Para):
            body.append(f"<p>{_inline(b.text)}</p>")
        elif isinstance(b, Bullets):
            body.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in b.items) + "</ul>")
        elif isinstance(b, Table):
            counter[0] += 1
            tid = _attr(b.anchor or f"table-{counter[0]}")
            al = b.aligns()
            head = "".join(f"<th>{_inline(h)}</th>" for h in b.header)
            rows = "".join(
                "<tr>"
                + "".join(f'<td class="{a}">{_inline(c)}</td>' for a, c in zip(al, row))
                + "</tr>"
                for row in b.rows
            )
            flt = (
                f'<input class="flt" data-table="{tid}" placeholder="filter rows">'
                if len(b.rows) > 5
                else ""
            )
            note = f"<p>{_inline(b.note)}</p>" if b.note else ""
            body.append(
                f'<div class="ttl">{_inline(b.title)}</div>{flt}<table class="data" id="{tid}">'
                f"<thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>{note}"
            )
        elif isinstance(b, Figure):
            body.append(_figure_html(b, base))
        elif isinstance(b, Html):
            anchor = f' id="{_attr(b.anchor)}"' if b.anchor else ""
            body.append(
                f"<figure{anchor}>{b.fragment}<figcaption>{_inline(b.caption)}</figcaption></figure>"
            )
        elif isinstance(b, Details):
            inner = "\n".join(_body(b.blocks, base, counter))
            body.append(f"<details><summary>{_inline(b.summary)}</summary>\n{inner}</details>")
    return body


def to_html(blocks: Sequence[Block], title: str, base: Path) -> str:
    """The whole page; images (``Figure.path`` relative to ``base``) are embedded."""
    heads = [b for b in blocks if isinstance(b, Heading) and b.level == 2]
    toc = "".join(f'<li><a href="#{h.anchor}">{_inline(h.text)}</a></li>' for h in heads)
    body = _body(blocks, base, [0])
    return (
        f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{_attr(title)}</title>"
        f"<style>{_CSS}</style></head><body>\n<nav><ul>{toc}</ul></nav>\n"
        + "\n".join(body)
        + f"\n<script>{_JS}</script>\n</body></html>\n"
    )
