"""HTML pieces of the report page: the inline style sheet, escaping, numbers, tables and images."""

from __future__ import annotations

import html

from generator.numbers import format_number

CSS = """
body{font:14px/1.4 system-ui,-apple-system,Segoe UI,Helvetica,Arial,sans-serif;margin:0;color:#222;background:#fafafa}
header{background:#263238;color:#fff;padding:12px 20px}
header h1{margin:0;font-size:22px} header p{margin:4px 0 0;color:#cfd8dc}
nav{position:sticky;top:0;background:#37474f;padding:6px 20px;z-index:2}
nav a{color:#fff;margin-right:16px;text-decoration:none;font-weight:600}
main{padding:0 20px 40px}
section{margin-top:24px} h2{border-bottom:2px solid #90a4ae;padding-bottom:2px}
h3{margin:18px 0 6px} h4{margin:10px 0 4px;font-size:13px;color:#455a64}
table{border-collapse:collapse;margin:6px 0 12px;font-size:12px;background:#fff}
th,td{border:1px solid #cfd8dc;padding:2px 6px;text-align:left;vertical-align:top}
th{background:#eceff1} td.n{text-align:right;font-variant-numeric:tabular-nums}
.scroll{max-height:480px;overflow:auto;display:inline-block;max-width:100%}
.grid{display:flex;flex-wrap:wrap;gap:6px}
figure{margin:0;background:#fff;border:1px solid #cfd8dc;padding:3px;width:min-content}
figure img{display:block}
figcaption{font-size:10px;color:#455a64;overflow-wrap:anywhere;margin-top:2px}
.small figcaption{font-size:9px}
.bar{display:block;height:10px;margin-top:2px}
.ticks{display:flex;justify-content:space-between;font-size:9px;color:#222;gap:2px}
.cam{border-top:1px solid #cfd8dc;padding-top:6px;margin-top:8px}
.swatch{display:inline-block;width:10px;height:10px;margin:0 3px 0 10px;border:1px solid #888;vertical-align:middle}
.warn{background:#ffe0b2;border:1px solid #fb8c00;padding:6px 10px}
.muted{color:#607d8b;font-size:12px}
"""


def esc(value) -> str:
    return html.escape(str(value), quote=True)


def num(value, digits: int = 4) -> str:
    """A number on the page: ``digits`` significant digits; lists as ``[a, b]``; None as ``None``."""
    return format_number(value, digits)


def html_table(header: list[str], rows: list[list[str]], raw: bool = False, cls: str = "") -> str:
    """rows are cell texts (escaped here) or, with ``raw``, ready HTML cells."""
    head = "".join(f"<th>{esc(h)}</th>" for h in header)
    body = "".join("<tr>" + ("".join(r) if raw else "".join(f"<td>{esc(c)}</td>" for c in r)) + "</tr>"
                   for r in rows)
    table = f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"
    return f'<div class="{cls}">{table}</div>' if cls else table


def img_tag(src: str, meta: dict, alt: str, title: str | None = None) -> str:
    t = f' title="{esc(title)}"' if title else ""
    return f'<img src="{esc(src)}" width="{meta["width"]}" height="{meta["height"]}" alt="{esc(alt)}"{t}>'


def rel_link(rel: str) -> str:
    return "../" + rel


__all__ = ["CSS", "esc", "num", "html_table", "img_tag", "rel_link"]
