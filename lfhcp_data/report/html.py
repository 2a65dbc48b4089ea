"""The report page: plain HTML and CSS, no script, no network; every text escaped, every figure an
inline base64 PNG. The helpers return HTML fragments; :func:`page` joins sections into a document.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from dataclasses import dataclass

CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, sans-serif; margin: 0; color: #1d232a; background: #fafbfc; }
header { background: #1f3a4d; color: #fff; padding: 1.2em 2em; }
header h1 { margin: 0 0 .2em 0; font-size: 1.6em; }
header p { margin: 0; opacity: .85; }
nav { padding: .6em 2em; background: #e8eef2; font-size: .9em; }
nav a { margin-right: 1.1em; color: #1f3a4d; }
main { max-width: 1100px; padding: 0 2em 3em 2em; }
section { margin-top: 2em; }
h2 { border-bottom: 2px solid #1f3a4d; padding-bottom: .2em; }
table { border-collapse: collapse; margin: .8em 0; font-size: .9em; background: #fff; }
th, td { border: 1px solid #cfd8de; padding: .25em .6em; text-align: left; vertical-align: top; }
th { background: #eef3f6; }
td.num { text-align: right; font-variant-numeric: tabular-nums; }
tr.rule td { border-top: 2px solid #1f3a4d; }
figure { margin: 1em 0; }
figure img { max-width: 100%; height: auto; border: 1px solid #dde3e8; background: #fff; }
figcaption { font-size: .9em; color: #4a5560; max-width: 900px; }
pre { background: #fff; border: 1px solid #dde3e8; padding: .8em; overflow-x: auto; font-size: .8em; }
.missing { color: #8a5a00; background: #fff6e0; padding: .4em .8em; border-left: 4px solid #e0a800; }
.headline { font-size: 1.25em; }
code { font-size: .95em; }
"""


CSP = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"
"""The page may load nothing: images only from its own data URIs, styles only inline."""


@dataclass(frozen=True)
class Section:
    """One part of the report: an anchor id, a title and its HTML body (built with this module)."""

    anchor: str
    title: str
    body: str


def text(value: object) -> str:
    """Any value as escaped HTML text."""
    return html.escape(str(value), quote=True)


def paragraph(value: object, css_class: str | None = None) -> str:
    """A paragraph of escaped text."""
    attr = f' class="{text(css_class)}"' if css_class else ""
    return f"<p{attr}>{text(value)}</p>"


def missing(what: str) -> str:
    """A visible note that a part of the report has no data, and why."""
    return f'<p class="missing">{text(what)}</p>'


def figure(png: bytes, caption: str, alt: str) -> str:
    """A PNG embedded as a data URI, with its caption."""
    data = base64.b64encode(png).decode("ascii")
    return f'<figure><img src="data:image/png;base64,{data}" alt="{text(alt)}"><figcaption>{text(caption)}</figcaption></figure>'


def table(
    header: Sequence[str],
    rows: Sequence[Sequence[object]],
    numeric: Sequence[int] = (),
    rules: Sequence[int] = (),
) -> str:
    """A table of escaped cells; columns ``numeric`` right-aligned, a rule above each row index in ``rules``."""
    head = "".join(f"<th>{text(h)}</th>" for h in header)
    body = []
    for i, row in enumerate(rows):
        cells = "".join(
            f'<td class="num">{text(c)}</td>' if j in numeric else f"<td>{text(c)}</td>"
            for j, c in enumerate(row)
        )
        body.append(f'<tr class="rule">{cells}</tr>' if i in rules else f"<tr>{cells}</tr>")
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def preformatted(value: str) -> str:
    """A block of escaped monospace text (configuration, JSON)."""
    return f"<pre>{text(value)}</pre>"


def details(summary: str, body: str) -> str:
    """A collapsible block (``<details>``, no script needed) around an HTML body."""
    return f"<details><summary>{text(summary)}</summary>{body}</details>"


def page(title: str, subtitle: str, sections: Sequence[Section]) -> str:
    """The whole document: header, a contents bar linking every section, then the sections."""
    nav = "".join(f'<a href="#{text(s.anchor)}">{text(s.title)}</a>' for s in sections)
    parts = "".join(
        f'<section id="{text(s.anchor)}"><h2>{text(s.title)}</h2>{s.body}</section>' for s in sections
    )
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        '<meta name="viewport" content="width=device-width, initial-scale=1">'
        f'<meta http-equiv="Content-Security-Policy" content="{CSP}">'
        f"<title>{text(title)}</title><style>{CSS}</style></head>"
        f"<body><header><h1>{text(title)}</h1><p>{text(subtitle)}</p></header><nav>{nav}</nav><main>{parts}</main></body></html>\n"
    )
