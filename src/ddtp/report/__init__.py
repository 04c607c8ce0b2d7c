"""The results page: the thesis's headline claims checked against the metrics the stages wrote,
its tables beside ours with the difference, its figures under their numbers and captions
(``reports/index.md``), and the same page as one self-contained HTML file (``reports/index.html``).
"""

from __future__ import annotations

from ddtp.lazy import exports

_EXPORTS = {
    "claims": ["ClaimResult", "Span", "Verdict", "check", "claims_summary"],
    "html": ["to_html"],
    "page": ["TIMING", "Provenance", "build_page"],
    "settings": ["Claim", "Comparison", "ReportSettings"],
}

__getattr__, __all__ = exports(__name__, _EXPORTS)
