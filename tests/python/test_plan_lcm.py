"""`robdvt plan --evaluate` end to end as a user runs it (real controller in real time, seg serve,
LCM in the command's own private network namespace) on the default phantom: the fine path
centres the vein within the issue's bounds and far better than the coarse path; and bad input
is refused before any controller starts."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.process  # real processes (controller, LCM): not in `make test-fast`


def plan(*arguments: str, timeout: float = 900) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "robdvt.cli", "plan", *arguments],
                          capture_output=True, text=True, timeout=timeout, check=False,
                          env={**os.environ, "PYTHONUNBUFFERED": "1"})


@pytest.mark.realtime  # the planner in real time
def test_plan_evaluate_on_the_default_phantom_centres_the_vein(tmp_path):
    run = plan("--out", str(tmp_path), "--evaluate")
    assert run.returncode == 0, run.stdout + run.stderr
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    fine, coarse = metrics["deviation"]["fine"], metrics["deviation"]["coarse"]
    assert fine["found_fraction"] > 0.95, fine
    assert fine["mean_mm"] <= 0.8 and fine["std_mm"] <= 0.4 and fine["max_mm"] <= 1.7, fine
    assert coarse["mean_mm"] > 3 * fine["mean_mm"], (coarse, fine)  # the vein runs off the ridge
    assert metrics["path_to_vein"]["fine"]["axis"]["max_mm"] <= 1.0, metrics["path_to_vein"]
    for name in ("coarse.json", "fine.json", "arm_cloud.npz", "coarse.png", "fine.png",
                 "deviation.png", "deviation.csv"):
        assert (tmp_path / name).is_file(), name


def test_a_missing_coarse_path_is_refused_before_anything_starts(tmp_path):
    run = plan("fine", "--coarse", str(tmp_path / "none.json"), "--out", str(tmp_path / "out"),
               timeout=60)
    assert run.returncode == 2, run.stdout + run.stderr
    assert "--coarse" in run.stderr and "not found" in run.stderr
    assert not (tmp_path / "out").exists()
    bad = tmp_path / "coarse.json"
    bad.write_text("{}")
    run = plan("fine", "--coarse", str(bad), "--out", str(tmp_path / "out"), timeout=60)
    assert run.returncode == 2 and str(bad) in run.stderr, run.stdout + run.stderr
    assert not Path(tmp_path / "out").exists()


def test_a_force_the_controller_would_refuse_is_refused_first(tmp_path):
    for force, text in (("1", "[2 (contact_filter.f_high), 15 (safety.max_contact_force)) N, got 1"),
                        ("30", "[2 (contact_filter.f_high), 15 (safety.max_contact_force)) N, got 30")):
        run = plan("--out", str(tmp_path / "out"), "--force", force, timeout=60)
        assert run.returncode == 2 and text in run.stderr, run.stdout + run.stderr
    assert not (tmp_path / "out").exists()
