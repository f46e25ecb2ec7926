"""PHANTOM_TRUTH from the real controller (private network): the patient's true pose, published on
its own channel at 100 Hz of robot time while it moves and at 1 Hz while it holds, recorded in
the exam's log (ExamLogger) and equal to the trace's truth; a bad --motion file is exit 2 naming
the field."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

from robdvt import _core
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, controller_binary

pytestmark = pytest.mark.process  # real processes (controller, LCM): not in `make test-fast`

STEP = "motion:\n  - {at: 1.0, step: {translate: [0.0, 0.010, 0.0]}, duration: 0.3}\n"


def test_the_true_pose_is_published_and_recorded_while_the_patient_steps(run_scenario, tmp_path):
    scenario = tmp_path / "step.yaml"
    scenario.write_text(STEP)
    result = run_scenario("phantom_truth_lcm", str(scenario), str(tmp_path))
    t = np.array(result["t"])
    position = np.array(result["position"])
    assert result["summary"]["patient_motion"]["motions"] == 1
    # Still before the step (identity, 1 Hz), 100 Hz while it moves, then 1 Hz again.
    before, during = t < 1.0, (t > 1.0) & (t <= 1.3 + 1e-6)
    assert 1 <= before.sum() <= 2, t[before]
    assert np.all(position[before] == 0.0)
    assert 28 <= during.sum() <= 31, t[during]
    assert np.all(np.diff(t[during]) < 0.0105)
    after = t > 1.32
    assert 1 <= after.sum() <= 3, t[after]
    lateral = 0.010 * np.asarray(_core.Phantom.from_file(str(DEFAULT_PHANTOM)).lateral_direction)
    np.testing.assert_allclose(position[-1], lateral, atol=1e-12)
    # The log's truth is the trace's (the same tick's pose).
    np.testing.assert_allclose(result["trace_t"], t, atol=1e-6)
    np.testing.assert_allclose(result["trace_position"], position, atol=1e-9)


def test_a_still_patient_is_published_at_1_hz_as_the_identity(run_scenario, tmp_path):
    result = run_scenario("phantom_truth_lcm", "still", str(tmp_path))
    t = np.array(result["t"])
    assert 3 <= t.size <= 4, t  # 3 s of robot time
    assert np.all(np.diff(t) > 0.999)
    assert np.all(np.array(result["position"]) == 0.0)
    assert np.all(np.array(result["quaternion"]) == [1.0, 0.0, 0.0, 0.0])
    assert "patient_motion" not in result["summary"]


def test_the_controller_exits_2_naming_the_field_of_a_bad_motion_file(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("motion:\n  - {at: 1.0, drift: {velocity: [0, 0.002, 0]}, duration: 0}\n")
    result = subprocess.run([str(controller_binary()), "--no-lcm", "--duration", "0.01",
                             "--phantom", str(DEFAULT_PHANTOM), "--motion", str(bad)],
                            capture_output=True, text=True, timeout=60, check=False)
    assert result.returncode == 2, result.stderr
    assert f"{bad}: field 'motion[0].duration': expected a number above 0" in result.stderr
