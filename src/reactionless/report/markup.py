"""HTML building blocks of a report: escaped text, tables, code, embedded images, the page.

Every piece of text that comes from a file (metrics, settings, the scenario, file names) goes
through :func:`esc`; the functions here return strings of finished markup, which the callers
join. Images are embedded as ``data:`` URIs, the style sheet is inline, and the page's
Content-Security-Policy forbids everything else (scripts, fonts, any network request), so a
browser shows the file exactly as written, offline.
"""

from __future__ import annotations

import base64
import html
from collections.abc import Container, Iterable, Sequence

#: What the page may load: inline style and ``data:`` images, nothing else.
CONTENT_SECURITY_POLICY = "default-src 'none'; img-src data:; style-src 'unsafe-inline'"

STYLE = """
:root { --fg: #1d232a; --muted: #5b6570; --line: #d5dbe1; --panel: #f5f7f9;
        --ok: #17703a; --ok-bg: #e3f4e8; --bad: #a4161a; --bad-bg: #fbe4e4; }
* { box-sizing: border-box; }
body { margin: 0; color: var(--fg); background: #fff; line-height: 1.45;
       font: 15px/1.45 system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif; }
main { max-width: 1180px; margin: 0 auto; padding: 1.5rem 1.5rem 4rem; }
header { border-bottom: 2px solid var(--fg); margin-bottom: 1.2rem; padding-bottom: .6rem; }
h1 { font-size: 1.6rem; margin: 0 0 .3rem; }
h2 { font-size: 1.25rem; margin: 2.2rem 0 .7rem; border-bottom: 1px solid var(--line);
     padding-bottom: .25rem; }
h3 { font-size: 1.05rem; margin: 1.3rem 0 .5rem; }
p.meta, .muted { color: var(--muted); font-size: .9rem; margin: .15rem 0; }
nav { font-size: .9rem; margin: .6rem 0 0; }
nav a { margin-right: 1rem; color: #1f5fa8; text-decoration: none; }
table { border-collapse: collapse; margin: .4rem 0 1rem; font-size: .9rem; }
th, td { border: 1px solid var(--line); padding: .28rem .6rem; text-align: left;
         vertical-align: top; }
th { background: var(--panel); font-weight: 600; }
td.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
table.kv th { width: 18rem; }
table.wide { width: 100%; }
code, pre { font-family: ui-monospace, "DejaVu Sans Mono", Menlo, Consolas, monospace;
            font-size: .85rem; }
pre { background: var(--panel); border: 1px solid var(--line); border-radius: 4px;
      padding: .7rem .9rem; overflow-x: auto; max-height: 36rem; margin: .4rem 0 1rem; }
.badge { display: inline-block; padding: .05rem .55rem; border-radius: 999px;
         font-size: .82rem; font-weight: 600; white-space: nowrap; }
.badge.ok { color: var(--ok); background: var(--ok-bg); border: 1px solid var(--ok); }
.badge.bad { color: var(--bad); background: var(--bad-bg); border: 1px solid var(--bad); }
.badge.info { color: var(--muted); background: var(--panel); border: 1px solid var(--line); }
.card { border: 1px solid var(--line); border-radius: 6px; padding: .7rem 1rem;
        margin: .8rem 0; }
.card.ok { border-left: 5px solid var(--ok); }
.card.bad { border-left: 5px solid var(--bad); }
.card h3 { margin-top: .1rem; }
.warning { border-left: 5px solid #b7791f; background: #fdf6e3; padding: .5rem .9rem;
           margin: .6rem 0; }
.figures { display: grid; grid-template-columns: repeat(auto-fill, minmax(520px, 1fr));
           gap: 1rem; }
figure { margin: 0; border: 1px solid var(--line); border-radius: 4px; padding: .5rem;
         background: #fff; break-inside: avoid; }
figure.full { grid-column: 1 / -1; }
figure img { display: block; max-width: 100%; height: auto; margin: 0 auto; }
figcaption { color: var(--muted); font-size: .85rem; margin-top: .35rem; text-align: center; }
details { margin: .4rem 0; }
summary { cursor: pointer; font-weight: 600; }
ul.checks { list-style: none; padding-left: 0; margin: .3rem 0; }
ul.checks > li { margin: .35rem 0; }
.mark { display: inline-block; width: 1.3rem; font-weight: 700; }
.mark.ok { color: var(--ok); }
.mark.bad { color: var(--bad); }
.numbers { color: var(--muted); font-size: .85rem; margin-left: 1.3rem; }
@media print { .figures { display: block; } figure { margin-bottom: 1rem; } }
"""


def esc(value) -> str:
    """Return ``str(value)`` escaped for HTML text and attribute values."""
    return html.escape(str(value), quote=True)


def tag(name: str, content: str = "", **attrs) -> str:
    """Wrap finished markup ``content`` in ``<name ...>``; attribute values are escaped.

    ``class_`` gives the ``class`` attribute; None-valued attributes are left out.
    """
    parts = [name, *(f'{key.rstrip("_").replace("_", "-")}="{esc(value)}"'
                     for key, value in attrs.items() if value is not None)]
    return f"<{' '.join(parts)}>{content}</{name}>"


def data_uri(data: bytes, mime: str) -> str:
    """Return ``data`` as a base64 ``data:`` URI of type ``mime``."""
    return f"data:{mime};base64,{base64.b64encode(data).decode('ascii')}"


def image(data: bytes, mime: str, *, alt: str, caption: str, full: bool = False) -> str:
    """A ``<figure>`` with the embedded image and its caption (``full``: span the grid)."""
    img = f'<img src="{data_uri(data, mime)}" alt="{esc(alt)}" loading="eager">'
    return tag("figure", img + tag("figcaption", esc(caption)), class_="full" if full else None)


def code_block(text: str, *, language: str | None = None) -> str:
    """A ``<pre><code>`` block of ``text``, escaped."""
    cls = f"language-{language}" if language else None
    return tag("pre", tag("code", esc(text), class_=cls))


def badge(text: str, kind: str) -> str:
    """A small coloured label; ``kind`` is ``ok``, ``bad`` or ``info``."""
    return tag("span", esc(text), class_=f"badge {kind}")


def key_value_table(rows: Iterable[tuple[str, str]], *, raw_values: bool = False) -> str:
    """A two-column table of (name, value) rows; values are escaped unless ``raw_values``."""
    body = "".join(
        tag("tr", tag("th", esc(k), scope="row") + tag("td", v if raw_values else esc(v)))
        for k, v in rows
    )
    return tag("table", tag("tbody", body), class_="kv")


def table(header: Sequence[str], rows: Iterable[Sequence[str]], *,
          numeric: Container[int] = (), class_: str | None = None) -> str:
    """A table with a header row; the first cell of each row is its heading.

    Cells of the columns in ``numeric`` are right-aligned. Every cell is escaped.
    """
    head = tag("tr", "".join(tag("th", esc(h), scope="col") for h in header))
    body = [tag("tr", "".join(
        tag("th", esc(cell), scope="row") if j == 0
        else tag("td", esc(cell), class_="num" if j in numeric else None)
        for j, cell in enumerate(row))) for row in rows]
    return tag("table", tag("thead", head) + tag("tbody", "".join(body)), class_=class_)


def section(anchor: str, title: str, content: str) -> str:
    """A ``<section>`` with an ``<h2>`` heading that the page's navigation links to."""
    return tag("section", tag("h2", esc(title)) + content, id=anchor)


def page(title: str, subtitle_lines: Sequence[str], sections: Sequence[tuple[str, str, str]]
         ) -> str:
    """The whole HTML document.

    Parameters
    ----------
    title : str
        Page title and main heading (escaped here).
    subtitle_lines : sequence of str
        Finished markup, one line each under the heading.
    sections : sequence of (anchor, title, content)
        The sections in order; ``content`` is finished markup.
    """
    nav = tag("nav", "".join(tag("a", esc(t), href=f"#{a}") for a, t, _ in sections))
    header = tag("header", tag("h1", esc(title))
                 + "".join(tag("p", line, class_="meta") for line in subtitle_lines) + nav)
    body = header + "".join(section(a, t, c) for a, t, c in sections)
    return (
        "<!DOCTYPE html>\n"
        '<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        f'<meta http-equiv="Content-Security-Policy" content="{esc(CONTENT_SECURITY_POLICY)}">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<title>{esc(title)}</title>\n<style>{STYLE}</style>\n</head>\n"
        f"<body>\n<main>\n{body}\n</main>\n</body>\n</html>\n"
    )
