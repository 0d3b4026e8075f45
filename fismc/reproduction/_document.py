"""A small document model rendered both as Markdown and as a self-contained HTML page."""

import base64
import html
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Document"]


@dataclass
class Document:
    """Headings, paragraphs, bullet lists, tables and images, in order.

    Examples
    --------
    >>> doc = Document("Report")
    >>> doc.table(["a", "b"], [[1, "|e|"]])
    >>> print(doc.markdown())
    # Report
    <BLANKLINE>
    | a | b |
    |---|---|
    | 1 | \\|e\\| |
    <BLANKLINE>
    >>> '<td class="num">1</td><td>|e|</td>' in doc.html()
    True
    """

    title: str
    parts: list = field(default_factory=list)

    def heading(self, text, level=2):
        self.parts.append(("heading", level, text))

    def paragraph(self, text):
        self.parts.append(("paragraph", text))

    def bullets(self, items):
        self.parts.append(("bullets", list(items)))

    def table(self, header, rows):
        self.parts.append(("table", list(header), [list(map(str, r)) for r in rows]))

    def image(self, path, caption):
        self.parts.append(("image", Path(path), caption))

    def markdown(self, relative_to=None):
        out = [f"# {self.title}", ""]
        for part in self.parts:
            kind = part[0]
            if kind == "heading":
                out += ["#" * part[1] + " " + part[2], ""]
            elif kind == "paragraph":
                out += [part[1], ""]
            elif kind == "bullets":
                out += [f"- {item}" for item in part[1]] + [""]
            elif kind == "table":
                header, rows = part[1], part[2]
                out.append(_markdown_row(header))
                out.append("|" + "|".join("---" for _ in header) + "|")
                out += [_markdown_row(r) for r in rows]
                out.append("")
            elif kind == "image":
                path = part[1] if relative_to is None else part[1].relative_to(relative_to)
                out += [f"![{part[2]}]({path.as_posix()})", ""]
        return "\n".join(out)

    def html(self):
        body = [f"<h1>{html.escape(self.title)}</h1>"]
        for part in self.parts:
            kind = part[0]
            if kind == "heading":
                body.append(f"<h{part[1]}>{html.escape(part[2])}</h{part[1]}>")
            elif kind == "paragraph":
                body.append(f"<p>{_inline(part[1])}</p>")
            elif kind == "bullets":
                body.append("<ul>" + "".join(f"<li>{_inline(i)}</li>" for i in part[1]) + "</ul>")
            elif kind == "table":
                head = "".join(f"<th>{html.escape(h)}</th>" for h in part[1])
                rows = "".join("<tr>" + "".join(_cell(c) for c in r) + "</tr>" for r in part[2])
                body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
            elif kind == "image":
                data = base64.b64encode(part[1].read_bytes()).decode("ascii")
                body.append(
                    f'<figure><img alt="{html.escape(part[2])}" '
                    f'src="data:image/png;base64,{data}"/>'
                    f"<figcaption>{html.escape(part[2])}</figcaption></figure>"
                )
        return _PAGE.format(title=html.escape(self.title), body="\n".join(body))


def _markdown_row(cells):
    """A Markdown table row; a ``|`` inside a cell is escaped so that it stays in the cell."""
    return "| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |"


def _cell(text):
    """A table cell; numbers are right-aligned, text is not."""
    try:
        float(text.replace("%", ""))
        kind = ' class="num"'
    except ValueError:
        kind = ""
    return f"<td{kind}>{_inline(text)}</td>"


def _inline(text):
    """Escape, then render Markdown's **bold** and `code` spans."""
    out = html.escape(text)
    for mark, tag in (("**", "strong"), ("`", "code")):
        pieces = out.split(mark)
        out = (
            "".join(p if i % 2 == 0 else f"<{tag}>{p}</{tag}>" for i, p in enumerate(pieces))
            if len(pieces) % 2 == 1
            else out
        )
    return out


_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ font-family: system-ui, sans-serif; max-width: 60rem; margin: 2rem auto;
       padding: 0 1rem; line-height: 1.45; color: #222; }}
table {{ border-collapse: collapse; margin: 1rem 0; }}
th, td {{ border: 1px solid #bbb; padding: 0.25rem 0.6rem; text-align: left; }}
th {{ background: #f0f0f0; }}
td.num {{ text-align: right; font-variant-numeric: tabular-nums; }}
figure {{ margin: 1.5rem 0; }} img {{ max-width: 100%; }}
figcaption {{ color: #555; font-size: 0.9rem; }}
code {{ background: #f4f4f4; padding: 0 0.2rem; }}
</style></head><body>
{body}
</body></html>
"""
