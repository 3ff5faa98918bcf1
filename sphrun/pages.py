"""Markdown and HTML pieces of the reports: tables, self-contained pages, links.

The run reports (:mod:`sphrun.report`), the sweep reports
(:mod:`sphrun.sweep_report`) and the validation summary
(:mod:`sphrun.validation`) build their documents from these: a table in
Markdown (:func:`md_table`) or HTML (:func:`html_table`), an HTML page with the
shared style (:func:`html_page`), images inlined as data URIs
(:func:`data_uri`), so one ``.html`` file holds everything, and links relative
to the document's folder where possible (:func:`link`).
"""

from __future__ import annotations

import base64
import html
from pathlib import Path
from typing import Callable, Optional, Sequence

#: the style every HTML report shares; each adds its own rules after it
CSS = ("body{font-family:sans-serif;max-width:1250px;margin:2em auto;padding:0 1em}"
       "table{border-collapse:collapse}td,th{border:1px solid #bbb;padding:3px 8px;text-align:right}"
       "th{background:#eee}img{max-width:100%}")

_MIME = {".png": "image/png", ".gif": "image/gif"}


def md_table(cols: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    """A Markdown table as lines: the header, the rule and one line per row (``|`` escaped in
    the header and the cells alike: an unescaped one splits a column and breaks the table)."""
    def cell(c: str) -> str:
        return c.replace("|", "\\|")

    out = ["| " + " | ".join(cell(c) for c in cols) + " |", "|" + "---|" * len(cols)]
    return out + ["| " + " | ".join(cell(c) for c in r) + " |" for r in rows]


def html_table(cols: Sequence[str], rows: Sequence[Sequence[str]],
               markup: Optional[Callable[[int, int, str], str]] = None) -> str:
    """An HTML table, one line per row, cell texts escaped.

    ``markup(i, j, text)`` may wrap the escaped text of row i, column j (a link, a class)."""
    out = ["<table><tr>" + "".join(f"<th>{html.escape(c)}</th>" for c in cols) + "</tr>"]
    for i, r in enumerate(rows):
        cells = (html.escape(c) for c in r)
        if markup is not None:
            cells = (markup(i, j, c) for j, c in enumerate(cells))
        out.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    return "\n".join(out + ["</table>"])


def html_page(title: str, body: list[str], css: str = "") -> str:
    """A self-contained HTML page: the shared style plus ``css``, and the body's pieces one per line."""
    return (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{CSS}{css}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")


def data_uri(path: Path) -> str:
    """An image file (PNG, GIF) as a ``data:`` URI, to inline it in a page."""
    path = Path(path)
    return f"data:{_MIME[path.suffix.lower()]};base64," + base64.b64encode(path.read_bytes()).decode()


def is_under(path: Path, root: Path) -> bool:
    """Does ``path`` lie inside ``root`` (both resolved)?"""
    try:
        Path(path).resolve().relative_to(Path(root).resolve())
        return True
    except ValueError:
        return False


def link(path: Path, root: Path) -> Path:
    """``path`` relative to ``root`` where it lies inside it (a link that survives moving the folder), else as given."""
    path = Path(path)
    return path.resolve().relative_to(Path(root).resolve()) if is_under(path, root) else path
