"""The report as a list of blocks (headings, text, tables, figures, videos, bullets) and its two renderers:
Markdown and a self-contained HTML page. A new kind of block is a dataclass here and a branch in each renderer.
"""

from __future__ import annotations

import base64
import html
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence, Union

#: A pair's status in the matrix and the tables: agrees as expected, differs as expected (a known discrepancy),
#: or not as the tolerance file expects.
STATUS_COLOURS = {"agree": "#d9f2d9", "known": "#ffe9a8", "unexpected": "#ff8f8f"}


# --- the document model: blocks, rendered to Markdown and to HTML ---------------------------------------------
@dataclass
class Heading:
    text: str
    level: int = 2


@dataclass
class Text:
    """A paragraph; ``code``, **bold** and *italic* spans in Markdown syntax."""

    text: str


@dataclass
class Table:
    """A table of plain-text cells (a line break in a cell is a new line in HTML, a space in Markdown)."""

    head: list[str]
    rows: list[list[str]]
    colours: list[list[str | None]] | None = None  # per cell, for HTML
    row_headers: bool = False  # the first column names the row
    numeric: Sequence[int] = ()  # the columns of numbers: never broken across lines
    css: str = ""  # a class of the HTML table (e.g. "matrix": compact)


@dataclass
class Figure:
    path: Path  # a PNG inside the report folder
    alt: str


@dataclass
class Video:
    """A video inside the report folder: embedded in the HTML (a data URI) and linked, with a still (``poster``,
    a PNG) that Markdown shows as the link."""

    path: Path
    alt: str
    poster: Path | None = None


@dataclass
class Bullets:
    items: list[str]  # inline markup as in Text


Block = Union[Heading, Text, Table, Figure, Video, Bullets]

#: A number a browser could break at its sign or exponent ("1.8e-08", "-0.09"): kept on one line in HTML.
_BREAKABLE_NUMBER = re.compile(r"(?<![\w.])[-−+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?(?:°|%)?(?![\w.])")


def _nowrap_numbers(escaped: str) -> str:
    def wrap(m: re.Match[str]) -> str:
        token = m.group(0)
        return f'<span class="n">{token}</span>' if re.search(r"[-−+e]", token) else token

    return _BREAKABLE_NUMBER.sub(wrap, escaped)


def _inline_html(text: str) -> str:
    out = _nowrap_numbers(html.escape(text, quote=False))
    out = re.sub(r"`([^`]+)`", r"<code>\1</code>", out)
    out = re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", out)
    return re.sub(r"(?<![*\w])\*([^*\s][^*]*)\*(?![*\w])", r"<i>\1</i>", out)


def slug(text: str) -> str:
    """The anchor of a heading (GitHub's rule: lower case, punctuation dropped, spaces to hyphens)."""
    return re.sub(r"[^\w\- ]", "", text.lower()).strip().replace(" ", "-")


def to_markdown(blocks: Sequence[Block], root: Path) -> str:
    """The blocks as Markdown, figures and videos linked relative to ``root``."""
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out += ["#" * b.level + " " + b.text, ""]
        elif isinstance(b, Text):
            out += [b.text, ""]
        elif isinstance(b, Bullets):
            out += [f"- {item}" for item in b.items] + [""]
        elif isinstance(b, Figure):
            out += [f"![{b.alt}]({b.path.relative_to(root).as_posix()})", ""]
        elif isinstance(b, Video):
            link = b.path.relative_to(root).as_posix()
            if b.poster is not None:
                out += [f"[![{b.alt}]({b.poster.relative_to(root).as_posix()})]({link})", ""]
            out += [f"Video: [{link}]({link})", ""]
        elif isinstance(b, Table):
            def line(cells: list[str]) -> str:
                return "| " + " | ".join(c.replace("|", "\\|").replace("\n", " ") for c in cells) + " |"
            out += [line(b.head), "|" + "---|" * len(b.head)] + [line(r) for r in b.rows] + [""]
    return "\n".join(out).rstrip("\n") + "\n"


_VIDEO_TYPES = {".mp4": "video/mp4", ".gif": "image/gif"}

_STYLE = """
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;max-width:1200px;margin:auto;padding:0 12px 2em;
line-height:1.4;color:#222}
h1{font-size:1.6em}h2{border-bottom:1px solid #ccc;padding-bottom:2px;margin-top:1.6em}
.scroll{overflow-x:auto;max-width:100%}
table{border-collapse:collapse;margin:0.5em 0;font-size:88%}
td,th{border:1px solid #bbb;padding:3px 6px;text-align:left;vertical-align:top}
th{background:#f3f3f3}
td.num,.n{white-space:nowrap}
td.num{text-align:right;font-variant-numeric:tabular-nums}
table.compact{font-size:78%}table.compact td,table.compact th{padding:2px 4px}
table.matrix{font-size:72%;line-height:1.25}
table.matrix td,table.matrix th{padding:2px 3px}
table.matrix td{text-align:center;white-space:nowrap}
table.matrix td.unexpected{font-weight:bold;outline:2px solid #b00020;outline-offset:-2px}
table.provenance{width:100%;table-layout:fixed}table.provenance td{overflow-wrap:anywhere}
table.provenance tr>:first-child{width:15em;font-weight:bold}
table.provenance{font-size:80%}
img,video{max-width:100%;display:block;margin:0.3em 0}
code{font-size:92%;background:#f4f4f4;padding:0 2px}
.note{color:#555;font-size:90%}
"""


def _cell_html(cell: str) -> str:
    return "<br>".join(_nowrap_numbers(html.escape(part, quote=False)) for part in cell.split("\n"))


def to_html(blocks: Sequence[Block], *, title: str) -> str:
    """The blocks as one self-contained HTML page (figures and videos embedded as data URIs)."""
    body: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            body.append(f'<h{b.level} id="{html.escape(slug(b.text))}">{_inline_html(b.text)}</h{b.level}>')
        elif isinstance(b, Text):
            body.append(f"<p>{_inline_html(b.text)}</p>")
        elif isinstance(b, Bullets):
            body.append("<ul>" + "".join(f"<li>{_inline_html(i)}</li>" for i in b.items) + "</ul>")
        elif isinstance(b, Figure):
            data = base64.b64encode(b.path.read_bytes()).decode()
            body.append(f'<img alt="{html.escape(b.alt)}" src="data:image/png;base64,{data}">')
        elif isinstance(b, Video):
            kind = _VIDEO_TYPES.get(b.path.suffix.lower(), "application/octet-stream")
            data = base64.b64encode(b.path.read_bytes()).decode()
            name = html.escape(b.path.name)
            if kind.startswith("image/"):  # a GIF plays as an image
                body.append(f'<img alt="{html.escape(b.alt)}" src="data:{kind};base64,{data}">')
            else:
                poster = ""
                if b.poster is not None:
                    poster = f' poster="data:image/png;base64,{base64.b64encode(b.poster.read_bytes()).decode()}"'
                body.append(f'<video controls loop muted playsinline preload="auto"{poster} '
                            f'title="{html.escape(b.alt)}" src="data:{kind};base64,{data}"></video>')
            body.append(f'<p class="note">{_inline_html(b.alt)}. The video is embedded in this page; the same file '
                        f'is <code>figures/{name}</code> beside it.</p>')
        elif isinstance(b, Table):
            cls = f' class="{b.css}"' if b.css else ""
            rows = ["<tr>" + "".join(f"<th>{_cell_html(h)}</th>" for h in b.head) + "</tr>"]
            for i, row in enumerate(b.rows):
                cells = []
                for j, cell in enumerate(row):
                    colour = b.colours[i][j] if b.colours else None
                    style = f' style="background:{colour}"' if colour else ""
                    tag = "th" if b.row_headers and j == 0 else "td"
                    classes = " ".join(c for c in ("num" if j in b.numeric else "",
                                                   _STATUS_CLASS.get(colour or "", "")) if c)
                    klass = f' class="{classes}"' if classes else ""
                    cells.append(f"<{tag}{klass}{style}>{_cell_html(cell)}</{tag}>")
                rows.append("<tr>" + "".join(cells) + "</tr>")
            body.append(f'<div class="scroll"><table{cls}>' + "\n".join(rows) + "</table></div>")
    return (f"<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            f"<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>\n"
            + "\n".join(body) + "\n</body></html>\n")


_STATUS_CLASS = {colour: name for name, colour in STATUS_COLOURS.items()}
