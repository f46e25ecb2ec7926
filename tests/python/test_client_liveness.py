"""Issue 20 findings 1 and 2: a wait written as a loop of client.handle() (the force ramp) waited
for ever on a killed controller (645 s and counting) and noticed a killed `seg serve` only
through a 10 s answer timeout. Every wait now ends with a failure naming why."""

from __future__ import annotations

import pytest

# Real processes paced by the wall clock (the markers: conftest.py).
pytestmark = [pytest.mark.process, pytest.mark.realtime]


def test_every_wait_ends_on_a_dead_child_or_a_stopped_robot_clock(run_scenario):
    result = run_scenario("client_liveness", timeout=240.0)
    killed = result["controller_killed"]
    assert killed["failure"] == "ProcessEnded", killed
    assert "robdvt_controller killed by SIGKILL" in killed["message"]
    for case in ("controller_stopped", "unwatched_controller_stopped"):
        stopped = result[case]
        assert stopped["failure"] == "RobotClockStalled", (case, stopped)
        assert "the robot clock stopped at t = " in stopped["message"]
    helper = result["watched_helper_killed"]
    assert helper["failure"] == "ProcessEnded", helper
    assert "robdvt seg serve killed by SIGKILL" in helper["message"]
