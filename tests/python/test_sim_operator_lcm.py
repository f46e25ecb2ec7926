"""`robdvt sim operator` over LCM against a real controller in INTERACT (private network)."""

import pytest

pytestmark = pytest.mark.process  # real processes (controller, LCM): not in `make test-fast`


def test_the_operator_process_moves_the_probe_and_runs_its_compression_cycle(run_scenario):
    result = run_scenario("operator_lcm", "complete", timeout=600.0)
    assert result["returncode"] == 0, result["stderr"]
    assert "short done" in result["stderr"]
    assert result["fault"] is None
    # Pushed along the path to its site: where the clinician finished the move (its 2 mm
    # tolerance is 0.007 of this 302 mm path, plus the coast seen in the dwell), and the coast
    # past it on the way (0.303–0.320 measured since --fast waits for the commander in every mode).
    assert result["s_move_done"] == pytest.approx(0.30, abs=0.01)
    assert 0.30 - 0.01 <= result["s_max"] <= 0.30 + 0.03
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
