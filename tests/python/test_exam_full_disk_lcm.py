"""`robdvt exam` writing onto a file system that fills up mid-exam (issue 20 finding 7: the
exam named lcm-logger's "No space left on device", then died with an OSError traceback, exit 1,
and left a 0-byte report.json): --out on a small tmpfs in a private mount namespace, filled up
once the exam has started its sites. The exam stops (exit 3) naming the cause, the log keeps
what was recorded, and no file is left truncated: report.json is whole or absent, no temporary
file stays behind. The exam runs with --lockstep: what it is about is the disk, not the pacing."""

from __future__ import annotations

import errno
import json
import os
import subprocess
import sys
import time
import warnings

import pytest

from robdvt.exam.recording import read_exam_log
from robdvt.path.io import save_model
from robdvt.sim.oracle import oracle_path_model
from test_exam_lcm import PHANTOM

pytestmark = pytest.mark.process

DISK_SIZE = "400m"

# Mounts the tmpfs on $1, runs the exam on it, copies what the exam left to $2 (the tmpfs ends
# with the namespace) and exits with the exam's status.
SCRIPT = ('mount -t tmpfs -o size=%s tmpfs "$1" && disk="$1" && saved="$2" && shift 2 && '
          '"$@"; code=$?; cp -a "$disk/exam" "$saved/"; exit $code')


def fill_up(directory: str) -> int:
    """Writes a file into `directory` until its file system is full; the bytes written."""
    written = 0
    with open(os.path.join(directory, "filler"), "wb", buffering=0) as filler:
        while True:
            try:
                written += filler.write(bytes(1 << 20))
            except OSError as error:
                assert error.errno == errno.ENOSPC, error
                return written


def test_a_full_disk_stops_the_exam_naming_it_and_leaves_no_truncated_file(tmp_path):
    disk, saved = tmp_path / "disk", tmp_path / "saved"
    disk.mkdir()
    saved.mkdir()
    path = tmp_path / "oracle.json"
    save_model(oracle_path_model(PHANTOM, model_id=1), path)
    unshare = ["unshare", "-m"] if os.geteuid() == 0 else ["unshare", "-r", "-m"]
    run = subprocess.Popen(
        [*unshare, "--", "sh", "-c", SCRIPT % DISK_SIZE, "sh", str(disk), str(saved),
         sys.executable, "-m", "robdvt.cli", "exam", "--phantom", str(PHANTOM), "--out",
         str(disk / "exam"), "--path", str(path), "--max-sites", "20", "--lockstep"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"})
    deadline = time.monotonic() + 300
    while "sites every" not in run.stdout.readline():  # exam_start and the path are recorded
        assert time.monotonic() < deadline and run.poll() is None, run.stderr.read()
    # The tmpfs as the exam's mount namespace sees it.
    assert fill_up(f"/proc/{run.pid}/root{disk}") > 0
    out, err = run.communicate(timeout=600)
    assert run.returncode == 3, out + err
    assert "No space left on device" in err, err
    assert "Traceback" not in err, err
    exam = saved / "exam"
    files = sorted(p.name for p in exam.iterdir())
    assert not [name for name in files if name.endswith(".part")], files
    if (exam / "report.json").exists():  # whole, or not there at all
        assert json.loads((exam / "report.json").read_text())["outcome"] == "stopped"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # a log cut by the full disk is read up to its cut
        log = read_exam_log(exam / "exam.lcmlog")
    assert log.first("path") is not None, files
