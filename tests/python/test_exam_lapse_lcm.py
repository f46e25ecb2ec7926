"""A site interrupted by a commander lapse is repeated (`robdvt exam`: real controller, seg serve
and logger in a private network namespace, real time). The workflow is stopped (SIGSTOP) for
3 s during its second site: its heartbeat keeper vouches for it for 2 s, then the controller's
watchdog retracts the probe (commander_silent). On SIGCONT the workflow sends on from stale state;
the controller ignores that until a HOLD acknowledges the retract, the workflow sees the lapse,
lands again and tests the site anew (a `retry` event), and the verdicts are those of an
uninterrupted exam."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from robdvt.exam.recording import read_exam_log
from robdvt.path.io import save_model
from robdvt.sim.oracle import oracle_path_model

# Real processes paced by the wall clock (the markers: conftest.py).
pytestmark = [pytest.mark.process, pytest.mark.realtime]

PHANTOM = Path(__file__).resolve().parents[1] / "data" / "phantoms" / "thrombus_near_start.yaml"
STOPPED_FOR = 3.0      # s of wall clock: beyond the keeper's 2 s and the watchdog's 0.5 s
INTO_THE_SITE = 1.2    # s after site 0's verdict: site 1 (~2.6 s in all) slides 10 mm (~1 s),
                       # settles and rests; the stop lands inside it with ~1.4 s to spare


def test_a_site_interrupted_by_a_lapse_is_repeated_and_judged(tmp_path):
    path = tmp_path / "oracle.json"
    save_model(oracle_path_model(PHANTOM, model_id=1), path)
    out = tmp_path / "exam"
    run = subprocess.Popen(
        [sys.executable, "-m", "robdvt.cli", "exam", "--phantom", str(PHANTOM), "--out", str(out),
         "--path", str(path), "--max-sites", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, env={**os.environ, "PYTHONUNBUFFERED": "1"})
    lines = []
    deadline = time.monotonic() + 300
    while not any("exam: site 0 (1 of 2" in line for line in lines):
        assert time.monotonic() < deadline and run.poll() is None, run.stderr.read()
        lines.append(run.stdout.readline())
    time.sleep(INTO_THE_SITE)
    os.kill(run.pid, signal.SIGSTOP)  # the workflow itself (its keeper is a child of its own)
    time.sleep(STOPPED_FOR)
    os.kill(run.pid, signal.SIGCONT)
    rest, err = run.communicate(timeout=300)
    output = "".join(lines) + rest
    assert run.returncode == 0, output + err
    assert "exam: site 1: the controller stopped listening to this process" in output, output
    report = json.loads((out / "report.json").read_text())
    assert [site["verdict"] for site in report["sites"]] == ["non-compressible", "compressible"], \
        report["sites"]
    retries = [e for e in read_exam_log(out / "exam.lcmlog").events if e.event == "retry"]
    assert [e.site for e in retries] == [1], retries
    assert retries[0].detail["lapse"] in ("commander_silent", "not_owner"), retries[0].detail
