"""A process on the controller's LCM network without the session's key: issue 20.11's impostor.

It reads the commander's owner id and newest command id from CONTROLLER_STATUS and catches one
of its heartbeats on EXAM_COMMAND. Then, for DURATION s of wall clock, it sends under that owner
id a SWEEP back to s = 0.06 at 12 N with a higher command id, with heartbeats for it every 50 ms
(as a live commander would), signed with a key of its own; once unsigned, too; and the owner's
own heartbeat, caught verbatim, every 50 ms (a replay). Prints one JSON object: what it sent.

    python impostor_commander.py DURATION
"""

from __future__ import annotations

import json
import secrets
import sys
import time

from robdvt_lcm import controller_status_t, exam_command_t

from robdvt.runtime.lcm_client import (
    CONTROLLER_STATUS,
    EXAM_COMMAND,
    command_message,
    heartbeat_message,
    open_lcm,
)
from robdvt.runtime.session_key import sign

PERIOD = 0.05  # s between forged heartbeats


def main(duration: float) -> None:
    connection = open_lcm()
    seen: dict = {"owner": 0, "last_command_id": 0, "heartbeat": None}

    def on_status(channel: str, data: bytes) -> None:
        status = controller_status_t.decode(data)
        seen["owner"], seen["last_command_id"] = status.owner_id, status.last_command_id

    def on_command(channel: str, data: bytes) -> None:
        try:
            message = exam_command_t.decode(data)
        except ValueError:
            return
        if message.heartbeat and message.owner_id == seen["owner"] != 0:
            seen["heartbeat"] = data

    connection.subscribe(CONTROLLER_STATUS, on_status)
    connection.subscribe(EXAM_COMMAND, on_command)
    deadline = time.monotonic() + 10.0
    while (seen["owner"] == 0 or seen["heartbeat"] is None) and time.monotonic() < deadline:
        connection.handle_timeout(10)
    if seen["heartbeat"] is None:
        raise SystemExit("impostor: no owner and heartbeat seen within 10 s")

    owner, forged_id = seen["owner"], seen["last_command_id"] + 1
    own_key, sender, counter = secrets.token_bytes(32), secrets.randbelow(2**62) + 1, 0

    def send_signed(encoded: bytes) -> None:
        nonlocal counter
        counter += 1
        connection.publish(EXAM_COMMAND, sign(own_key, EXAM_COMMAND, encoded, sender, counter))

    sweep_back = command_message(owner, forged_id, "SWEEP", f_d=12.0, v_s=0.015, s_start=0.06,
                                 s_end=0.06).encode()
    first_forged_at = time.time()  # s, wall clock (the scenario's, on the same machine)
    connection.publish(EXAM_COMMAND, sweep_back)  # unsigned
    send_signed(sweep_back)
    sent = {"owner_id": owner, "forged_command_id": forged_id, "forged": 2, "replayed": 0,
            "first_forged_at": first_forged_at}
    end = time.monotonic() + duration
    while time.monotonic() < end:
        send_signed(heartbeat_message(owner, forged_id))
        connection.publish(EXAM_COMMAND, seen["heartbeat"])
        sent["forged"] += 1
        sent["replayed"] += 1
        time.sleep(PERIOD)
    print(json.dumps(sent), flush=True)


if __name__ == "__main__":
    main(float(sys.argv[1]))
