"""robdvt_controller --lockstep over LCM with the real seg serve and an acknowledging commander
(scenario tests/python/scenarios/lockstep_lcm.py)."""

from __future__ import annotations

import pytest

# Real processes paced by the wall clock (the markers: conftest.py).
pytestmark = [pytest.mark.process, pytest.mark.realtime]


def test_lockstep_waits_for_its_answers_and_drops_the_dead(run_scenario):
    result = run_scenario("lockstep_lcm", timeout=240.0)
    window = result["window"]
    # Every frame of 3 s of robot time, on schedule, each answered before its deadline.
    assert window["frames"] >= 85, window
    assert window["late"] == [], window
    assert result["frame_index_gaps"] == 0
    assert set(result["frame_spacing_ms"]) <= {33, 34}, result["frame_spacing_ms"]
    assert result["answer_awaited"] and result["status_lockstep"]
    # A commander that stops handling holds robot time within commander_lag (+ 1 tick).
    assert 0 <= result["ahead_of_ack_s"] <= result["commander_lag_s"] + 0.0011, result
    # A dead segmenter and a silent commander are each dropped once, and robot time runs on.
    assert result["lockstep"]["segmenter_drops"] == 1, result["lockstep"]
    assert result["lockstep"]["commander_drops"] == 1, result["lockstep"]
    assert result["run_on_after_segmenter_kill_s"] < 1.0 + 10.0
    assert result["silent_commander_robot_time_s"] > 0.5, result
