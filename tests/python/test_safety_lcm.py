"""The controller process under abusive LCM input and a second commander (private network)."""

import pytest

pytestmark = pytest.mark.process  # real processes (controller, LCM): not in `make test-fast`


def test_controller_survives_bad_datagrams_and_keeps_one_owner(run_scenario):
    result = run_scenario("safety_lcm", timeout=300.0)
    summary = result["summary"]
    # The issue-9 datagrams and 3000 random ones: dropped and counted, the sweep carried on.
    assert result["sweeping_after_abuse"], result
    assert summary["dropped_commands"] >= 3, summary
    assert summary["final_mode"] == "SWEEP", summary
    # Commander B is refused while A owns the controller, then takes over with a stop; A is
    # told at once, and the probe stays where it was (no jump back along s).
    assert "holds the controller" in result["b_rejected_without_takeover"], result
    assert "took over" in result["a_taken_over"], result
    assert abs(result["holding_at"] - result["s_before_takeover"]) < 0.01, result
    # B's sweep back to s = 0 moves along the path from where the probe is, at the scan speed.
    assert result["sweep_back_final_s"] == 0.0, result
    assert result["sweep_back_max_speed_m_s"] < 0.015 * 1.5, result
