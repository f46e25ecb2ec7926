"""The ultrasound servo in closed loop with the real controller, simulated sensors and seg serve
(private network, real time): `robdvt sweep --servo` under a 10 mm lateral step of the arm in
the middle of the sweep brings the vein back within 1 mm of the image centre in ≤ 2 s (without
the servo it stays 9.5–10.4 mm off to the sweep's end: docs/results.md, "Patient motion")."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from robdvt.runtime.controller_process import REPO_ROOT

pytestmark = [pytest.mark.process, pytest.mark.realtime]

STEP = REPO_ROOT / "scenarios/motion/step_10mm_lateral_sweep.yaml"


def test_the_servo_recentres_the_vein_within_2_s_of_a_10mm_step(tmp_path):
    out = tmp_path / "sweep"
    result = subprocess.run([sys.executable, "-m", "robdvt.cli", "sweep", "--servo", "--motion",
                             str(STEP), "--out", str(out)], cwd=REPO_ROOT, capture_output=True,
                            text=True, timeout=400, check=False)
    assert result.returncode == 0, result.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["outcome"] == "completed"
    servo = metrics["servo"]
    # One per VESSEL_OBS through the 20 s sweep: seg serve answers 8–30 Hz, as the load lets it.
    assert servo["corrections"] >= 100
    recentring = metrics["patient_motion"]["recentring"]
    assert recentring["left_band_at_s"] == pytest.approx(25.0, abs=0.5)  # the step, at 25 s
    assert recentring["back_within_band_after_s"] is not None
    assert recentring["back_within_band_after_s"] <= 2.0
    assert 0.008 <= servo["max_offset_m"] <= 0.012  # it followed the 10 mm, not beyond
    assert metrics["sweep"]["true_force_error_max_n"] < 3.0  # the force held meanwhile
