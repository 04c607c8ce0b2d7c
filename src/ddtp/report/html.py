"""``reports/index.md`` as one self-contained HTML file: every image embedded as a data URI, the
style inline, nothing fetched from the network, so the file can be mailed or opened offline.

Markdown is rendered by markdown-it-py (CommonMark with GitHub tables).  A short inline script
marks an image the browser could not decode (and counts those it could on ``<body data-images-ok>``),
so a headless browser's DOM says whether the page rendered whole (``tests/report/test_html.py``).
"""

from __future__ import annotations

import base64
import html
import mimetypes
from pathlib import Path

from markdown_it import MarkdownIt

from ddtp.errors import DataError

_STYLE = """
body { font: 15px/1.5 system-ui, sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em; color: #1b1b1b; }
table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 13px; display: block; overflow-x: auto; }
th, td { border: 1px solid #ccc; padding: 2px 6px; text-align: right; }
td:first-child { min-width: 12em; }
th { background: #f2f2f2; }
td:first-child, th:first-child { text-align: left; }
img { max-width: 100%; height: auto; display: block; margin: 0.5em 0; }
img.broken { outline: 3px solid #c00; min-height: 2em; }
code { background: #f4f4f4; padding: 0 3px; }
h1 { font-size: 1.6em; } h2 { border-bottom: 1px solid #ddd; margin-top: 1.6em; }
"""
_SCRIPT = """
window.addEventListener("load", function () {
  var ok = 0;
  document.querySelectorAll("img").forEach(function (img) {
    if (img.complete && img.naturalWidth > 0) { ok += 1; } else { img.classList.add("broken"); }
  });
  document.body.dataset.imagesOk = String(ok);
  document.body.dataset.images = String(document.images.length);
});
"""


def data_uri(path: Path) -> str:
    """The file as a ``data:`` URI (its type from its suffix)."""
    if not path.is_file():
        raise DataError(path, "missing (an image the page shows)")
    kind = mimetypes.guess_type(path.name)[0] or "application/octet-stream"
    return f"data:{kind};base64,{base64.b64encode(path.read_bytes()).decode('ascii')}"


def to_html(markdown: str, base_dir: Path, title: str) -> str:
    """The page as HTML, images (relative to ``base_dir``) embedded; links left as they are."""
    md = MarkdownIt("commonmark", {"html": False}).enable("table")
    tokens = md.parse(markdown)
    for token in tokens:
        for child in token.children or []:
            if child.type == "image":
                src = str(child.attrGet("src") or "")
                if not src.startswith(("data:", "http:", "https:")):
                    child.attrSet("src", data_uri(base_dir / src))
    body = md.renderer.render(tokens, md.options, {})
    return (
        '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style><script>{_SCRIPT}</script></head>\n"
        f"<body>\n{body}</body></html>\n"
    )
