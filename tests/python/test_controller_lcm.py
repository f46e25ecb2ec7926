"""The controller's LCM interface, exercised by a real Python process (private network)."""

import pytest

# Real processes paced by the wall clock (the markers: conftest.py).
pytestmark = [pytest.mark.process, pytest.mark.realtime]


def test_robot_state_arrives_at_1khz_and_bad_commands_are_dropped_and_counted(run_scenario):
    result = run_scenario("controller_lcm")
    # Every tick's ROBOT_STATE is published, and this subscriber decodes at least 90 % of them,
    # one per 1 ms of robot time: starved on a busy machine (load 8), it lost up to 12 % of the
    # datagrams with LCM's 208 KiB socket buffer and 4 % with the client's 4 MiB one. The
    # wall-clock rate is the real-time schedule's, measured as late ticks in bench/, not here.
    summary = result["summary"]
    assert summary["published_samples"] == summary["ticks"], summary
    assert summary["skipped_publications"] == 0, summary
    assert result["sim_rate_hz"] >= 900.0, result
    assert result["dropped_commands"] == 2, result  # the garbage bytes and the unknown mode
    assert result["ticks_advanced_after_garbage"] > 500, result  # the controller carried on
    assert result["move_error_m"] < 2e-3, result  # and still obeys a valid command
    assert result["summary"]["dropped_commands"] == 2
    assert result["summary"]["dropped_samples"] == 0
