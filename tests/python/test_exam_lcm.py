"""The exam end to end as a user runs it (`robdvt exam`: real controller, seg serve and LCM logger
in a private network namespace), on the default arm with a short thrombus under its first site:
a short exam flags that site and not the next; `robdvt report` on the log agrees; `seg serve`
killed mid-exam stops it (exit 3, the controller retracts, the sites done are reported and the
log kept) and the command it prints to continue finishes it."""

from __future__ import annotations

import json
import os
import re
import shlex
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from robdvt import cli
from robdvt.exam.recording import read_exam_log
from robdvt.path.io import save_model
from robdvt.sim.oracle import oracle_path_model

pytestmark = pytest.mark.process  # real processes (controller, LCM): not in `make test-fast`

PHANTOM = Path(__file__).resolve().parents[1] / "data" / "phantoms" / "thrombus_near_start.yaml"


def robdvt(*argv: str) -> subprocess.Popen:
    """`robdvt ARGV...` as a user runs it (this interpreter's robdvt.cli), output piped."""
    return subprocess.Popen([sys.executable, "-m", "robdvt.cli", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})


def exam(out: Path, *extra: str) -> subprocess.Popen:
    """`robdvt exam` along the oracle path (given with --path to keep it short: the exam's own
    planning is tested in test_plan_exam_path.py and test_plan_lcm.py)."""
    path = out.parent / "oracle.json"
    save_model(oracle_path_model(PHANTOM, model_id=1), path)
    return robdvt("exam", "--phantom", str(PHANTOM), "--out", str(out), "--path", str(path),
                  *extra)


def printed_resume_command(stderr: str) -> list[str]:
    """The arguments of the `robdvt exam ...` command a stopped exam prints to continue it."""
    found = re.search(r"`(robdvt exam [^`]*)` continues", stderr)
    assert found, stderr
    return shlex.split(found.group(1))[1:]


def vein_verdicts(report: dict) -> list[tuple]:
    return [(site["index"], vein["vein"], vein["verdict"]) for site in report["sites"]
            for vein in site["veins"]]


@pytest.mark.realtime  # its first exam
def test_short_exam_flags_the_thrombosed_site_and_its_log_rebuilds_the_report(tmp_path):
    """In real time (the default) and with --lockstep alike: the same site and vein verdicts."""
    reports = {}
    for pacing, extra in (("realtime", ()), ("lockstep", ("--lockstep",))):
        run = exam(tmp_path / pacing, "--max-sites", "2", *extra)
        out, err = run.communicate(timeout=600)
        assert run.returncode == 0, out + err
        report = reports[pacing] = json.loads((tmp_path / pacing / "report.json").read_text())
        verdicts = [site["verdict"] for site in report["sites"]]
        assert verdicts == ["non-compressible", "compressible"], (pacing, report["sites"])
        assert report["summary"]["suspected_dvt"] is True
        assert report["controller"]["faults"] == []
        log = read_exam_log(tmp_path / pacing / "exam.lcmlog")  # the controller's own word:
        assert log.lockstep_statuses == (0 if pacing == "realtime" else log.tick_compute_us.size)
        print(f"{pacing}: {report['timing']['wall_time_s']:.1f} s wall for "
              f"{report['timing']['robot_time_s']:.1f} s of robot time")
    assert vein_verdicts(reports["lockstep"]) == vein_verdicts(reports["realtime"])
    assert cli.main(["report", str(tmp_path / "realtime" / "exam.lcmlog"),
                     "--out", str(tmp_path / "again")]) == 0
    again = json.loads((tmp_path / "again" / "report.json").read_text())
    assert again["sites"] == reports["realtime"]["sites"]


def test_assisted_exam_the_clinician_compresses_on_the_fixture_and_the_verdicts_hold(tmp_path):
    # The simulated clinician drives INTERACT to each site and presses with the pedal to 12 N.
    run = exam(tmp_path / "exam", "--mode", "assisted", "--max-sites", "2", "--lockstep")
    out, err = run.communicate(timeout=600)
    assert run.returncode == 0, out + err
    report = json.loads((tmp_path / "exam" / "report.json").read_text())
    assert report["mode"] == "assisted"
    assert [site["verdict"] for site in report["sites"]] == ["non-compressible", "compressible"]
    assert report["sites"][0]["max_force_n"] > 11.0  # the clinician pressed to the maximum
    assert report["controller"]["faults"] == []
    assert report["style"] == "expert"
    # The fixture's detent at each planned site: the probe rested within 2 mm of it.
    assert all(site["placement_error_mm"] <= 2.0 for site in report["sites"]), report["sites"]
    # The healthy site: the clinician stopped pressing once it saw the lumen closed.
    assert report["sites"][1]["max_force_n"] < 11.0, report["sites"][1]


def test_segmenter_killed_mid_exam_stops_it_and_its_resume_command_finishes_it(tmp_path):
    """Also issue 20 findings 6 (the printed resume command exited 2: "--out is required") and 3
    (a log ending in a part record, as when lcm-logger is killed mid-write: the resume appended
    after it and its rebuilt verdicts never matched)."""
    out_dir = tmp_path / "exam"
    run = exam(out_dir, "--max-sites", "3", "--lockstep")
    deadline = time.monotonic() + 300
    while "exam: site 0 (1 of 3" not in run.stdout.readline():
        assert time.monotonic() < deadline and run.poll() is None, run.stderr.read()
    found = subprocess.run(["pgrep", "-P", str(run.pid), "-f", "seg serve"], capture_output=True,
                           text=True, check=False).stdout.split()
    assert len(found) == 1, found
    os.kill(int(found[0]), signal.SIGKILL)
    _, err = run.communicate(timeout=300)
    assert run.returncode == 3, err
    assert "robdvt seg serve killed by SIGKILL" in err
    stopped = json.loads((out_dir / "report.json").read_text())
    assert stopped["outcome"] == "stopped"
    assert stopped["sites"][0]["verdict"] == "non-compressible"
    log = out_dir / "exam.lcmlog"
    whole = log.read_bytes()
    log.write_bytes(whole[:-10])  # its last record torn

    assert printed_resume_command(err)[-1] == "--lockstep"  # continued in its own pacing
    resumed = robdvt(*printed_resume_command(err))
    out, err = resumed.communicate(timeout=600)
    assert resumed.returncode == 0, out + err
    assert "resuming at site 1" in out
    assert "ended in a part record" in out
    kept = (out_dir / "exam.lcmlog.torn-1").read_bytes()  # the part record, set aside
    cut = len(whole) - 10 - len(kept)
    assert 0 < len(kept) and log.read_bytes()[:cut] == whole[:cut]
    assert kept == whole[cut:len(whole) - 10]
    report = json.loads((out_dir / "report.json").read_text())
    assert [s["verdict"] for s in report["sites"]] == \
        ["non-compressible", "compressible", "compressible"]
    assert report["outcome"] == "completed"
    assert len(report["timing"]["runs"]) == 2
