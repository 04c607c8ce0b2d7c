"""ddtp.report.html: the page as one self-contained HTML file, checked in headless Chromium."""

from __future__ import annotations

import re

import matplotlib

matplotlib.use("Agg")
import matplotlib.image
import matplotlib.pyplot as plt
import pytest

from ddtp.errors import DataError
from ddtp.report.html import to_html

PAGE = """# Results

| claim | thesis | here |
|---|---|---|
| time share | 25–50 % | 6–12 % |

![red square](figures/red.png)

A [link](tables/t.md) stays a link.
"""


def figure(path, colour):
    fig, ax = plt.subplots(figsize=(4, 3), dpi=100)
    ax.add_patch(plt.Rectangle((0, 0), 1, 1, color=colour))
    ax.set_xlim(0, 1), ax.set_ylim(0, 1), ax.axis("off")
    fig.savefig(path)
    plt.close(fig)


def test_images_are_embedded_and_nothing_is_fetched(tmp_path):
    (tmp_path / "figures").mkdir()
    figure(tmp_path / "figures" / "red.png", "red")
    html = to_html(PAGE, tmp_path, "Results")
    srcs = re.findall(r'<img src="([^"]+)"', html)
    assert len(srcs) == 1 and srcs[0].startswith("data:image/png;base64,")
    assert "<table>" in html and "<td>6–12 %</td>" in html and 'href="tables/t.md"' in html
    assert not re.search(r'(src|href)="https?://', html)  # self-contained: no network
    with pytest.raises(DataError, match="missing"):
        to_html("![gone](figures/gone.png)", tmp_path, "x")


def test_chromium_renders_the_page_whole(tmp_path, chromium):
    (tmp_path / "figures").mkdir()
    figure(tmp_path / "figures" / "red.png", "red")
    out = tmp_path / "index.html"
    out.write_text(to_html(PAGE, tmp_path, "Results"))
    dom = chromium.dom(out.as_uri())
    assert 'data-images-ok="1"' in dom and 'data-images="1"' in dom and "time share" in dom
    shot = chromium.screenshot(out.as_uri(), tmp_path / "index.png", size=(900, 700))
    rgb = matplotlib.image.imread(shot)[..., :3]
    red = (rgb[..., 0] > 0.9) & (rgb[..., 1] < 0.2) & (rgb[..., 2] < 0.2)
    assert red.sum() > 5_000, "the embedded figure is not on the screenshot"
    # a broken image is flagged on the page, not silently dropped
    bad = tmp_path / "bad.html"
    bad.write_text(out.read_text().replace("data:image/png;base64,", "data:image/png;base64,AAAA", 1))
    dom = chromium.dom(bad.as_uri())
    assert 'data-images-ok="0"' in dom and 'class="broken"' in dom
