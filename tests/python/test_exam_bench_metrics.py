"""The benchmark's metrics on hand-made cases with known answers."""

from __future__ import annotations

import pytest

from robdvt.bench.exam import pooled_repeatability, rates, repeatability, vein_scores
from robdvt.exam.verdict import COMPRESSIBLE, INCONCLUSIVE, NON_COMPRESSIBLE, PARTIALLY_COMPRESSIBLE


def _truth_vein(vein, thrombosed=False, compliance=None, coupled=1.0):
    return {"vein": vein, "phantom_vein": "x", "thrombosed": thrombosed, "compliance": compliance,
            "coupled": coupled, "partial": False}


def test_vein_scores_count_site_by_vein_with_partial_and_non_compressible_positive():
    truth = {"artery_reported_as_vein": 1, "sites": [
        {"index": 0, "veins": [_truth_vein("v1"), _truth_vein("v2", True, 0.5)], "false_veins": []},
        {"index": 1, "veins": [_truth_vein("v1", True, 0.0), _truth_vein(None)], "false_veins": ["v3"]},
        {"index": 2, "veins": [_truth_vein("v1", coupled=0.5), _truth_vein("v2", True, 0.9)],
         "false_veins": []},
    ]}
    report = {"sites": [
        {"index": 0, "veins": [{"vein": "v1", "verdict": COMPRESSIBLE},
                               {"vein": "v2", "verdict": PARTIALLY_COMPRESSIBLE}]},
        {"index": 1, "veins": [{"vein": "v1", "verdict": COMPRESSIBLE}, {"vein": "v3", "verdict": COMPRESSIBLE}]},
        {"index": 2, "veins": [{"vein": "v1", "verdict": COMPRESSIBLE},
                               {"vein": "v2", "verdict": INCONCLUSIVE}]},
    ]}
    counts = vein_scores(truth, report)
    # site 0: v1 tn, v2 tp (partial caught); site 1: v1 fn, a phantom vein missed, a false vein;
    # site 2: v1 poorly coupled judged compressible (tn), v2 inconclusive.
    assert {key: counts[key] for key in ("tp", "fn", "tn", "fp", "inconclusive")} == \
        {"tp": 1, "fn": 1, "tn": 2, "fp": 0, "inconclusive": 1}
    assert counts["partial"] == 1 and counts["partial_caught"] == 1
    assert counts["poorly_coupled"] == 1 and counts["poorly_coupled_compressible"] == 1
    assert counts["missed"] == 1 and counts["false_veins"] == 1 and counts["artery_as_vein"] == 1
    report["sites"][1]["veins"][0]["verdict"] = NON_COMPRESSIBLE
    assert vein_scores(truth, report)["tp"] == 2


def test_rates_are_sensitivity_specificity_and_partial_thrombi_caught():
    counts = {"tp": 9, "fn": 1, "tn": 18, "fp": 2, "inconclusive": 4, "partial": 4,
              "partial_caught": 3}
    assert rates(counts) == pytest.approx({"sensitivity": 0.9, "specificity": 0.9,
                                           "partial_caught_rate": 0.75})
    assert rates({"tp": 0, "fn": 0, "tn": 3, "fp": 0, "partial": 0,
                  "partial_caught": 0})["sensitivity"] is None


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
