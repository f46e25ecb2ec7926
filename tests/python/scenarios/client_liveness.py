"""Scenario (run in a private network namespace): every wait of a ControllerClient ends when what
it waits for cannot come, however the wait is written.

A loop of bare client.handle() calls (as the exam's force ramp and its waits for the segmenter
are written) runs while, in turn: the controller is SIGKILLed; the controller is SIGSTOPped;
a watched helper process (standing in for `seg serve`) is SIGKILLed; the controller is
SIGSTOPped while the client does not watch it (a controller another terminal started). Prints
one JSON object: for each, the failure raised, its message and the wall time it took.
"""

from __future__ import annotations

import json
import os
import signal
import sys
import threading
import time

from robdvt.runtime.controller_process import ControllerProcess
from robdvt.runtime.lcm_client import ControllerClient
from robdvt.runtime.processes import ChildProcess

BOUND = 120.0  # s: a wait still running after this has hung (the scenario fails)


def handle_until_failure(client: ControllerClient, inject) -> dict:
    """Handles messages as a hand-written wait does until the client raises; `inject()` runs
    0.5 s in, from another thread."""
    injected: list[float] = []

    def later() -> None:
        time.sleep(0.5)
        injected.append(time.monotonic())
        inject()

    threading.Thread(target=later, daemon=True).start()
    start = time.monotonic()
    try:
        while time.monotonic() - start < BOUND:
            client.handle(0.01)
    except Exception as failure:  # noqa: BLE001 (the result names what was raised)
        return {"failure": type(failure).__name__, "message": str(failure),
                "after_s": time.monotonic() - injected[0] if injected else None}
    return {"failure": None, "message": "the wait went on for ever", "after_s": None}


def commanded_controller() -> tuple[ControllerProcess, ControllerClient]:
    controller = ControllerProcess(fast=True, sensors=False).__enter__()
    client = ControllerClient()
    client.watch(controller)
    client.wait_for_controller(timeout=30.0)
    client.command_and_wait("HOLD", 30.0)
    return controller, client


def main() -> None:
    results = {}
    controller, client = commanded_controller()
    results["controller_killed"] = handle_until_failure(
        client, lambda: controller.child.process.send_signal(signal.SIGKILL))
    controller.__exit__(None, None, None)
    client.close()

    controller, client = commanded_controller()
    pid = controller.child.process.pid
    results["controller_stopped"] = handle_until_failure(client, lambda: os.kill(pid, signal.SIGSTOP))
    os.kill(pid, signal.SIGCONT)
    client.close()
    controller.__exit__(None, None, None)

    controller, client = commanded_controller()
    helper = ChildProcess([sys.executable, "-c", "import time; time.sleep(600)"],
                          "robdvt seg serve").start()
    client.watch(helper)
    results["watched_helper_killed"] = handle_until_failure(
        client, lambda: helper.process.send_signal(signal.SIGKILL))
    helper.wait()
    client.close()
    client = ControllerClient()  # a controller of another terminal: not watched
    client.wait_for_controller(timeout=30.0)
    client.command_and_wait("HOLD", 30.0)
    pid = controller.child.process.pid
    results["unwatched_controller_stopped"] = handle_until_failure(
        client, lambda: os.kill(pid, signal.SIGSTOP))
    os.kill(pid, signal.SIGCONT)
    client.close()
    controller.__exit__(None, None, None)
    print(json.dumps(results))


if __name__ == "__main__":
    main()
