"""``index.html``: one self-contained page of an output folder (its tables, every figure embedded).

The page needs no server and no network: figures are embedded as data URIs, the markdown
summaries mascot writes are rendered by a small converter for the subset they use (headings,
paragraphs, lists, tables, inline code, bold, links), and the settings and versions that produced
the folder close the page.
"""

from __future__ import annotations

import base64
import html
import platform
import re
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from ._version import __version__

__all__ = ["markdown_html", "write_index", "html_table"]

FIGURE_TYPES = {".png": "image/png", ".svg": "image/svg+xml"}
_STYLE = """
body { font-family: system-ui, sans-serif; max-width: 72rem; margin: 2rem auto; padding: 0 1rem; color: #222; }
table { border-collapse: collapse; margin: 0.8rem 0; font-size: 0.85rem; }
th, td { border: 1px solid #ccc; padding: 0.2rem 0.5rem; text-align: right; }
th:first-child, td:first-child { text-align: left; }
code { background: #f3f3f3; padding: 0 0.2rem; }
figure { margin: 1rem 0; } figure img { max-width: 100%; border: 1px solid #eee; }
figcaption { font-size: 0.8rem; color: #555; }
section { border-top: 2px solid #ddd; margin-top: 2rem; }
"""


def _inline(text: str) -> str:
    """Escape, then render `code`, **bold** and [text](target) (targets become plain text)."""
    parts = re.split(r"(`[^`]*`)", text)
    out = []
    for part in parts:
        if part.startswith("`") and part.endswith("`") and len(part) >= 2:
            out.append(f"<code>{html.escape(part[1:-1])}</code>")
            continue
        part = html.escape(part.replace("\\|", "|"))
        part = re.sub(r"\*\*(.+?)\*\*", r"<strong>\1</strong>", part)
        # Links in the summaries point at files of the folder; their figures are embedded below.
        part = re.sub(r"\[([^\]]+)\]\(([^)]+)\)", r"\1", part)
        out.append(part)
    return "".join(out)


def _cells(line: str) -> list[str]:
    body = line.strip()
    body = body[1:] if body.startswith("|") else body
    body = body[:-1] if body.endswith("|") and not body.endswith("\\|") else body
    return [c.strip() for c in re.split(r"(?<!\\)\|", body)]


def markdown_html(text: str) -> str:
    """HTML of the markdown subset mascot's summaries use."""
    lines = text.splitlines()
    out: list[str] = []
    paragraph: list[str] = []

    def flush() -> None:
        if paragraph:
            out.append("<p>" + _inline(" ".join(paragraph)) + "</p>")
            paragraph.clear()

    k = 0
    while k < len(lines):
        line = lines[k]
        stripped = line.strip()
        heading = re.match(r"^(#{1,6})\s+(.*)$", stripped)
        if heading:
            flush()
            level = len(heading.group(1))
            out.append(f"<h{level}>{_inline(heading.group(2))}</h{level}>")
        elif stripped.startswith("|"):
            flush()
            rows = []
            while k < len(lines) and lines[k].strip().startswith("|"):
                rows.append(lines[k])
                k += 1
            k -= 1
            header, body = rows[0], rows[1:]
            if body and re.fullmatch(r"\|?[\s:|-]+\|?", body[0].strip()):
                body = body[1:]
            table = ["<table><thead><tr>" + "".join(f"<th>{_inline(c)}</th>" for c in _cells(header)) + "</tr></thead>"]
            table += ["<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in _cells(row)) + "</tr>" for row in body]
            out.append("\n".join(table) + "</table>")
        elif re.match(r"^[-*]\s+", stripped):
            flush()
            items = []
            while k < len(lines) and re.match(r"^\s*[-*]\s+", lines[k]):
                item = re.sub(r"^\s*[-*]\s+", "", lines[k])
                k += 1
                while k < len(lines) and lines[k].startswith("  ") and not re.match(r"^\s*[-*]\s+", lines[k]):
                    item += " " + lines[k].strip()
                    k += 1
                items.append(f"<li>{_inline(item)}</li>")
            k -= 1
            out.append("<ul>" + "".join(items) + "</ul>")
        elif not stripped:
            flush()
        else:
            paragraph.append(stripped)
        k += 1
    flush()
    return "\n".join(out)


def html_table(caption: str, rows: Sequence[tuple[str, object]]) -> str:
    """A two-column table (name, value) for ``_repr_html_``."""
    body = "".join(f"<tr><th style='text-align:left'>{html.escape(str(k))}</th><td style='text-align:left'>"
                   f"{html.escape(str(v))}</td></tr>" for k, v in rows)  # fmt: skip
    return f"<table><caption>{html.escape(caption)}</caption>{body}</table>"


def _settings_line(table: dict) -> str:
    """``type: key value, ...`` of a settings table."""
    if isinstance(table, list):
        return "; ".join(_settings_line(t) for t in table)
    items = [f"{k} {v}" for k, v in table.items() if k != "type"]
    return f"{table.get('type', '')}: " + ", ".join(items) if "type" in table else ", ".join(items)


def _figure(path: Path, root: Path) -> str:
    data = base64.b64encode(path.read_bytes()).decode("ascii")
    name = html.escape(str(path.relative_to(root)))
    return (f'<figure><img alt="{name}" src="data:{FIGURE_TYPES[path.suffix]};base64,{data}">'
            f"<figcaption>{name}</figcaption></figure>")  # fmt: skip


def write_index(out, title: str, sections: list[tuple[str, Path]], settings: dict | None = None) -> Path:
    """Write ``out/index.html``: each (markdown, folder) section with the figures of its folder, then
    any other figure under ``out``, then the settings and versions. Returns the path."""
    out = Path(out)
    figures = sorted(p for p in out.rglob("*") if p.suffix in FIGURE_TYPES and p.is_file())
    shown: set[Path] = set()
    body = [f"<h1>{html.escape(title)}</h1>"]
    for text, folder in sections:
        part = [markdown_html(text)]
        for path in figures:
            if path.parent == Path(folder) and path not in shown:
                part.append(_figure(path, out))
                shown.add(path)
        body.append("<section>" + "\n".join(part) + "</section>")
    rest = [p for p in figures if p not in shown]
    if rest:
        body.append("<section><h2>Other figures</h2>" + "".join(_figure(p, out) for p in rest) + "</section>")
    import numpy
    import scipy

    facts = {
        "mascot": __version__,
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "command": " ".join(["mascot", *sys.argv[1:]]) if sys.argv and "mascot" in sys.argv[0] else "(from Python)",
        "written": time.strftime("%Y-%m-%d %H:%M:%S %Z"),
        **(settings or {}),
    }
    rows = "".join(f"<tr><td>{html.escape(str(k))}</td><td>{html.escape(str(v))}</td></tr>" for k, v in facts.items())
    body.append(f"<section><h2>Settings and versions</h2><table>{rows}</table></section>")
    page = (f"<!DOCTYPE html>\n<html lang='en'><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{_STYLE}</style></head><body>\n" + "\n".join(body) + "\n</body></html>\n")  # fmt: skip
    path = out / "index.html"
    path.write_text(page)
    return path
