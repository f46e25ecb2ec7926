"""Commander lapses: the failures that came from this workflow, not from the robot, and the one
way every workflow recovers from them.

A step of a workflow (a site's compression test, a planning sweep, a MOVE) fails either because
the robot did not do what was asked — a fault, a refused path or command: the workflow stops and
says why — or because the controller stopped listening to this process. That is a lapse:

  - this process fell silent for longer than the controller's commander_timeout (starved of CPU,
    stopped): in a contact mode the watchdog retracted the probe (fault `commander_silent`), and
    the controller refuses its later heartbeats because nobody owns it (rejection `not_owner`);
  - a command datagram never arrived, and its heartbeats are refused (`unknown_heartbeat`).

The controller holds the watchdog's reaction until a HOLD acknowledges it (exam_state_machine.h:
a workflow sending on from stale state cannot put the probe back on the skin unseen), so the
recovery is: wait for the watchdog's RETRACT to end, HOLD, and do the step again from its start.
`is_lapse` judges an exception, `lapse_in_record` a metrics.json failure record
(runtime/failures.py), by the same rule; `repeat_after_lapse` does a step again after a lapse,
`retract` is phases.retract done so.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import TypeVar

from robdvt import _core
from robdvt.runtime import phases
from robdvt.runtime.failures import WorkflowFailure
from robdvt.runtime.lcm_client import CommandRejected, ControllerClient, ControllerFault

COMMANDER_SILENT = "commander_silent"
COMMANDER_SILENT_FLAG = next(f.flag for f in _core.FAULTS if f.name == COMMANDER_SILENT)
LAPSE_REJECTIONS = frozenset({"not_owner", "unknown_heartbeat"})
STEP_ATTEMPTS = 3       # a step is tried this often in all when it fails by a lapse
STATUS_CATCH_UP = 1.0   # s of wall clock: a refused heartbeat can arrive before the status that
                        # shows the watchdog's RETRACT
T = TypeVar("T")


def _lapse(rejection_kind: str | None, fault_names) -> bool:
    return rejection_kind in LAPSE_REJECTIONS or COMMANDER_SILENT in (fault_names or ())


def is_lapse(error: BaseException) -> bool:
    """`error` (from a ControllerClient) says the controller stopped listening to this process."""
    return _lapse(getattr(error, "rejection_kind", None), getattr(error, "names", None))


def lapse_name(error: BaseException) -> str:
    """What the lapse was: "commander_silent" (the watchdog fired) or the rejection kind."""
    if COMMANDER_SILENT in (getattr(error, "names", None) or ()):
        return COMMANDER_SILENT
    return getattr(error, "rejection_kind", "")


def lapse_in_record(record: dict | None) -> bool:
    """A metrics.json failure record (runtime/failures.failure_record) of a lapse."""
    return record is not None and _lapse(record.get("rejection_kind"), record.get("names"))


def recover(client: ControllerClient) -> None:
    """Makes the controller ready for the step again after a lapse: where the watchdog retracted
    the probe, waits for its RETRACT to end and acknowledges it with HOLD."""
    client.handle(STATUS_CATCH_UP)
    if not client.status.fault_flags & COMMANDER_SILENT_FLAG:
        return
    client.wait_for(lambda c: c.status.mode != "RETRACT" or c.status.motion_done,
                    phases.PHASE_TIMEOUT, "the watchdog's RETRACT to end")
    client.command_and_wait("HOLD", phases.PHASE_TIMEOUT)


def _say_lapse(attempt: int, error: BaseException) -> None:
    print(f"robdvt: {error}: the controller stopped listening to this process; sending it again",
          file=sys.stderr)


def repeat_after_lapse(client: ControllerClient, step: Callable[[int], T],
                       on_lapse: Callable[[int, BaseException], None] = _say_lapse,
                       attempts: int = STEP_ATTEMPTS) -> T:
    """step(attempt) for attempt = 1, 2, …: done again from its start, after `recover`, while it
    fails by a lapse (at most `attempts` times in all; on_lapse(attempt, error) is told of each
    lapse before the next attempt); any other failure, or the last lapse, is raised as it is."""
    for attempt in range(1, attempts + 1):
        try:
            return step(attempt)
        except (CommandRejected, ControllerFault) as error:
            if attempt == attempts or not is_lapse(error):
                raise
            recover(client)
            on_lapse(attempt, error)
    raise AssertionError("unreachable")


def retract(client: ControllerClient) -> WorkflowFailure | None:
    """phases.retract, sent again after a lapse; the failure if even that failed."""
    def step(_attempt: int) -> None:
        if (failure := phases.retract(client)) is not None:
            raise failure

    try:
        repeat_after_lapse(client, step)
    except WorkflowFailure as failure:
        return failure
    return None
