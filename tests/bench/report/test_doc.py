"""bench.report.document: Markdown tables that diff cleanly, HTML that embeds and escapes."""

from __future__ import annotations

import base64
import re
from pathlib import Path

from bench.report.document import (
    Bullets,
    Figure,
    Heading,
    Html,
    Para,
    Table,
    to_html,
    to_markdown,
)


def test_markdown_table_has_title_line_alignment_and_escaped_pipes():
    md = to_markdown([Table("T one", ["a", "b"], [["x|y", "1.0"]], ["l", "r"])])
    lines = md.strip().splitlines()
    assert lines[0] == "**T one**" and lines[1] == ""
    assert lines[2] == "| a | b |" and lines[3] == "|:---|---:|"
    assert lines[4] == "| x\\|y | 1.0 |"


def test_html_escapes_text_and_embeds_images(tmp_path):
    png = tmp_path / "f.png"
    png.write_bytes(b"\x89PNG\r\n\x1a\nfake")
    html = to_html(
        [Heading(2, "A & B"), Para("<script> `code` **bold**"), Figure(Path("f.png"), "cap <1>")],
        "t",
        tmp_path,
    )
    # the page's own script, once; the text's "<script>" escaped
    assert html.count("<script>") == 1 and "&lt;script&gt;" in html
    assert "<code>code</code>" in html and "<b>bold</b>" in html
    assert 'id="a-b"' in html and 'href="#a-b"' in html
    links = to_html(
        [Para("[a](#x) [b](../f.toml) [c](https://x.org/) [d](//x.org)")], "t", tmp_path
    )
    assert '<a href="#x">a</a>' in links and '<a href="../f.toml">b</a>' in links
    assert 'href="https' not in links and 'href="//' not in links
    assert "data:image/png;base64," + base64.b64encode(png.read_bytes()).decode() in html


def test_html_block_is_inlined_in_html_and_named_in_markdown(tmp_path):
    b = Html('<div class="v"><canvas></canvas></div>', "cap **b**", "See report.html.", "v1")
    md = to_markdown([b])
    assert md == '<a id="v1"></a>\n\nSee report.html.\n\n*cap **b***\n'
    page = to_html([b], "t", tmp_path)
    assert '<figure id="v1"><div class="v"><canvas></canvas></div>' in page
    assert "<figcaption>cap <b>b</b></figcaption></figure>" in page


HOSTILE = [
    "[clickme](JavaScript:alert%281%29)",
    '[q](#"onmouseover="alert)',
    "`[c](#x)`",
    "<img src=x onerror=alert(1)>",
    "x\n# heading\n- item\n1. one",
    "&lt;script&gt; ~~s~~ _e_ *e*",
]


def test_text_from_files_is_text_in_html(tmp_path):
    """Links only to anchors and relative files (any case of a scheme refused), none inside
    code, no attribute or tag from the text; ids from names escaped too."""
    blocks = [Para(t) for t in HOSTILE] + [
        Table('t"x', ['h"', "b"], [[t, t] for t in HOSTILE], anchor='a"onclick="x'),
        Heading(2, HOSTILE[0]),
        Bullets(HOSTILE),
    ]
    page = to_html(blocks, "t", tmp_path)
    body = page.split("<script>", 1)[0]
    assert not re.search(r"href=\"(?!#|[a-z0-9_./-])", body, re.I)
    assert "javascript:" not in " ".join(re.findall(r'href="[^"]*"', body)).lower()
    assert "<img" not in body and 'onmouseover="' not in body and 'onclick="' not in body
    assert "<code>[c](#x)</code>" in body
    assert "&amp;lt;script&amp;gt;" in body


def test_text_from_files_is_text_in_markdown():
    """Each hostile text in report.md: one line (no heading, list or rule of its own), no
    unescaped tag, link, emphasis or entity; code spans keep what they hold."""
    for t in HOSTILE:
        for block in (Para(t), Heading(2, t), Bullets([t]), Table("T", ["a"], [[t]])):
            md = to_markdown([block])
            mine = md.strip().splitlines()[-1] if isinstance(block, Table) else md.strip()
            assert "\n" not in mine, (t, md)
            text = mine.removeprefix("## ").removeprefix("- ").strip("| ")
            if text.startswith("`"):
                assert text == "`[c](#x)`"
                continue
            assert not re.search(r"(?<!\\)[<\[\]`*&~#]|^[-+>=]|^\d+[.)]", text), (t, md)
            assert not re.search(r"(?<![A-Za-z0-9\\])_", text), (t, md)
