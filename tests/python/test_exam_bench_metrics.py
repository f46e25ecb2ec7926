"""The benchmark's metrics on hand-made cases with known answers."""

from __future__ import annotations

import pytest

from robdvt.bench.exam import pooled_repeatability, repeatability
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


def test_pooled_repeatability_leaves_out_a_repeat_without_sites_and_says_so():
    # A repeat whose exam failed before its first site has verdict_agreement None (this crashed
    # np.mean in bench exam: TypeError).
    placed = repeatability([{"position_b": [0.5, 0.0, 0.1], "verdict": COMPRESSIBLE}],
                           [{"position_b": [0.5, 0.0002, 0.1], "verdict": COMPRESSIBLE}])
    empty = repeatability([{"position_b": [0.5, 0.0, 0.1], "verdict": COMPRESSIBLE}], [])
    assert empty["verdict_agreement"] is None
    pooled = pooled_repeatability([placed, empty])
    assert pooled["phantoms"] == 2 and pooled["without_sites"] == 1 and pooled["sites"] == 1
    assert pooled["verdict_agreement"] == pytest.approx(1.0)
    assert pooled["position_difference_mm_max"] == pytest.approx(0.2)
    nothing = pooled_repeatability([empty, empty])
    assert nothing["verdict_agreement"] is None and nothing["position_difference_mm_max"] is None
    assert pooled_repeatability([])["phantoms"] == 0
