"""Shared report writing: one document model -> a self-contained report.html and a report.md.

HTML: images as base64 data URIs, SVGs inline, one inline <style>, no
external scripts, fonts or stylesheets: it opens offline and makes no
network requests. Markdown: the same text and tables, images as sibling
PNG/SVG files in the same folder. Every file is written atomically.
"""

from __future__ import annotations

import base64
import html
import io
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..atomic import atomic_write_bytes, atomic_write_text
from ..plot_warnings import quiet_glyphs

__all__ = ["Report", "figure_png", "fmt"]

_CSS = """
body { font-family: sans-serif; margin: 1.5em auto; max-width: 1200px; color: #222; }
h1 { font-size: 1.6em; } h2 { font-size: 1.25em; margin-top: 1.6em; border-bottom: 1px solid #ccc; }
table { border-collapse: collapse; font-size: 0.85em; margin: 0.6em 0; }
th, td { border: 1px solid #ccc; padding: 2px 6px; text-align: right; }
th { background: #f0f0f0; } td.t, th.t { text-align: left; }
img { max-width: 100%; border: 1px solid #eee; }
.svg { display: inline-block; width: 380px; margin: 4px; border: 1px solid #eee; vertical-align: top; }
.svg svg { width: 100%; height: auto; }
.pass { color: #070; } .fail { color: #a00; }
iframe { width: 100%; height: 520px; border: 1px solid #ccc; }
"""


def fmt(v: Any) -> str:
    """A table cell: floats to 4 significant digits, None as '-'."""
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def figure_png(fig: Any, dpi: int = 100) -> bytes:
    """Render a matplotlib figure to PNG bytes and close it."""
    import matplotlib.pyplot as plt

    try:
        buf = io.BytesIO()
        with quiet_glyphs():  # user text (a design name) may lack glyphs in the font
            fig.savefig(buf, format="png", dpi=dpi)
    finally:
        plt.close(fig)
    return buf.getvalue()


@dataclass
class Report:
    """A report under construction: blocks in order, then `write(out_dir)`."""

    title: str
    blocks: list[tuple[str, Any]] = field(default_factory=list)
    files: dict[str, bytes] = field(default_factory=dict)  # sibling files of report.md

    def heading(self, text: str) -> None:
        self.blocks.append(("h2", text))

    def para(self, text: str) -> None:
        self.blocks.append(("p", text))

    def table(self, headers: list[str], rows: list[list[Any]], text_cols: int = 1) -> None:
        self.blocks.append(("table", (headers, [[fmt(c) for c in r] for r in rows], text_cols)))

    def image(self, name: str, png: bytes, alt: str) -> None:
        """A PNG image; `name` is its sibling file name for the Markdown report."""
        if not name.endswith(".png"):
            raise ValueError(name)
        self.files[name] = png
        self.blocks.append(("img", (name, alt)))

    def svgs(self, items: list[tuple[str, str]], copy: bool = True) -> None:
        """Inline SVG previews [(file name, svg text)]; Markdown links to the sibling files.

        copy=False: the files already sit in the output folder under these names.
        """
        for name, text in items:
            if copy:
                self.files[name] = text.encode("utf-8")
        self.blocks.append(("svgs", items))

    def raw_html(self, text: str, md: str) -> None:
        """HTML only (e.g. the 3-D viewer); `md` is what the Markdown report says instead."""
        self.blocks.append(("raw", (text, md)))

    # -- rendering
    def to_html(self) -> str:
        out = ["<!DOCTYPE html>", '<html lang="en"><head><meta charset="utf-8">',
               f"<title>{html.escape(self.title)}</title>", f"<style>{_CSS}</style></head><body>",
               f"<h1>{html.escape(self.title)}</h1>"]
        for kind, data in self.blocks:
            if kind == "h2":
                out.append(f"<h2>{html.escape(data)}</h2>")
            elif kind == "p":
                out.append(f"<p>{html.escape(data)}</p>")
            elif kind == "table":
                headers, rows, tc = data
                out.append("<table><thead><tr>" + "".join(
                    f'<th class="t">{html.escape(h)}</th>' if i < tc else f"<th>{html.escape(h)}</th>"
                    for i, h in enumerate(headers)) + "</tr></thead><tbody>")
                for r in rows:
                    out.append("<tr>" + "".join(
                        f'<td class="t">{html.escape(c)}</td>' if i < tc else f"<td>{html.escape(c)}</td>"
                        for i, c in enumerate(r)) + "</tr>")
                out.append("</tbody></table>")
            elif kind == "img":
                name, alt = data
                b64 = base64.b64encode(self.files[name]).decode("ascii")
                out.append(f'<p><img src="data:image/png;base64,{b64}" alt="{html.escape(alt)}" '
                           f'data-name="{html.escape(name)}"></p>')
            elif kind == "svgs":
                out.append("<div>")
                for name, text in data:
                    out.append(f'<div class="svg" data-name="{html.escape(name)}">{_inline_svg(text)}'
                               f"<br><small>{html.escape(name)}</small></div>")
                out.append("</div>")
            elif kind == "raw":
                out.append(data[0])
        out.append("</body></html>")
        return "\n".join(out) + "\n"

    def to_markdown(self) -> str:
        out = [f"# {self.title}", ""]
        for kind, data in self.blocks:
            if kind == "h2":
                out += [f"## {data}", ""]
            elif kind == "p":
                out += [data, ""]
            elif kind == "table":
                headers, rows, _ = data
                out.append("| " + " | ".join(_md_cell(h) for h in headers) + " |")
                out.append("|" + "|".join("---" for _ in headers) + "|")
                out += ["| " + " | ".join(_md_cell(c) for c in r) + " |" for r in rows]
                out.append("")
            elif kind == "img":
                name, alt = data
                out += [f"![{alt}]({name})", ""]
            elif kind == "svgs":
                out += [" ".join(f"![{name}]({name})" for name, _ in data), ""]
            elif kind == "raw":
                out += [data[1], ""]
        return "\n".join(out)

    def write(self, out_dir: str | Path) -> list[Path]:
        """report.html, report.md and the sibling image files into out_dir (atomically)."""
        out_dir = Path(out_dir)
        written = [atomic_write_bytes(out_dir / name, data) for name, data in self.files.items()]
        written.append(atomic_write_text(out_dir / "report.md", self.to_markdown()))
        written.append(atomic_write_text(out_dir / "report.html", self.to_html()))
        return written


def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


_PROLOG = re.compile(r"^\s*(<\?xml[^>]*\?>\s*)?(<!DOCTYPE[^>]*>\s*)?", re.S)


def _inline_svg(text: str) -> str:
    """An SVG document as inline markup: no XML prolog or doctype; no external references."""
    body = _PROLOG.sub("", text)
    # a fixed-size SVG scales to its box only with a viewBox: derive it from width/height
    head = re.match(r"\s*<svg\b[^>]*>", body, re.S)
    if head and "viewBox" not in head.group(0):
        w = re.search(r'\swidth="([0-9.]+)(px)?"', head.group(0))
        h = re.search(r'\sheight="([0-9.]+)(px)?"', head.group(0))
        if w and h:
            tag = head.group(0)
            tag = tag.replace(w.group(0), "", 1).replace(h.group(0), "", 1)
            tag = tag[:4] + f' viewBox="0 0 {w.group(1)} {h.group(1)}"' + tag[4:]
            body = tag + body[head.end():]
    # an inline SVG must not fetch anything: drop external hrefs (keep #fragment links)
    return re.sub(r'(xlink:href|href)="(?!#)[^"]*"', r'\1="#"', body)
