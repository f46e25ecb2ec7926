"""`robdvt exam` stopped by a signal mid-exam (issue 20 finding 5: SIGTERM mid-sweep exited 143
with no report and the probe pressed at 2 N in SWEEP, no RETRACT recorded): SIGTERM to the exam,
or SIGINT to its process group as a terminal's Ctrl-C sends it, retracts the probe, records the
retract and the exam's end, writes the report of the sites done and exits 143 / 130."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest

from robdvt.exam.recording import read_exam_log
from robdvt.path.io import save_model
from robdvt.sim.oracle import oracle_path_model
from test_exam_lcm import PHANTOM, printed_resume_command

# Real processes paced by the wall clock (the markers: conftest.py).
pytestmark = [pytest.mark.process, pytest.mark.realtime]

EXITS = {"SIGTERM": 143, "SIGINT": 130}
SAID = {"SIGTERM": "terminated (SIGTERM)", "SIGINT": "interrupted (SIGINT)"}
OFF_THE_SKIN = 0.5  # N: the force of a probe lifted off the arm (sensor noise and drift)


@pytest.mark.parametrize("signal_name", ["SIGTERM", "SIGINT"])
def test_a_signal_mid_exam_retracts_records_it_and_reports_the_sites_done(tmp_path, signal_name):
    out_dir = tmp_path / "exam"
    path = tmp_path / "oracle.json"
    save_model(oracle_path_model(PHANTOM, model_id=1), path)
    run = subprocess.Popen(
        [sys.executable, "-m", "robdvt.cli", "exam", "--phantom", str(PHANTOM), "--out",
         str(out_dir), "--path", str(path), "--max-sites", "3"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, process_group=0,
        env={**os.environ, "PYTHONUNBUFFERED": "1"})
    deadline = time.monotonic() + 300
    while "exam: site 0 (1 of 3" not in run.stdout.readline():
        assert time.monotonic() < deadline and run.poll() is None, run.stderr.read()
    time.sleep(3.0)  # into site 1: in contact, sliding to it or compressing
    if signal_name == "SIGTERM":
        run.send_signal(signal.SIGTERM)
    else:
        os.killpg(run.pid, signal.SIGINT)  # the whole group, as Ctrl-C in a terminal
    signalled = time.monotonic()
    out, err = run.communicate(timeout=120)
    assert run.returncode == EXITS[signal_name], out + err
    assert SAID[signal_name] in err, err
    print(f"{signal_name}: exit {run.returncode} after {time.monotonic() - signalled:.1f} s")

    report = json.loads((out_dir / "report.json").read_text())
    assert report["outcome"] == "stopped"
    assert SAID[signal_name] in report["failure"]
    assert report["sites"][0]["verdict"] == "non-compressible"
    log = read_exam_log(out_dir / "exam.lcmlog")
    end = log.first("exam_end")
    assert end is not None and SAID[signal_name] in end.detail["failure"]
    modes, forces = log.status["mode"], log.status["f"]
    last_site_event = max(i for i, t in enumerate(log.status["t"])
                          if t <= max(e.t for e in log.events if e.site >= 0))
    assert "RETRACT" in modes[last_site_event:], modes[last_site_event:]
    assert forces[-1] < OFF_THE_SKIN, forces[-20:]
    # The exam can be continued by the command it printed.
    assert printed_resume_command(out)[:2] == ["exam", "--resume"]
