"""The metrics package stands alone: pandas, numpy and scipy only."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def test_metrics_imports_no_other_airprox_package():
    code = (
        "import sys, metrics, metrics.aot, metrics.paper_tables, metrics.curves\n"
        "import metrics.encounters, metrics.daa, metrics.false_tracks\n"
        "import metrics.operating_point, metrics.rates\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
        "('datasets', 'detectors', 'experiments', 'reports', 'cv2'))\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, check=True
    )
    assert out.stdout.strip() == ""


def test_public_api_is_exported():
    import metrics

    for name in metrics.__all__:
        assert getattr(metrics, name) is not None
        assert name in metrics.__doc__ or name in ("MatchResult",)
