"""Scenario (run in a private network namespace): the controller's LCM interface.

Measures the rate at which this process receives and decodes ROBOT_STATE from a controller
running in --realtime, then sends a malformed and an invalid EXAM_COMMAND and a valid MOVE,
and reports what the controller said about them. Prints one JSON object.
"""

from __future__ import annotations

import json
import time

import numpy as np

from robdvt.runtime.controller_process import ControllerProcess
from robdvt.runtime.lcm_client import EXAM_COMMAND, ControllerClient

WINDOW_S = 3.0


def main() -> None:
    with ControllerProcess(duration=15.0) as controller:
        client = ControllerClient()
        client.wait_for_controller(timeout=20.0)
        client.handle(0.5)  # let start-up settle
        start_count, start_wall = client.state_count, time.monotonic()
        start_utime = client.state.utime
        client.handle(WINDOW_S)
        received = client.state_count - start_count
        wall = time.monotonic() - start_wall
        sim = (client.state.utime - start_utime) * 1e-6

        client.lcm.publish(EXAM_COMMAND, b"\x00\x01garbage that is not an exam_command_t")
        client.send("DANCE")
        client.handle(0.3)
        dropped = client.status.dropped_commands
        ticks_before = client.status.tick
        start = np.array(client.state.position)
        target = start + np.array([0.0, 0.05, -0.05])
        client.command_and_wait("MOVE", 15.0, position=target,
                                orientation=list(client.state.orientation))
        client.handle(0.5)
        reached = np.array(client.state.position)
        summary = controller.stop()
    print(json.dumps({
        "received": received,
        "wall_s": wall,
        "rate_hz": received / wall,
        "sim_rate_hz": received / sim,
        "dropped_commands": dropped,
        "ticks_advanced_after_garbage": client.status.tick - ticks_before,
        "move_error_m": float(np.linalg.norm(reached - target)),
        "summary": summary,
    }))


if __name__ == "__main__":
    main()
