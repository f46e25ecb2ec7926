"""Scenario (run in a private network namespace): `robdvt sim operator` against a --fast
controller in INTERACT, the exam workflow's part played here (path, LAND, INTERACT with
heartbeats). Argument: "complete" runs a short scenario to its end; "interrupted" sends a HOLD
half-way, which must make the operator exit 3 naming what the controller did. Prints one JSON
object: the operator's exit code and stderr, its phase log, and what the controller saw.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from robdvt.runtime import phases
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, ControllerProcess
from robdvt.runtime.lcm_client import ControllerClient, ControllerFault
from robdvt.runtime.trace import load_trace
from robdvt.sim.oracle import oracle_path_model

SCENARIO = """
name: short
seed: 5
start: {s: 0.15, force: 3.0}
steps:
  - move: 0.30
  - compress: {at: 0.28, peak: 6.0, rest: 3.0, cycles: 1}
"""


def main(kind: str) -> None:
    work = Path(tempfile.mkdtemp())
    scenario, log, trace_path = work / "short.yaml", work / "log.json", work / "trace.csv"
    scenario.write_text(SCENARIO)
    model = oracle_path_model(DEFAULT_PHANTOM)
    fault = None
    with ControllerProcess(fast=True, sensors=False, trace=trace_path) as controller:
        client = ControllerClient()
        client.wait_for_controller(timeout=30.0)
        phases.path(client, model)
        phases.press(client, 0.15, 3.0)  # TARE in free space, then LAND
        operator = subprocess.Popen(
            [sys.executable, "-m", "robdvt.cli", "sim", "operator", "--scenario", str(scenario),
             "--log", str(log), "--timeout", "300"], stderr=subprocess.PIPE, text=True)
        started = time.monotonic()

        def until(c: ControllerClient) -> bool:
            if kind == "interrupted" and c.status.s > 0.2:
                c.send("HOLD")
                return True
            return operator.poll() is not None

        try:
            phases.interact(client, 0.15, 3.0, until=until, timeout=600.0)
            client.handle(0.5)
        except ControllerFault as error:
            fault = str(error)
        _, stderr = operator.communicate(timeout=120)
        wall = time.monotonic() - started
        phases.retract(client)
        summary = controller.stop()
    trace = load_trace(trace_path)
    interact = trace["mode"] == "INTERACT"
    pressing = interact & (trace["phase"] == "pressing")
    log_doc = json.loads(log.read_text()) if log.is_file() else None

    def at_first(column: str, log_key: str, log_value: object) -> float | None:
        """The trace's `column` when the clinician's log first shows log_key == log_value."""
        if log_doc is None or log_value not in log_doc[log_key]:
            return None
        t = log_doc["t"][log_doc[log_key].index(log_value)]
        return float(trace[column][np.searchsorted(trace["t"], t)])

    move_done_s = at_first("s", "step", 1)  # the move to 0.30 and its dwell are done
    held_peak = at_first("f_d", "phase", "release")  # the lift begins
    print(json.dumps({
        "returncode": operator.returncode, "stderr": stderr, "fault": fault, "wall_s": wall,
        "log": log_doc,
        "s_max": float(trace["s"][interact].max()),
        "s_move_done": move_done_s,  # s where the clinician finished its move to 0.30
        "f_d_max_pressing": float(trace["f_d"][pressing].max()) if pressing.any() else None,
        "f_d_held_peak": held_peak,  # f_d when the clinician begins to lift
        "pedal_ticks": int(trace["pedal"].sum()),
        "final_f_d": float(trace["f_d"][interact][-1]),
        "abs_force_error_max": float(np.abs(trace["e_f"][interact]).max()),
        "summary": summary,
    }))


if __name__ == "__main__":
    main(sys.argv[1])
