"""Scenario (run in a private network namespace): the window a person can push, under Xvfb.
A real-time controller with its sensors (US_FRAME) lands at s = 0.3 and enters INTERACT; a
VESSEL_OBS is published for the viewer's outline; build/robdvt_viewer opens on a virtual display
and writes a screenshot; xdotool then drags the probe handle sideways (along the path) for 4 s
once the viewer pushes, and holds the space bar (the pedal) for 1 s; then, the pedal held,
presses the handle into the skin (a drag down the window) until f_d has risen 3 N. Each step
waits for the viewer's own SIM_OPERATOR_WRENCH and PEDAL messages (a loaded machine starves the
niced viewer: a fixed wait let go before the viewer had pushed). Prints one JSON object: s and
f_d before and after each step, the pedal as the controller saw it, the hand's force as the
controller estimated it, the contact force during the press, the viewer's summary, and the
screenshot's path.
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
from robdvt_lcm import pedal_t, vessel_obs_t, wrench_t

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
WAIT_LIMIT = 120.0  # s of wall clock for the viewer to act on a scripted input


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
                 "--screenshot", str(screenshot), "--screenshot-after", "4"],
                env={**os.environ, "DISPLAY": display, "LP_NUM_THREADS": "1"}, stdout=subprocess.PIPE,
                stderr=subprocess.PIPE, text=True)
            started = time.monotonic()
            record: list[tuple[float, float, float, bool, list[float], float]] = []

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
                                   status.pedal_pressed, list(status.interaction_force), status.f))
                    publisher.publish(_core.channels.VESSEL_OBS, vessel_message(0))

            def xdotool(*args: str) -> None:
                """One xdotool command, the client heartbeating meanwhile (--sync waits)."""
                tool = subprocess.Popen(["xdotool", *args], env={**os.environ, "DISPLAY": display})
                while tool.poll() is None:
                    watch(0.02)
                if tool.returncode != 0:
                    raise RuntimeError(f"xdotool {' '.join(args)}: exit {tool.returncode}")

            # What the viewer sends, as the controller gets it: each step waits for it (however
            # late a loaded machine lets the niced viewer act on a scripted input).
            wrenches: list[tuple[float, float]] = []  # (|force| N, hold s) of SIM_OPERATOR_WRENCH
            pedal_heard: list[bool] = []

            def on_wrench(channel: str, data: bytes) -> None:
                message = wrench_t.decode(data)
                wrenches.append((float(np.linalg.norm(message.force)), message.hold))

            client.lcm.subscribe(_core.channels.SIM_OPERATOR_WRENCH, on_wrench)
            client.lcm.subscribe(_core.channels.PEDAL,
                                 lambda channel, data: pedal_heard.append(pedal_t.decode(data).pressed))

            def wait_until(condition, what: str) -> None:
                end = time.monotonic() + WAIT_LIMIT
                while not condition():
                    if time.monotonic() > end:
                        raise RuntimeError(f"the viewer's {what} not seen within {WAIT_LIMIT:g} s")
                    watch(0.02)

            def drag(moves: list[tuple[int, int]], what: str, hold: float = 0.0,
                     until=lambda: True) -> None:
                """Presses the button on the handle and moves the pointer; once the viewer
                pushes, keeps pushing for `hold` s and until `until()`; lets go and waits for the
                viewer's hold-0 message."""
                since = len(wrenches)
                xdotool("mousemove", "--sync", str(cx), str(cy), "mousedown", "1")
                for x, y in moves:
                    xdotool("mousemove", str(x), str(y))
                    watch(0.05)
                wait_until(lambda: any(force > 2.0 for force, _ in wrenches[since:]), what)
                pushing_since = time.monotonic()
                wait_until(lambda: time.monotonic() - pushing_since >= hold and until(), what)
                since = len(wrenches)
                xdotool("mouseup", "1")
                wait_until(lambda: any(hold == 0.0 for _, hold in wrenches[since:]), "letting go")
                watch(1.0)

            def pedal(down: bool) -> None:
                xdotool("keydown" if down else "keyup", "space")
                wait_until(lambda: pedal_heard and pedal_heard[-1] == down
                           and client.status.pedal_pressed == down, "pedal")
                watch(1.0)

            watch(5.0)  # the viewer opens, poses the robot, writes its screenshot
            out["before"] = {"s": client.status.s, "f_d": client.status.f_d}
            cx, cy = WIDTH // 2, HEIGHT // 2
            drag([(cx - 4 * step, cy) for step in range(1, 11)], "drag on the handle", hold=4.0)
            out["after_drag"] = {"s": client.status.s, "f_d": client.status.f_d}
            pedal(True)
            pedal(False)
            out["after_pedal"] = {"s": client.status.s, "f_d": client.status.f_d}
            # The press: the pedal held, the handle dragged 80 px down the window (into the skin)
            # until f_d has risen 3 N.
            press_from = len(record)
            pedal(True)
            f_d_before = client.status.f_d
            drag([(cx, cy + 8 * step) for step in range(1, 11)], "press raising f_d",
                 until=lambda: client.status.f_d > f_d_before + 3.0)
            out["after_press"] = {"s": client.status.s, "f_d": client.status.f_d}
            pedal(False)
            pressed = record[press_from:]
            out["press"] = {"contact_force_max_n": max(entry[5] for entry in pressed),
                            "f_d_max_n": max(entry[2] for entry in pressed),
                            "hand_along_axis_max_n": max(abs(entry[4][2]) for entry in pressed),
                            "s_range": [min(e[1] for e in pressed), max(e[1] for e in pressed)]}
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
            out["max_contact_force"] = _core.controller_limits(str(config)).max_contact_force
    finally:
        if viewer is not None and viewer.poll() is None:
            viewer.kill()
        xvfb.terminate()
        xvfb.wait(timeout=10)
    print(json.dumps(out))


if __name__ == "__main__":
    main()
