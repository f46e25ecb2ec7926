"""Scenario (private network namespace): issue 20.11, an impostor against a real-time sweep.

A controller in real time (the session's key from ControllerProcess) sweeps the default
phantom's oracle path at 6 N for commander A. An impostor process without the key
(impostor_commander.py) sends, under A's owner id, a SWEEP back to s = 0.06 at 12 N with a
higher command id, forged heartbeats for it and replays of A's own heartbeat. A must be told
(CommandsForged) while the sweep goes on unchanged; then A falls silent (as a stopped workflow)
while the impostor forges on, and the watchdog must still stop the sweep. An observer that
never commands measures the reaction. Prints one JSON object.
"""

from __future__ import annotations

import json
import os
import sys
import time
from pathlib import Path

from robdvt import _core
from robdvt.runtime import phases
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, ControllerProcess
from robdvt.runtime.lcm_client import CommandsForged, ControllerClient
from robdvt.runtime.processes import ChildProcess
from robdvt.runtime.session_key import SESSION_KEY_ENV
from robdvt.sim.oracle import oracle_path_model

IMPOSTOR = Path(__file__).parent / "impostor_commander.py"
IMPOSTOR_DURATION = 8.0  # s of wall clock: past A's being told, its 1 s on, and its silence
SILENCE = 2.0  # s of wall clock A does not run (commander_timeout is 0.5 s of robot time)


def main() -> None:
    model = oracle_path_model(DEFAULT_PHANTOM)
    with ControllerProcess(sensors=False) as controller:
        a = ControllerClient()
        observer = ControllerClient()
        a.watch(controller)
        a.wait_for_controller(timeout=30.0)
        observer.wait_for_controller()
        phases.path(a, model)
        phases.land(a, 0.0, 6.0)
        a.send("SWEEP", f_d=6.0, v_s=0.01, s_start=0.0, s_end=1.0)
        a.wait_for(lambda c: c.status.phase == "sweeping" and c.status.s > 0.08, 60.0,
                   "sweeping past s = 0.08 (the impostor's s = 0.06 is behind the probe)")
        without_key = {k: v for k, v in os.environ.items() if k != SESSION_KEY_ENV}
        impostor = ChildProcess([sys.executable, "-u", IMPOSTOR, str(IMPOSTOR_DURATION)],
                                "impostor", env=without_key)
        s_at_impostor = a.status.s
        s_seen: list[float] = []
        a.start_recording()
        with impostor:
            told = None
            try:
                a.wait_for(lambda c: False, 10.0, "the impostor to show itself")
            except CommandsForged as error:
                told = {"kind": error.rejection_kind, "message": str(error), "at": time.time()}
            a.handle(1.0, "the sweep going on")  # A commands on: its heartbeats still count
            status = a.status
            sweeping_on = {"mode": status.mode, "f_d": status.f_d, "s": status.s,
                           "owner_is_a": status.owner_id == a.owner_id}
            silent_at = a.robot_time  # A's last heartbeat went out at about this robot time
            s_seen = [float(s) for s in a.recorded_trace()["s"]]
            # (the observer's queue still holds older messages: only those after silent_at count)
            observer.wait_for(lambda c: c.robot_time > silent_at and c.status.mode != "SWEEP", SILENCE,
                              "the watchdog to stop the sweep of a silent commander")
            reaction = {"mode": observer.status.mode,
                        "faults": list(_core.fault_names(observer.status.fault_flags)),
                        "after_robot_s": observer.robot_time - silent_at}
            observer.handle(0.2)
            final = observer.status
            impostor.wait(IMPOSTOR_DURATION + 15.0)
        sent = json.loads([line for line in impostor.stdout_lines if line.startswith("{")][-1])
        if told is not None:  # from the impostor's first forged message to A's being told
            told["after_s"] = told.pop("at") - sent["first_forged_at"]
        a.close()
        observer.close()
        summary = controller.stop()
    print(json.dumps({
        "s_at_impostor": s_at_impostor,
        "min_s_after_impostor": min(s_seen),
        "told": told,
        "sweeping_on": sweeping_on,
        "silent_reaction": reaction,
        "status": {"unauthenticated_messages": final.unauthenticated_messages,
                   "replayed_messages": final.replayed_messages,
                   "auth_rejection_kind": final.auth_rejection_kind,
                   "auth_rejection": final.auth_rejection,
                   "dropped_commands": final.dropped_commands},
        "impostor": sent,
        "summary": summary,
    }))


if __name__ == "__main__":
    main()
