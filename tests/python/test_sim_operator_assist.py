"""robdvt.sim.operator_assist.assist_site, the exam's assisted site, against a real controller
over LCM (private network): the probe pushed to the site, one compression–release to the force
asked and back, the events in order, a press that stops at the lumen seen closed, and its named
failures."""

import pytest

from conftest import scenario_result
from robdvt.sim.operator import HandModel

pytestmark = pytest.mark.process  # real processes (controller, LCM): not in `make test-fast`

HAND = HandModel()
PATH_TOLERANCE = HAND.site_tolerance        # m of arc length (2 mm), with the detent at the site
FORCE_TOLERANCE = 2 * HAND.force_tolerance  # N
DETENT_PLACEMENT = 0.0005                   # m: the detent draws s onto the site


@pytest.fixture(scope="module")
def result():
    return scenario_result("operator_assist", timeout=900.0)


def test_the_clinician_pushes_the_probe_to_the_site_and_compresses_it_once(result):
    from robdvt.runtime.controller_process import DEFAULT_PHANTOM
    from robdvt.sim.oracle import oracle_path_model

    length = oracle_path_model(DEFAULT_PHANTOM).path_length
    first, second = result["first"], result["second"]
    assert abs(first["s"] - 0.25) * length <= DETENT_PLACEMENT
    assert first["peak_f_d"] == pytest.approx(6.0, abs=FORCE_TOLERANCE)
    assert first["rest_f_d"] == pytest.approx(3.0, abs=FORCE_TOLERANCE)  # rest = the landing's f_d
    assert abs(second["s"] - 0.20) * length <= DETENT_PLACEMENT  # pushed back along the path
    assert second["peak_f_d"] == pytest.approx(5.0, abs=FORCE_TOLERANCE)
    assert result["mode_after_first"] == "INTERACT"  # the probe stays in the fixture between sites
    # While the pedal is held s stays put: both sites' pressing ticks lie at their sites.
    low, high = result["pressing_s_range"]
    assert low == pytest.approx(0.20, abs=2 * PATH_TOLERANCE / length)
    assert high == pytest.approx(0.25, abs=2 * PATH_TOLERANCE / length)
    assert result["summary"]["dropped_operator_wrenches"] == 0


def test_the_events_come_in_order_at_increasing_robot_times(result):
    names = ["at_site", "pedal_down", "compress", "release", "pedal_up"]
    for call in ("first", "second"):
        events = result[call]["events"]
        assert [name for name, _ in events] == names
        times = [t for _, t in events]
        assert times == sorted(times) and times[-1] - times[0] > 2.0  # dwell, press, dwell, lift
    assert result["first_callbacks"] == names
    assert result["first_modes"] == ["INTERACT"]  # called back while the clinician has the probe


def test_a_force_above_the_fixtures_ceiling_is_refused_before_anything_moves(result):
    assert "assist_site: field 'steps[0].compress.peak': expected 2 to 12" in result["too_hard"]
    assert result["mode_after_too_hard"] == "INTERACT"


def test_the_controller_leaving_interact_is_a_named_controller_fault(result):
    interrupted = result["interrupted"]
    assert interrupted["type"] == "ControllerFault"
    assert interrupted["mode"] == "HOLD"
    assert "during INTERACT" in interrupted["message"]


def test_a_clinician_who_sees_the_lumen_closed_stops_pressing_there(result):
    from robdvt.runtime.controller_process import DEFAULT_PHANTOM
    from robdvt.sim.oracle import oracle_path_model

    closed = result["closed"]
    length = oracle_path_model(DEFAULT_PHANTOM).path_length
    assert abs(closed["s"] - 0.23) * length <= DETENT_PLACEMENT
    # Asked 9 N, the image closed at 5 N: it stops within its reaction (0.15 s at ≤ 3 N/s + coast).
    assert 5.0 <= closed["peak_f_d"] <= 6.0, closed
    assert closed["rest_f_d"] == pytest.approx(3.0, abs=FORCE_TOLERANCE)
    assert [name for name, _ in closed["events"]] == \
        ["at_site", "pedal_down", "compress", "release", "pedal_up"]
