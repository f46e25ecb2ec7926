"""A commander's heartbeats from a process of its own at a real-time priority, so that a workflow
starved of CPU does not lose the controller's 0.5 s robot-time watchdog.

The kernel shares CPU between sessions first (sched_autogroup) and runs every SCHED_FIFO task on
the machine (other controllers' 1 kHz loops) before any ordinary process, whatever the nice
values: a workflow beside other sessions' benchmarks was seen unscheduled for 0.4-2.5 s while it
waited in select(). The keeper runs at SCHED_FIFO KEEPER_PRIORITY (under the controller's LCM
thread, 70, and tick, 80; above lcm-logger, 20) when permitted, and costs next to nothing.

The workflow (ControllerClient(keep_alive=True), robdvt/runtime/lcm_client.py) writes
KEEPER_RECORDs to the keeper's stdin: the id of the command to keep alive, or KEEPER_NO_COMMAND,
whenever that changes and at least every KEEPER_ALIVE_PERIOD while its loop runs; each record is
its proof of life. The keeper sends a heartbeat for the command every HEARTBEAT_PERIOD while the
newest record is at most LIVENESS_WINDOW old. So a starved workflow keeps the controller for up
to LIVENESS_WINDOW, a hung one loses it LIVENESS_WINDOW plus the watchdog's timeout after its
last record, and one that ends loses it after the watchdog's timeout alone (its end closes the
pipe and the keeper exits).

`python -m robdvt.runtime.heartbeat_keeper OWNER_ID [LCM_URL]`, for a controller in real time;
its heartbeats are signed with the session's key ($ROBDVT_SESSION_KEY, robdvt/runtime/session_key.py).
"""

from __future__ import annotations

import os
import select
import sys
import time

from robdvt.runtime.lcm_client import (
    EXAM_COMMAND,
    HEARTBEAT_PERIOD,
    KEEPER_NO_COMMAND,
    KEEPER_RECORD,
    heartbeat_message,
    open_lcm,
)
from robdvt.runtime.processes import set_fifo
from robdvt.runtime.session_key import publish_signed

KEEPER_PRIORITY = 30
LIVENESS_WINDOW = 2.0  # s of wall clock a record vouches for the workflow
MIN_WAIT = 0.005  # s: the least the keeper sleeps between wake-ups (it never spins at FIFO)


def keep(owner_id: int, url: str | None, records: int) -> None:
    """Heartbeats for the command the newest record of file descriptor `records` names, while
    that record is fresh; returns when `records` ends."""
    connection = open_lcm(url)
    command_id, heard, last_sent = KEEPER_NO_COMMAND, time.monotonic(), 0.0
    pending = b""
    while True:
        now = time.monotonic()
        active = command_id != KEEPER_NO_COMMAND and now - heard <= LIVENESS_WINDOW
        wait = max(MIN_WAIT, last_sent + HEARTBEAT_PERIOD - now) if active else HEARTBEAT_PERIOD
        if select.select([records], [], [], wait)[0]:
            data = os.read(records, 4096)
            if not data:
                return
            pending += data
            whole = len(pending) - len(pending) % KEEPER_RECORD.size
            if whole:
                (command_id,) = KEEPER_RECORD.unpack_from(pending, whole - KEEPER_RECORD.size)
                pending = pending[whole:]
                heard = time.monotonic()
        now = time.monotonic()
        if (command_id != KEEPER_NO_COMMAND and now - heard <= LIVENESS_WINDOW
                and now - last_sent >= HEARTBEAT_PERIOD):
            publish_signed(connection, EXAM_COMMAND, heartbeat_message(owner_id, command_id))
            last_sent = now


def main(argv: list[str]) -> int:
    if len(argv) not in (1, 2) or not argv[0].isdigit():
        print("usage: python -m robdvt.runtime.heartbeat_keeper OWNER_ID [LCM_URL] "
              f"(got {argv})", file=sys.stderr)
        return 2
    if not set_fifo(0, KEEPER_PRIORITY):
        print(f"heartbeat keeper: SCHED_FIFO {KEEPER_PRIORITY} not permitted; at normal priority "
              "a starved workflow can still lose the controller", file=sys.stderr)
    keep(int(argv[0]), argv[1] if len(argv) == 2 else None, sys.stdin.fileno())
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
