"""`robdvt seg serve` against the controller's real US_FRAME traffic (private network)."""

import pytest

# Real processes paced by the wall clock (the markers: conftest.py).
pytestmark = [pytest.mark.process, pytest.mark.realtime]


def test_seg_serve_answers_controller_frames_with_centroids_within_1mm(run_scenario):
    result = run_scenario("segmentation_serve_lcm", timeout=300.0)
    assert result["indices_increasing"], result
    serve = result["serve"]
    assert serve["rejected"] == 0, serve
    # Every processed frame is answered; the scenario saw (nearly) all of those answers.
    assert result["observations"] >= 0.95 * serve["processed"], result
    # The service keeps up with 30 Hz on this machine or says how many it skipped: what it
    # skipped is what it reports, never a queue.
    assert serve["processed"] + serve["dropped"] == serve["received"], serve
    assert result["max_dropped_field"] <= serve["dropped"], result
    # Every frame is a candidate at the default rate, and the service states its CPU share
    # (process CPU over wall time, cores) in the summary and in VESSEL_OBS.
    assert result["rate_divisors"] == [1], result
    assert set(result["lumen_states"]) <= {"open", "sliver", "closed", "absent", "no_contact"}
    assert 0.0 < serve["cpu_share"] <= 2.0, serve
    assert 0.0 < result["max_cpu_share_field"] <= 2.0, result
    present = 0
    for hold in result["holds"]:
        assert hold["observations"] >= 30, hold       # 3 s held at 30 Hz, some dropped at most
        assert hold["unmatched"] <= 0.05 * hold["observations"], hold
        present += hold["present"]
        if hold["present"]:
            assert hold["found_present"] >= 0.9 * hold["present"], hold
            # The bound: base-frame centroid within 1 mm of the ground truth.
            assert hold["max_centroid_error_m"] < 1e-3, hold
        if hold["absent"]:
            assert hold["found_absent"] <= 0.1 * hold["absent"], hold
        assert hold["state_mismatch"] <= 0.1 * hold["observations"], hold
    assert present >= 60, result
