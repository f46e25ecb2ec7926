"""Scenario (run in a private network namespace): the window a person can push, under Xvfb.
A real-time controller with its sensors (US_FRAME) lands at s = 0.3 and enters INTERACT; a
VESSEL_OBS is published for the viewer's outline; build/robdvt_viewer opens on a virtual display
and writes a screenshot; xdotool then drags the probe handle sideways (along the path) for 4 s,
and holds the space bar (the pedal) for 1 s. Prints one JSON object: s and f_d before and after,
the pedal as the controller saw it, the hand's force as the controller estimated it, the viewer's
summary, and the screenshot's path.
"""

from __future__ import annotations

import itertools
import json
import os
import subprocess
import tempfile
import time
from pathlib import Path

import lcm
import numpy as np
from robdvt_lcm import vessel_obs_t

from robdvt import _core
from robdvt.runtime import phases
from robdvt.runtime.controller_process import (
    DEFAULT_PHANTOM,
    REPO_ROOT,
    ControllerProcess,
    controller_binary,
)
from robdvt.runtime.lcm_client import ControllerClient
from robdvt.sim.oracle import oracle_path_model

CONFIG = REPO_ROOT / "config" / "controller.yaml"
WIDTH, HEIGHT = 800, 600
SITE = 0.3


def start_display() -> tuple[subprocess.Popen, str]:
    """Xvfb on a free display number (-displayfd), loopback-only (-nolisten tcp)."""
    read, write = os.pipe()
    xvfb = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0",
                             f"{WIDTH}x{HEIGHT}x24", "-nolisten", "tcp"],
                            pass_fds=(write,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write)
    with os.fdopen(read) as pipe:
        number = pipe.readline().strip()
    if not number:
        raise RuntimeError("Xvfb did not start")
    return xvfb, f":{number}"


def vessel_message(frame_index: int) -> bytes:
    message = vessel_obs_t()
    message.frame_index = frame_index
    message.found = True
    message.centroid_px = [80.0, 128.0]
    message.lumen_area_mm2 = 12.0
    message.lumen_state = "open"
    message.orientation = [1.0, 0.0, 0.0, 0.0]
    message.state_probability = [1.0, 0.0, 0.0, 0.0]
    message.rate_divisor = 1
    return message.encode()


def main() -> None:
    work = Path(tempfile.mkdtemp())
    screenshot = work / "viewer.ppm"
    model = oracle_path_model(DEFAULT_PHANTOM)
    out: dict = {"screenshot": str(screenshot)}
    xvfb, display = start_display()
    viewer = None
    try:
        # The commander here shares 2 loaded cores with software OpenGL: a 5 s heartbeat
        # timeout instead of 0.5 s keeps a starved test from ending INTERACT (nothing else changes).
        config = work / "controller.yaml"
        config.write_text(CONFIG.read_text().replace("commander_timeout: 0.5", "commander_timeout: 5.0"))
        if "commander_timeout: 5.0" not in config.read_text():
            raise RuntimeError(f"{CONFIG}: no 'commander_timeout: 0.5' to lengthen")
        with ControllerProcess(sensors=True, config=config) as controller:
            client = ControllerClient()
            client.wait_for_controller(timeout=30.0)
            phases.path(client, model)
            phases.land(client, SITE, 3.0)
            client.command_and_wait("INTERACT", phases.PHASE_TIMEOUT, f_d=3.0, s_start=SITE)
            publisher = lcm.LCM()
            # Software OpenGL (llvmpipe) on one thread, niced: the commander must keep its
            # heartbeat on this 2-core machine.
            viewer = subprocess.Popen(
                ["nice", "-n", "10", str(controller_binary().parent / "robdvt_viewer"), "--phantom",
                 str(DEFAULT_PHANTOM), "--width", str(WIDTH), "--height", str(HEIGHT),
                 "--screenshot", str(screenshot), "--screenshot-after", "4", "--duration", "40"],
                env={**os.environ, "DISPLAY": display, "LP_NUM_THREADS": "1"}, stdout=subprocess.PIPE,
                stderr=subprocess.PIPE, text=True)
            started = time.monotonic()
            record: list[tuple[float, float, float, bool, list[float]]] = []

            def watch(seconds: float) -> None:
                end = time.monotonic() + seconds
                while time.monotonic() < end:
                    client.handle(0.02)
                    status = client.status
                    if status.mode != "INTERACT":
                        gaps = [b[0] - a[0] for a, b in itertools.pairwise(record)]
                        raise RuntimeError(f"left INTERACT for {status.mode}: "
                                           f"{_core.fault_names(status.fault_flags)} "
                                           f"after {time.monotonic() - started:.2f} s; "
                                           f"longest gap {max(gaps, default=0):.3f} s")
                    record.append((time.monotonic() - started, status.s, status.f_d,
                                   status.pedal_pressed, list(status.interaction_force)))
                    publisher.publish(_core.channels.VESSEL_OBS, vessel_message(0))

            def xdotool(*args: str) -> None:
                """One xdotool command, the client heartbeating meanwhile (--sync waits)."""
                tool = subprocess.Popen(["xdotool", *args], env={**os.environ, "DISPLAY": display})
                while tool.poll() is None:
                    watch(0.02)
                if tool.returncode != 0:
                    raise RuntimeError(f"xdotool {' '.join(args)}: exit {tool.returncode}")

            watch(5.0)  # the viewer opens, poses the robot, writes its screenshot
            out["before"] = {"s": client.status.s, "f_d": client.status.f_d}
            cx, cy = WIDTH // 2, HEIGHT // 2
            xdotool("mousemove", "--sync", str(cx), str(cy), "mousedown", "1")
            for step in range(1, 11):
                xdotool("mousemove", str(cx + 4 * step), str(cy))
                watch(0.05)
            watch(4.0)
            xdotool("mouseup", "1")
            watch(1.0)
            out["after_drag"] = {"s": client.status.s, "f_d": client.status.f_d}
            xdotool("keydown", "space")
            watch(1.0)
            xdotool("keyup", "space")
            watch(1.0)
            out["after_pedal"] = {"s": client.status.s, "f_d": client.status.f_d}
            out["pedal_seen"] = any(entry[3] for entry in record)
            out["interaction_force_max_n"] = max(float(np.linalg.norm(entry[4])) for entry in record)
            out["pedal_released_at_end"] = not record[-1][3]
            xdotool("key", "Escape")
            stdout, stderr = viewer.communicate(timeout=30)
            out["viewer_returncode"] = viewer.returncode
            out["viewer_stderr"] = stderr[-2000:]
            lines = [line for line in stdout.splitlines() if line.startswith("{")]
            out["viewer"] = json.loads(lines[-1]) if lines else None
            phases.retract(client)
            out["controller"] = {k: v for k, v in controller.stop().items()
                                 if k in ("operator_wrenches", "dropped_operator_wrenches",
                                          "pedal_messages", "dropped_pedal_messages")}
    finally:
        if viewer is not None and viewer.poll() is None:
            viewer.kill()
        xvfb.terminate()
        xvfb.wait(timeout=10)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
