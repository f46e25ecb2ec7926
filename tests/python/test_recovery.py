"""runtime.recovery: a step that failed because of this process (a command never received, or
this process silent past the commander timeout) is done again, after the watchdog's retract is
acknowledged with HOLD; a failure of the robot is raised at once; metrics.json failure records
are judged by the same rule."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from robdvt import _core
from robdvt.runtime import recovery
from robdvt.runtime.failures import failure_record
from robdvt.runtime.lcm_client import CommandRejected, ControllerFault, ControllerTakenOver

SILENT = recovery.COMMANDER_SILENT_FLAG
OTHER_FAULT = next(f.flag for f in _core.FAULTS if f.name != "commander_silent")
NEVER_RECEIVED = CommandRejected("controller rejected MOVE (command 4): heartbeat for command 4, "
                                 "but the last accepted command of owner 9 is 3",
                                 "unknown_heartbeat")
SILENT_TOO_LONG = CommandRejected("controller rejected SWEEP (command 7): heartbeat from 9, which "
                                  "does not own the controller", "not_owner")
BAD_FIELD = CommandRejected("controller rejected LAND (command 2): field 'f_d': 30",
                            "invalid_field")


class FakeClient:
    """Enough of a ControllerClient for recover(): a status, and the commands it was sent."""

    def __init__(self, fault_flags: int = 0) -> None:
        self.status = SimpleNamespace(fault_flags=fault_flags, mode="RETRACT", motion_done=True)
        self.commands: list[str] = []

    def handle(self, timeout: float) -> None:
        pass

    def wait_for(self, condition, timeout: float, what: str) -> None:
        assert condition(self), what

    def command_and_wait(self, mode: str, timeout: float, **fields) -> None:
        self.commands.append(mode)
        if mode == "HOLD":
            self.status.fault_flags = 0


def failing(*errors):
    """A step that raises `errors` in turn, then returns its attempt number; its calls in .calls."""
    def step(attempt):
        step.calls.append(attempt)
        if len(step.calls) <= len(errors):
            raise errors[len(step.calls) - 1]
        return attempt
    step.calls = []
    return step


def quiet(attempt, error):
    pass


def test_a_command_never_received_is_sent_again_without_a_hold():
    client = FakeClient()
    step = failing(NEVER_RECEIVED)
    assert recovery.repeat_after_lapse(client, step, quiet) == 2
    assert step.calls == [1, 2] and client.commands == []


def test_after_the_watchdog_retracted_a_silent_process_the_hold_comes_first():
    for error in (ControllerFault("LAND", "RETRACT", SILENT), SILENT_TOO_LONG):
        client = FakeClient(fault_flags=SILENT)
        lapses: list[int] = []
        step = failing(error)
        assert recovery.repeat_after_lapse(client, step, lambda a, e, told=lapses: told.append(a)) == 2
        assert client.commands == ["HOLD"] and lapses == [1]


def test_a_failure_of_the_robot_is_raised_at_once():
    client = FakeClient(fault_flags=OTHER_FAULT)
    for error in (ControllerFault("SWEEP", "RETRACT", OTHER_FAULT), BAD_FIELD,
                  ControllerTakenOver("commander 5 took over")):
        step = failing(error)
        with pytest.raises(type(error)):
            recovery.repeat_after_lapse(client, step, quiet)
        assert step.calls == [1] and client.commands == []


def test_it_gives_up_after_step_attempts():
    client = FakeClient()
    step = failing(*[NEVER_RECEIVED] * recovery.STEP_ATTEMPTS)
    with pytest.raises(CommandRejected):
        recovery.repeat_after_lapse(client, step, quiet)
    assert step.calls == list(range(1, recovery.STEP_ATTEMPTS + 1))


def test_a_failure_record_is_judged_by_the_same_rule():
    assert recovery.lapse_in_record(failure_record(SILENT_TOO_LONG))
    assert recovery.lapse_in_record(failure_record(NEVER_RECEIVED))
    assert recovery.lapse_in_record(failure_record(ControllerFault("SWEEP", "RETRACT", SILENT)))
    assert not recovery.lapse_in_record(failure_record(BAD_FIELD))
    assert not recovery.lapse_in_record(failure_record(ControllerFault("SWEEP", "RETRACT",
                                                                       OTHER_FAULT)))
    assert not recovery.lapse_in_record(None)
    assert failure_record(BAD_FIELD)["rejection_kind"] == "invalid_field"


def test_a_lapse_is_named_by_what_the_controller_said():
    assert recovery.lapse_name(ControllerFault("SWEEP", "RETRACT", SILENT)) == "commander_silent"
    assert recovery.lapse_name(SILENT_TOO_LONG) == "not_owner"
    assert recovery.lapse_name(NEVER_RECEIVED) == "unknown_heartbeat"
