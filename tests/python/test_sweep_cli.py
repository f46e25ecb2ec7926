"""`robdvt sweep` reports what the robot did: a refused path or a fault is a non-zero exit with
the reason, also in metrics.json, never a success (the controller runs for real, in a private
network namespace)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from robdvt.runtime.controller_process import REPO_ROOT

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
