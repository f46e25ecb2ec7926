"""A workflow starved of CPU keeps the controller through its heartbeat keeper; a hung one and
one without a keeper lose it to the watchdog (real controller in real time, private network)."""

import pytest

from robdvt.runtime.heartbeat_keeper import LIVENESS_WINDOW

# Real processes paced by the wall clock (the markers: conftest.py).
pytestmark = [pytest.mark.process, pytest.mark.realtime]

WATCHDOG_TIMEOUT = 0.5  # s of robot time, config/controller.yaml safety.commander_timeout


def test_the_keeper_carries_a_starved_workflow_but_not_a_hung_one(run_scenario):
    result = run_scenario("heartbeat_keeper_lcm", timeout=300.0)
    starved = result["kept_starved"]
    assert starved["mode"] == "SWEEP" and starved["faults"] == [], result
    assert starved["s"] > starved["s_before"], result  # the sweep went on while it was stopped
    # Hung 3.5 s: retracted once the keeper stopped vouching for it. Its last record came up to
    # KEEPER_ALIVE_PERIOD (0.1 s) before the hang, the keeper's last heartbeat up to its period
    # (0.05 s) before the window closed; 0.3 s later is a starved controller side (2.381 s seen).
    hung = result["kept_hung"]
    assert "commander_silent" in hung["faults"], result
    expected = LIVENESS_WINDOW + WATCHDOG_TIMEOUT
    assert expected - 0.2 <= hung["left_sweep_after_s"] <= expected + 0.3, result
    # Without a keeper the same 1.2 s starvation is a retract 0.5 s in (0.500 s seen).
    alone = result["alone_starved"]
    assert "commander_silent" in alone["faults"], result
    assert WATCHDOG_TIMEOUT - 0.05 <= alone["left_sweep_after_s"] <= WATCHDOG_TIMEOUT + 0.3, result
