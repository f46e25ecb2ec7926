"""Scenario (private network namespace): README.md's several terminals, as processes. A
controller runs on its own (real time, simulated sensors on, as `robdvt controller` starts it),
`robdvt seg serve` beside it answers its US frames, and `robdvt sweep --attach` commands it and is killed (SIGKILL)
mid-sweep. An observer (a client that never commands) counts VESSEL_OBS answers, measures how
long the controller takes to notice the silent commander and what it does, and reads the
controller's late ticks from its summary. Prints one JSON object."""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

from robdvt import _core
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, controller_binary
from robdvt.runtime.lcm_client import ControllerClient
from robdvt.runtime.processes import ChildProcess
from robdvt.runtime.session_key import ensure_session_key


def wait_for_stdout(child: ChildProcess, text: str, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while not any(text in line for line in child.stdout_lines):
        if (problem := child.exit_problem()) is not None:
            raise RuntimeError(f"before '{text}': {problem}")
        if time.monotonic() > deadline:
            raise RuntimeError(f"no '{text}' within {timeout} s")
        time.sleep(0.05)


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        controller = ChildProcess([controller_binary(), "--phantom", DEFAULT_PHANTOM,
                                   "--realtime", "--session-key", ensure_session_key()],
                                  "robdvt_controller")
        segmentation = ChildProcess([sys.executable, "-m", "robdvt.cli", "seg", "serve",
                                     "--quiet"], "robdvt seg serve")
        sweep = ChildProcess([sys.executable, "-u", "-m", "robdvt.cli", "sweep", "--attach",
                              "--out", Path(tmp) / "run"], "robdvt sweep --attach")
        with controller, segmentation, sweep:
            observer = ControllerClient()
            answers = []
            observer.lcm.subscribe(_core.channels.VESSEL_OBS,
                                   lambda channel, data: answers.append(data))
            observer.wait_for_controller(timeout=30.0)
            wait_for_stdout(sweep, "sweep: SWEEP to s = 1", timeout=120.0)
            observer.wait_for(lambda c: c.status.mode == "SWEEP" and c.status.s > 0.05,
                              timeout=30.0, what="the sweep under way")
            mode_when_killed = observer.status.mode
            sweep.process.kill()
            killed_at = observer.robot_time
            observer.wait_for(lambda c: c.status.mode != "SWEEP", timeout=5.0,
                              what="the controller to leave SWEEP")
            reaction = observer.robot_time - killed_at
            fault_names = _core.fault_names(observer.status.fault_flags)
            observer.wait_for(lambda c: c.status.motion_done or c.status.mode == "FAULT",
                              timeout=20.0, what="the retract to end")
            mode_after, force_after = observer.status.mode, observer.status.f
            segmentation.stop()
            controller.stop()
            summary = json.loads(next(line for line in reversed(controller.stdout_lines)
                                      if line.startswith("{")))
    print(json.dumps({"vessel_observations": len(answers), "late_ticks": summary["late_ticks"],
                      "ticks": summary["ticks"], "tick_compute_us": summary["tick_compute_us"],
                      "mode_when_killed": mode_when_killed, "reaction_s": reaction,
                      "fault_names": fault_names, "mode_after": mode_after,
                      "force_after_n": force_after}))


if __name__ == "__main__":
    main()
