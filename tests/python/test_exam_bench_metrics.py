"""The benchmark's metrics on hand-made cases with known answers."""

from __future__ import annotations

import pytest

from robdvt.bench.exam import repeatability
from robdvt.exam.verdict import COMPRESSIBLE, NON_COMPRESSIBLE


def test_repeatability_matches_sites_by_index():
    first = [{"position_b": [0.5, 0.0, 0.1], "verdict": COMPRESSIBLE},
             {"position_b": [0.5, 0.01, 0.1], "verdict": NON_COMPRESSIBLE}]
    second = [{"position_b": [0.5, 0.0003, 0.1], "verdict": COMPRESSIBLE},
              {"position_b": [0.5004, 0.01, 0.1], "verdict": COMPRESSIBLE}]
    result = repeatability(first, second)
    assert result["sites"] == 2
    assert result["position_difference_mm"]["max"] == pytest.approx(0.4)
    assert result["position_difference_mm"]["mean"] == pytest.approx(0.35)
    assert result["verdict_agreement"] == pytest.approx(0.5)
