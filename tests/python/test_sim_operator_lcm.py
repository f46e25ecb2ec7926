"""`robdvt sim operator` over LCM against a real controller in INTERACT (private network)."""

import pytest


def test_the_operator_process_moves_the_probe_and_runs_its_compression_cycle(run_scenario):
    result = run_scenario("operator_lcm", "complete", timeout=600.0)
    assert result["returncode"] == 0, result["stderr"]
    assert "short done" in result["stderr"]
    assert result["fault"] is None
    assert result["s_max"] == pytest.approx(0.30, abs=0.02)  # pushed along the path to its site
    # The cycle: pressed to its 6 N peak and lifted back to the 3 N rest, each held within the
    # clinician's 0.3 N tolerance plus 0.3 N for f_d's lag behind what the clinician sees. A
    # press that coasts past the peak is lifted back: the coast itself stays under 1.5 N.
    assert result["f_d_held_peak"] == pytest.approx(6.0, abs=0.6)
    assert result["f_d_max_pressing"] <= 6.0 + 1.5
    assert result["final_f_d"] == pytest.approx(3.0, abs=0.6)
    assert result["pedal_ticks"] > 1000  # the pedal, over LCM, held for seconds
    assert result["summary"]["operator_wrenches"] > 500
    assert result["summary"]["dropped_operator_wrenches"] == 0
    assert result["summary"]["dropped_pedal_messages"] == 0
    phases = set(result["log"]["phase"])
    assert {"moving", "compression", "release", "still"} <= phases


def test_the_operator_exits_3_naming_it_when_the_controller_leaves_interact(run_scenario):
    result = run_scenario("operator_lcm", "interrupted", timeout=600.0)
    assert result["returncode"] == 3, result["stderr"]
    assert "controller left INTERACT for HOLD" in result["stderr"]
