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


def _site(index, verdicts, y=0.0, error=0.5, reason="ok"):
    return {"index": index, "verdict": verdicts[0][1], "reason": reason, "position_b": [0.5, y, 0.1],
            "placement_error_mm": error,
            "veins": [{"vein": vein, "verdict": verdict, "reason": reason} for vein, verdict in verdicts]}


def _report(sites, late_ticks=0):
    return {"sites": sites, "timing": {"robot_time_s": 10.0 * len(sites), "per_site_s": 10.0,
                                       "wall_time_s": 99.0},
            "controller": {"late_ticks": late_ticks, "ticks": 1000, "faults": []}}


def _scored(name, k, variants, truth, report, noise_seed=0):
    from robdvt.bench.exam import score_exam

    return {"name": name, "k": k, "phantom": f"random-{k}", "variants": variants,
            "mode": "autonomous", "noise_seed": noise_seed, "failure": None, "exam_wall_s": 30.0,
            "cpu_model": "CPU X", **score_exam(truth, report)}


def test_exams_scored_and_summed_by_variant_detection_repeats_and_timing():
    from robdvt.bench.exam import summarise

    # Phantom A (variant paired_veins): a thrombus found at site 0 (tp), a healthy vein at site 1
    # (tn); examined again 0.3 mm off with the same verdicts. Phantom B (no variant): healthy,
    # site 0 judged partially compressible (fp), site 1 inconclusive.
    truth_a = {"artery_reported_as_vein": 0, "sites": [
        {"index": 0, "veins": [_truth_vein("v1", True, 0.0)], "false_veins": []},
        {"index": 1, "veins": [_truth_vein("v1")], "false_veins": []}]}
    truth_b = {"artery_reported_as_vein": 0, "sites": [
        {"index": 0, "veins": [_truth_vein("v1")], "false_veins": []},
        {"index": 1, "veins": [_truth_vein("v1")], "false_veins": []}]}
    report_a = _report([_site(0, [("v1", NON_COMPRESSIBLE)]), _site(1, [("v1", COMPRESSIBLE)], 0.01)],
                       late_ticks=3)
    again_a = _report([_site(0, [("v1", NON_COMPRESSIBLE)], 0.0003),
                       _site(1, [("v1", COMPRESSIBLE)], 0.0097, error=2.5)])
    report_b = _report([_site(0, [("v1", PARTIALLY_COMPRESSIBLE)]),
                        _site(1, [("v1", INCONCLUSIVE)], 0.01, reason="no answer (3 frames)")])
    results = [_scored("phantom_00", 0, ["paired_veins"], truth_a, again_a, noise_seed=90_001),
               _scored("phantom_00", 0, ["paired_veins"], truth_a, report_a),
               _scored("phantom_01", 1, [], truth_b, report_b)]
    assert results[1]["thrombosed"] and results[1]["flagged"] and results[1]["thrombosed_veins"] == 1
    assert results[1]["sites"][0]["veins"][0]["thrombosed"] is True
    assert not results[2]["thrombosed"] and results[2]["flagged"]
    summary = summarise(results, {3: "oracle path refused"}, {"site_spacing": 0.02}, 2026)
    sites = summary["site_veins"]
    assert {k: sites[k] for k in ("tp", "fn", "tn", "fp", "inconclusive", "judged", "exams")} == \
        {"tp": 1, "fn": 0, "tn": 1, "fp": 1, "inconclusive": 1, "judged": 4, "exams": 2}
    assert sites["sensitivity"] == 1.0 and sites["specificity"] == 0.5
    assert sites["specificity_interval"]["trials"] == 2
    assert sites["inconclusive_reasons"] == {"no answer": 1}
    assert set(summary["by_variant"]) == {"paired_veins", "none"}
    assert (summary["by_variant"]["paired_veins"]["tp"], summary["by_variant"]["none"]["fp"]) == (1, 1)
    detection = summary["phantom_detection"]
    assert (detection["thrombosed"], detection["flagged"], detection["healthy"],
            detection["false_alarms"]) == (1, 1, 1, 1)
    assert detection["sensitivity"] == 1.0 and detection["specificity"] == 0.0
    repeats = summary["repeatability"]
    assert (repeats["phantoms"], repeats["sites"]) == (1, 2)
    assert repeats["position_difference_mm_max"] == pytest.approx(0.3)
    assert repeats["verdict_agreement"] == 1.0
    assert summary["phantoms"] == 2 and summary["draws"] == [0, 1]
    assert summary["unreachable_draws"] == {"3": "oracle path refused"}
    exam = summary["exam"]  # every exam's sites, the repeat's too
    assert exam["placement_error_mm"]["max"] == pytest.approx(2.5)
    assert exam["per_site_s"] == pytest.approx(10.0)
    assert (exam["late_ticks"], exam["ticks"]) == (3, 3000)
    (a, b) = summary["per_phantom"]
    assert a["name"] == "random-0" and a["tp"] == 1 and len(a["repeats"]) == 1 and b["repeats"] == []
    assert a["placement_error_mm_max"] == pytest.approx(0.5)
    assert summary["cpu_model"] == "CPU X" and summary["failed_exams"] == 0
