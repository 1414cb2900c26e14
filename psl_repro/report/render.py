"""The report's renderer: blocks (headings, paragraphs, lists, tables, figures) written as
Markdown and as one HTML file with the figures embedded (no markdown library)."""

from __future__ import annotations

import base64
import html
import math
import re
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import pandas as pd

from psl_repro import atomic


class Doc:
    """Blocks rendered to both Markdown and HTML (no markdown library)."""

    def __init__(self):
        self.blocks: list[tuple] = []

    def h(self, level: int, text: str):
        self.blocks.append(("h", level, text))

    def p(self, text: str):
        self.blocks.append(("p", text))

    def ul(self, items):
        self.blocks.append(("ul", list(items)))

    def table(self, df: pd.DataFrame, index: bool = False):
        self.blocks.append(("table", df.reset_index() if index else df))

    def img(self, path: Path | None, caption: str, error: str = ""):
        self.blocks.append(("img", path, caption, error))

    def markdown(self, base: Path) -> str:
        out = []
        for b in self.blocks:
            if b[0] == "h":
                out.append("#" * b[1] + " " + b[2])
            elif b[0] == "p":
                out.append(b[1])
            elif b[0] == "ul":
                out.append("\n".join(f"- {x}" for x in b[1]))
            elif b[0] == "table":
                out.append(_md_table(b[1]))
            elif b[0] == "img":
                _, path, caption, error = b
                if path is None:
                    out.append(f"**{caption}** — not drawn: {error}")
                else:
                    out.append(f"![{caption}]({path.relative_to(base).as_posix() if path.is_relative_to(base) else path})\n\n*{caption}*")
        return "\n\n".join(out) + "\n"

    def html(self, title: str) -> str:
        e = html.escape
        out = [f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{e(title)}</title><style>"
               "body{font-family:sans-serif;max-width:1200px;margin:2em auto;line-height:1.4}"
               "table{border-collapse:collapse;margin:0.5em 0}td,th{border:1px solid #bbb;padding:2px 8px;"
               "text-align:right}th{background:#eee}img{max-width:100%}figcaption{font-style:italic}"
               ".missing{color:#9b1c1c}</style></head><body>"]
        for b in self.blocks:
            if b[0] == "h":
                out.append(f"<h{b[1]}>{e(b[2])}</h{b[1]}>")
            elif b[0] == "p":
                out.append(f"<p>{_inline(b[1])}</p>")
            elif b[0] == "ul":
                out.append("<ul>" + "".join(f"<li>{_inline(x)}</li>" for x in b[1]) + "</ul>")
            elif b[0] == "table":
                df = b[1]
                head = "".join(f"<th>{e(str(c))}</th>" for c in df.columns)
                rows = "".join("<tr>" + "".join(f"<td>{e(_cell(v))}</td>" for v in r) + "</tr>"
                               for r in df.itertuples(index=False))
                out.append(f"<table><tr>{head}</tr>{rows}</table>")
            elif b[0] == "img":
                _, path, caption, error = b
                if path is None:
                    out.append(f"<p class='missing'><b>{e(caption)}</b> — not drawn: {e(error)}</p>")
                else:
                    data = base64.b64encode(path.read_bytes()).decode("ascii")
                    out.append(f"<figure><img alt='{e(caption)}' src='data:image/png;base64,{data}'>"
                               f"<figcaption>{e(caption)}</figcaption></figure>")
        out.append("</body></html>")
        return "\n".join(out)


def _cell(v) -> str:
    if isinstance(v, float):
        return "–" if math.isnan(v) else f"{v:.4g}"
    return "–" if v is None else str(v)


def _md_table(df: pd.DataFrame) -> str:
    cols = [str(c) for c in df.columns]
    lines = ["| " + " | ".join(cols) + " |", "|" + "|".join("---" for _ in cols) + "|"]
    for r in df.itertuples(index=False):
        lines.append("| " + " | ".join(_cell(v).replace("|", "/") for v in r) + " |")
    return "\n".join(lines)


def _inline(text: str) -> str:
    """Markdown **bold** and `code` to HTML, everything else escaped."""
    t = html.escape(text)
    t = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", t)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", t)


# ------------------------------------------------------------------ the report


def write_text(path: Path, text: str) -> Path:
    """The one place a report file is written (the run report's and the sweep report's): whole or
    not at all, through a temporary name (docs/failure.md)."""
    atomic.write_text(Path(path), text)
    return Path(path)
