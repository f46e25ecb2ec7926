"""Scenario (run in a private network namespace): PHANTOM_TRUTH, recorded by the exam's logger.

Runs the controller (--fast, no sensors, no commander) for DURATION s of robot time with the motion
scenario given as the first argument (or still without one), while ExamLogger records every
channel into the directory given as the second argument (exam.lcmlog), with its trace beside it.
Prints one JSON object: the PHANTOM_TRUTH messages of the log (t, position, quaternion), the
trace's phantom_* columns at the same times, and the controller's summary.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

from robdvt.exam.recording import ExamLogger
from robdvt.runtime.controller_process import ControllerProcess
from robdvt.runtime.trace import load_trace
from robdvt.sim.motion import controller_arguments, read_phantom_truth, trace_phantom_poses

DURATION = 3.0  # s of robot time


def main() -> None:
    motion = Path(sys.argv[1]) if sys.argv[1] != "still" else None
    out = Path(sys.argv[2])
    log, trace_path = out / "exam.lcmlog", out / "trace.csv"
    with ExamLogger(log):
        time.sleep(0.5)  # the logger subscribes before the first message
        with ControllerProcess(fast=True, duration=DURATION, sensors=False, trace=trace_path,
                               extra=controller_arguments(motion)) as controller:
            summary = controller.wait(timeout=60.0)
        time.sleep(0.5)  # it flushes every 100 ms
    truth = read_phantom_truth(log)
    trace = load_trace(trace_path)
    positions, _ = trace_phantom_poses(trace)
    rows = np.searchsorted(trace["t"], truth["t"] - 1e-7)
    print(json.dumps({"t": truth["t"].tolist(), "position": truth["position"].tolist(),
                      "quaternion": truth["quaternion"].tolist(),
                      "trace_position": positions[np.minimum(rows, len(positions) - 1)].tolist(),
                      "trace_t": trace["t"][np.minimum(rows, len(positions) - 1)].tolist(),
                      "summary": summary}))


if __name__ == "__main__":
    main()
