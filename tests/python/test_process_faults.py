"""Processes that die or are stopped mid-run (issue 15): a sweep whose controller is killed fails
(exit 3) naming how it died and still scores what was recorded; a sweep stopped by SIGTERM or
SIGINT stops its controller (exit 143 / 130); a sweep killed outright takes its controller with
it; a commander of an attached controller that dies is caught by the controller's watchdog."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from robdvt.runtime.trace import load_trace

pytestmark = pytest.mark.process  # real processes (controller, LCM): not in `make test-fast`

SWEEP_STARTED = "sweep: SWEEP to s = 1"


def start_sweep(out: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "robdvt.cli", "sweep", "--out", str(out)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"})


def wait_for_line(process: subprocess.Popen, text: str, timeout: float = 90.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = process.stdout.readline()
        if text in line:
            return
        if not line and process.poll() is not None:
            raise AssertionError(f"ended ({process.returncode}) before '{text}': "
                                 f"{process.stderr.read()}")
    raise AssertionError(f"no '{text}' within {timeout} s")


def controller_of(process: subprocess.Popen) -> int:
    """The robdvt_controller child of a robdvt command (unshare, sh and python exec in turn, so
    the command keeps its pid)."""
    found = subprocess.run(["pgrep", "-P", str(process.pid), "-f", "robdvt_controller"],
                           capture_output=True, text=True, check=False).stdout.split()
    assert len(found) == 1, f"expected one controller child, found {found}"
    return int(found[0])


def gone_within(pid: int, timeout: float) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if not Path(f"/proc/{pid}").exists() or "Z" in _state(pid):
            return True
        time.sleep(0.05)
    return False


def _state(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (FileNotFoundError, IndexError):
        return "Z"


@pytest.mark.filterwarnings("ignore:.*the last row is cut short")
def test_controller_killed_mid_sweep_fails_the_sweep_and_keeps_its_trace(tmp_path):
    out = tmp_path / "run"
    sweep = start_sweep(out)
    wait_for_line(sweep, SWEEP_STARTED)
    time.sleep(0.5)
    os.kill(controller_of(sweep), signal.SIGKILL)
    _, err = sweep.communicate(timeout=60)
    assert sweep.returncode == 3, err
    assert "robdvt_controller killed by SIGKILL" in err
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["outcome"] == "faulted"
    assert metrics["fault"]["kind"] == "ProcessEnded"
    assert metrics["controller_summary"] is None
    trace = load_trace(out / "trace.csv")
    assert (trace["mode"] == "SWEEP").any(), "the trace up to the kill was kept"


def test_sweep_terminated_stops_its_controller_and_exits_143(tmp_path):
    sweep = start_sweep(tmp_path / "run")
    wait_for_line(sweep, SWEEP_STARTED)
    controller = controller_of(sweep)
    sweep.send_signal(signal.SIGTERM)
    _, err = sweep.communicate(timeout=60)
    assert sweep.returncode == 143, err
    assert "terminated (SIGTERM); the controller was stopped" in err
    assert gone_within(controller, 1.0)
    trace = (tmp_path / "run" / "trace.csv").read_text()
    assert trace.endswith("\n"), "a controller stopped gracefully writes whole rows"


def test_sweep_interrupted_exits_130(tmp_path):
    sweep = start_sweep(tmp_path / "run")
    wait_for_line(sweep, SWEEP_STARTED)
    controller = controller_of(sweep)
    sweep.send_signal(signal.SIGINT)
    _, err = sweep.communicate(timeout=60)
    assert sweep.returncode == 130, err
    assert "interrupted (SIGINT)" in err
    assert gone_within(controller, 1.0)


def test_sweep_killed_outright_takes_its_controller_with_it(tmp_path):
    sweep = start_sweep(tmp_path / "run")
    wait_for_line(sweep, SWEEP_STARTED)
    controller = controller_of(sweep)
    sweep.kill()
    sweep.communicate(timeout=30)
    assert gone_within(controller, 10.0), "the controller outlived its parent"


@pytest.mark.realtime  # a controller in real time, started as by hand
def test_dead_commander_of_an_attached_controller_trips_its_watchdog(run_scenario):
    """The terminals of README.md's "several terminals": controller, seg serve and an attached sweep started separately."""
    result = run_scenario("attached_commander_killed", timeout=240.0)
    assert result["vessel_observations"] > 30, "seg serve answered the controller's US frames"
    assert result["mode_when_killed"] == "SWEEP"
    assert "commander_silent" in result["fault_names"]
    # commander_timeout is 0.5 s of robot time; the watchdog reacts in the tick it expires.
    assert 0.4 <= result["reaction_s"] <= 0.7, result
    assert result["mode_after"] == "RETRACT"
    assert result["force_after_n"] < 0.5, "the watchdog retracted the probe off the skin"
