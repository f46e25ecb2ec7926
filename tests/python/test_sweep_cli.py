"""`robdvt sweep` reports what the robot did: a refused path or a fault is a non-zero exit with
the reason, also in metrics.json, never a success; the planner's own fine path of an arm turned
across the table is swept to its end (the controller runs for real, in a private network
namespace)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from robdvt.path.io import load_model
from robdvt.runtime.controller_process import REPO_ROOT
from robdvt.runtime.trace import load_trace

pytestmark = pytest.mark.process  # real processes (controller, LCM): not in `make test-fast`


def sweep(tmp_path: Path, *args: str) -> tuple[subprocess.CompletedProcess, dict]:
    out = tmp_path / "sweep"
    result = subprocess.run([sys.executable, "-m", "robdvt.cli", "sweep", "--out", str(out), *args],
                            cwd=REPO_ROOT, capture_output=True, text=True, timeout=300, check=False)
    metrics = json.loads((out / "metrics.json").read_text())
    return result, metrics


def test_an_unreachable_path_is_refused_before_any_motion(tmp_path):
    result, metrics = sweep(tmp_path, "--phantom",
                            str(REPO_ROOT / "tests/data/phantoms/unreachable_near_base.yaml"))
    assert result.returncode == 3, result.stderr
    assert metrics["outcome"] == "refused"
    assert metrics["fault"]["kind"] == "PathRefused"
    assert "unreachable" in metrics["fault"]["message"]
    assert "for s in [" in metrics["fault"]["message"]  # names where
    assert "sweep: refused" in result.stderr
    assert metrics["landing"]["overshoot_n"] is None and metrics["sweep"] is None


def test_a_sweep_stopped_by_a_reflex_exits_with_the_named_fault(tmp_path):
    # 1 N/m tracking bound: the first contact phase trips the tracking reflex.
    config = tmp_path / "controller.yaml"
    config.write_text((REPO_ROOT / "config/controller.yaml").read_text().replace(
        "tracking_position: 0.005", "tracking_position: 0.0005"))
    result, metrics = sweep(tmp_path, "--config", str(config), "--speed", "0.03")
    assert result.returncode == 3, result.stderr
    assert metrics["outcome"] == "faulted"
    assert "tracking_error" in metrics["fault"]["names"]
    assert "tracking_error" in result.stderr


# `robdvt plan --phantom TURNED_ARM --out DIR` (a randomised arm turned to yaw 98.5°): DIR/fine.json
# as the planner wrote it.
TURNED_ARM = REPO_ROOT / "tests/data/phantoms/turned_arm_yaw98.yaml"
TURNED_ARM_FINE_PATH = REPO_ROOT / "tests/data/fine_path_turned_arm.json"


def test_the_planners_fine_path_of_a_turned_arm_is_swept_to_its_end(tmp_path):
    """Issue 20 finding 10: `robdvt sweep --path FINE` faulted `not_arrived` in its first MOVE (a
    hover pose) on a turned arm while `robdvt exam` on the same plan succeeded; the sweep now
    reaches the path as every workflow does (phases.press: TARE, then LAND)."""
    result, metrics = sweep(tmp_path, "--phantom", str(TURNED_ARM), "--path",
                            str(TURNED_ARM_FINE_PATH))
    assert result.returncode == 0, result.stderr
    assert metrics["outcome"] == "completed" and metrics["fault"] is None
    modes = set(load_trace(tmp_path / "sweep" / "trace.csv")["mode"])
    assert "MOVE" not in modes and "LAND" in modes  # LAND's transit, not a MOVE to a hover pose
    model = load_model(TURNED_ARM_FINE_PATH)
    # Swept to its end at 15 mm/s (the s ramp's start and end take no more than a second).
    assert metrics["sweep"]["duration_s"] == pytest.approx(model.path_length / 0.015, abs=1.0)
    assert metrics["sweep"]["position_error_max_mm"] < 2.0  # on the path, not beside it
