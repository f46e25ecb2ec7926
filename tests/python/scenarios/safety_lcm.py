"""Scenario (run in a private network namespace): the controller's inputs under abuse, over LCM.

The controller (--fast, real process) sweeps the default phantom's oracle path for commander A
while this process sends it the issue-9 datagrams (a HOLD whose `mode` length field is 0,
0xFFFFFFFF or 0x80000000) and RANDOM_MESSAGES random or mutated messages on every input
channel, signed with the session's key when they can carry a MAC (so that they reach the
decoders behind the MAC check; the rest are dropped as unauthenticated). Then commander B tries to take over without and with `takeover`, and sweeps back to
s = 0 from where the probe is. Prints one JSON object.
"""

from __future__ import annotations

import json
import random
import tempfile
from pathlib import Path

import numpy as np
from robdvt._core import channels
from robdvt_lcm import exam_command_t

from robdvt.path.io import encode_lcm
from robdvt.runtime import phases
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, ControllerProcess
from robdvt.runtime.lcm_client import (
    EXAM_COMMAND,
    PATH_MODEL,
    CommandRejected,
    ControllerClient,
    ControllerTakenOver,
)
from robdvt.runtime.session_key import FINGERPRINT_BYTES, TRAILER_BYTES, publish_signed
from robdvt.runtime.trace import load_trace, stack
from robdvt.sim.oracle import oracle_path_model

RANDOM_MESSAGES = 3000
MODE_LENGTH_AT = 8 + 8 + 8 + 8 + 1 + 1  # fingerprint, utime, owner_id, command_id, two booleans


def corrupted_holds() -> list[bytes]:
    hold = exam_command_t()
    hold.owner_id = 7
    hold.command_id = 1
    hold.mode = "HOLD"
    hold.controller = ""
    encoded = bytearray(hold.encode())
    messages = []
    for length in (0, 0xFFFFFFFF, 0x80000000):
        corrupted = bytearray(encoded)
        corrupted[MODE_LENGTH_AT:MODE_LENGTH_AT + 4] = length.to_bytes(4, "big")
        messages.append(bytes(corrupted))
    return messages


def random_messages(rng: random.Random, templates: list[bytes]) -> list[bytes]:
    messages = []
    for _ in range(RANDOM_MESSAGES):
        if rng.random() < 0.4:
            messages.append(bytes(rng.getrandbits(8) for _ in range(rng.randrange(600))))
            continue
        message = bytearray(rng.choice(templates))
        for _ in range(rng.randrange(1, 8)):
            message[rng.randrange(len(message))] ^= rng.randrange(1, 256)
        messages.append(bytes(message[:rng.randrange(1, len(message) + 1)]))
    return messages


def main() -> None:
    model = oracle_path_model(DEFAULT_PHANTOM)
    with tempfile.TemporaryDirectory() as scratch:
        trace_path = Path(scratch) / "trace.csv"
        with ControllerProcess(fast=True, trace=trace_path, sensors=False) as controller:
            a = ControllerClient()
            b = ControllerClient()
            a.wait_for_controller(timeout=30.0)
            phases.path(a, model)
            phases.land(a, 0.0, 6.0)
            a.send("SWEEP", f_d=6.0, v_s=0.015, s_start=0.0, s_end=1.0)
            a.wait_for(lambda c: c.status.phase == "sweeping", 30.0, "sweeping")
            rng = random.Random(9)
            command = exam_command_t()
            command.owner_id, command.command_id, command.mode, command.controller = 5, 9, "MOVE", ""
            templates = [command.encode(), encode_lcm(model, 1)]
            for message in corrupted_holds() + random_messages(rng, templates):
                channel = EXAM_COMMAND if rng.random() < 0.7 else rng.choice([PATH_MODEL, channels.CAMERA_REQUEST])
                if channel != channels.CAMERA_REQUEST and len(message) >= FINGERPRINT_BYTES + TRAILER_BYTES:
                    publish_signed(a.lcm, channel, message)
                else:
                    a.lcm.publish(channel, message)
                a.handle(0.0005)
            a.handle(0.5)
            s_before_takeover = a.status.s
            sweeping_after_abuse = a.status.mode == "SWEEP" and a.status.fault_flags == 0
            b.wait_for_controller()
            try:
                b.command_and_wait("HOLD", 10.0)
                b_rejected = None
            except CommandRejected as error:
                b_rejected = str(error)
            b.command_and_wait("HOLD", 10.0, takeover=True)
            try:
                a.wait_for(lambda c: False, 2.0, "nothing")
                a_taken_over = None
            except ControllerTakenOver as error:
                a_taken_over = str(error)
            holding_at = b.status.s
            b.command_and_wait("SWEEP", 120.0, f_d=6.0, v_s=0.015, s_start=0.0, s_end=0.0)
            summary = controller.stop()
        trace = load_trace(trace_path)
    back = np.flatnonzero(trace["t"] > trace["t"][np.flatnonzero(trace["mode"] == "HOLD")[-1]])
    speed = np.linalg.norm(stack(trace, "vx", "vy", "vz"), axis=1)
    print(json.dumps({
        "sweeping_after_abuse": bool(sweeping_after_abuse),
        "s_before_takeover": s_before_takeover,
        "holding_at": holding_at,
        "b_rejected_without_takeover": b_rejected,
        "a_taken_over": a_taken_over,
        "sweep_back_max_speed_m_s": float(speed[back].max()),
        "sweep_back_final_s": float(trace["s"][-1]),
        "summary": summary,
    }))


if __name__ == "__main__":
    main()
