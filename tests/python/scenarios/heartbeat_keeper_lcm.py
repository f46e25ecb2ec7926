"""Scenario (private network namespace): a starved workflow and its heartbeat keeper, against the
controller in real time.

This process is the workflow: it lands and sweeps the default phantom's oracle path, then stops
itself (SIGSTOP, resumed by a child after STARVED_FOR s of wall clock: unscheduled, as beside other
sessions' benchmarks), three times:
1. with a heartbeat keeper (ControllerClient(keep_alive=True)): the sweep goes on;
2. with the keeper, hung (alive but out of its loop) for longer than the keeper vouches for it:
   the controller's watchdog retracts, LIVENESS_WINDOW + its 0.5 s timeout after the last record;
3. without a keeper: the watchdog retracts 0.5 s into the starvation.
Prints one JSON object.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np

from robdvt import _core
from robdvt.runtime import phases
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, ControllerProcess
from robdvt.runtime.heartbeat_keeper import LIVENESS_WINDOW
from robdvt.runtime.lcm_client import ControllerClient
from robdvt.runtime.processes import set_fifo
from robdvt.runtime.trace import load_trace
from robdvt.sim.oracle import oracle_path_model

STARVED_FOR = 1.2  # s of wall clock, more than twice the watchdog's 0.5 s
SCAN_SPEED = 0.01  # m/s
RESUMER_PRIORITY = 20


def starve(seconds: float) -> None:
    """Stops this process for `seconds` of wall clock (a child at SCHED_FIFO, when permitted, sends
    SIGCONT: on a busy machine an ordinary one could come late, past the keeper's window)."""
    subprocess.Popen(["sh", "-c", f"sleep {seconds}; kill -CONT {os.getpid()}"],
                     preexec_fn=lambda: set_fifo(0, RESUMER_PRIORITY))  # noqa: PLW1509
    os.kill(os.getpid(), signal.SIGSTOP)


def land_and_start_sweeping(client: ControllerClient, model, s: float) -> None:
    """HOLD (acknowledging a watchdog retract before it), then land at s and start sweeping."""
    client.command_and_wait("HOLD", 10.0)
    phases.path(client, model)
    phases.land(client, s, 3.0)
    client.send("SWEEP", f_d=3.0, v_s=SCAN_SPEED, s_start=s, s_end=1.0)
    client.wait_for(lambda c: c.status.phase == "sweeping", 30.0, "sweeping")


def outcome(client: ControllerClient) -> dict:
    client.handle(0.3)
    status = client.status
    return {"mode": status.mode, "faults": _core.fault_names(status.fault_flags), "s": status.s}


def left_sweep_after(trace: dict, since_robot_time: float) -> float | None:
    """s of robot time from `since_robot_time` until the controller left SWEEP (None: never)."""
    later = np.flatnonzero((trace["t"] > since_robot_time) & (trace["mode"] != "SWEEP"))
    return float(trace["t"][later[0]] - since_robot_time) if later.size else None


def main() -> None:
    model = oracle_path_model(DEFAULT_PHANTOM)
    result: dict = {}
    scratch = tempfile.TemporaryDirectory()
    trace_path = Path(scratch.name) / "trace.csv"
    with ControllerProcess(sensors=False, trace=trace_path) as controller:
        kept = ControllerClient(keep_alive=True)
        kept.watch(controller)
        kept.wait_for_controller(timeout=30.0)
        land_and_start_sweeping(kept, model, 0.1)
        s_before = kept.status.s
        starve(STARVED_FOR)
        result["kept_starved"] = outcome(kept) | {"s_before": s_before}

        hung_at = kept.robot_time
        time.sleep(LIVENESS_WINDOW + 1.5)  # out of the loop: no records, no heartbeats
        result["kept_hung"] = outcome(kept)
        phases.retract(kept)
        kept.close()
        time.sleep(0.7)  # the silent owner lapses after 0.5 s: another commander may claim

        alone = ControllerClient()
        alone.watch(controller)
        alone.wait_for_controller(timeout=10.0)
        land_and_start_sweeping(alone, model, 0.1)
        starved_at = alone.robot_time
        starve(STARVED_FOR)
        result["alone_starved"] = outcome(alone)
        phases.retract(alone)
        alone.close()
        result["summary"] = controller.stop()
    trace = load_trace(trace_path)
    scratch.cleanup()
    result["kept_hung"]["left_sweep_after_s"] = left_sweep_after(trace, hung_at)
    result["alone_starved"]["left_sweep_after_s"] = left_sweep_after(trace, starved_at)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
