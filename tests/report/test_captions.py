"""ddtp.report.captions: the thesis's figure captions, checked as they are read."""

from __future__ import annotations

import pytest

from conftest import ROOT
from ddtp.errors import DataError
from ddtp.report.captions import load_captions


def test_the_thesis_captions_load_keyed_by_number_as_text(cfg):
    captions = load_captions(ROOT / cfg.paths.thesis_figures)
    assert captions and all(isinstance(k, str) for k in captions)
    assert all(isinstance(v["caption"], str) and "kind" in v for v in captions.values())


@pytest.mark.parametrize(
    "text, message",
    [
        ("other: 1\n", "no 'figures' mapping"),
        ("figures:\n  2.1: {kind: plot}\n", "figure 2.1: needs a 'kind' and a 'caption'"),
        ("figures:\n  '2.2': just text\n", "figure '2.2'"),
    ],
)
def test_a_bad_captions_file_is_named_with_the_figure(tmp_path, text, message):
    p = tmp_path / "thesis_figures.yaml"
    p.write_text(text)
    with pytest.raises(DataError, match=message):
        load_captions(p)
    with pytest.raises(DataError, match="missing"):
        load_captions(tmp_path / "none.yaml")
