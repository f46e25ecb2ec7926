"""The controller's sensor thread over LCM (private network): US_FRAME and CAMERA_RGBD."""

import pytest

# Real processes paced by the wall clock (the markers: conftest.py).
pytestmark = [pytest.mark.process, pytest.mark.realtime]


def test_sensor_frames_arrive_with_pose_at_acquisition_and_camera_answers_requests(run_scenario):
    result = run_scenario("sensors_lcm", timeout=180.0)
    # In the air: frames flow, but no contact → black images.
    assert result["air_frames"] >= 20, result
    assert result["air_in_contact"] == 0 and result["air_max_pixel"] == 0, result
    # Pressed 2 mm into the skin: coupled, non-black frames on a 30 Hz schedule of robot time.
    # Each frame is stamped with the tick it was built from, so a busy machine jitters the
    # spacing and may make the best-effort thread skip a slot, but never runs it faster.
    # How close to 30 Hz it keeps up depends on the machine's load: bench_sensors.py measures
    # the spacing; here, frames flow and never faster than the schedule.
    assert 0.0 < result["us_robot_rate_hz"] <= 30.5, result
    assert result["us_received_fraction"] > 0.9, result
    assert result["in_contact"] == result["frames"], result
    assert result["mean_force"] > 0.5, result
    # Each frame carries the force the probe pressed at that tick (the tissue's viscoelastic part
    # included), as the trace records it (6 significant digits: < 1e-4 N at these forces).
    assert result["force_matches"] >= 0.9 * result["frames"], result
    assert result["max_force_vs_truth_n"] < 1e-4, result
    assert result["mean_pixel"] > 20.0, result
    assert result["indices_increasing"] and result["image_shape_ok"], result
    assert result["geometry"] == [0.0375, 0.055], result
    # Each frame carries the probe pose of the tick it was built from.
    assert result["pose_matches"] >= 0.9 * result["frames"], result
    assert result["max_pose_error_m"] < 1e-9, result
    # The request is answered once; periodic frames at ~1 Hz (--rgbd-rate 1); depth in mm.
    assert result["rgbd_answered"] == 1, result
    assert 2 <= result["rgbd_periodic"] <= 6, result
    for near, far in result["rgbd_depth_ranges_mm"]:
        assert 20 < near < far < 3000, result
    # T_B_C is the calibrated one: off the kinematic camera pose by the spec's 2 mm.
    assert result["camera_calibration_offsets_m"], result
    for offset in result["camera_calibration_offsets_m"]:
        assert abs(offset - 0.002) < 1e-6, result
    # The control loop's own outputs are unaffected (its timing is a benchmark: bench_sensors.py).
    summary = result["summary"]
    assert summary["dropped_samples"] == 0, summary
    assert summary["sensors"]["us_frames"] > 100, summary
    assert summary["sensors"]["rgbd_requests"] == 1, summary
