"""planning.workflow.lapsed / resending: a command that failed because of this process (never
received, or this process fell silent past the commander timeout) is sent again, after the
watchdog's retract is acknowledged with HOLD; a failure of the robot is raised at once."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from robdvt import _core
from robdvt.planning import workflow
from robdvt.runtime.lcm_client import CommandRejected, ControllerFault

SILENT = workflow.COMMANDER_SILENT
OTHER_FAULT = next(f.flag for f in _core.FAULTS if f.name != "commander_silent")
NEVER_RECEIVED = CommandRejected("controller rejected MOVE (command 4): heartbeat for command 4, "
                                 "but the last accepted command of owner 9 is 3")


class FakeClient:
    """Enough of a ControllerClient for lapsed(): a status, and the commands it was sent."""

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
    """An action that raises `errors` in turn, then returns "done"; its calls in .calls."""
    def action(client):
        action.calls += 1
        if action.calls <= len(errors):
            raise errors[action.calls - 1]
        return "done"
    action.calls = 0
    return action


def test_a_command_never_received_is_sent_again_without_a_hold():
    client = FakeClient()
    action = failing(NEVER_RECEIVED)
    assert workflow.resending(client, action, client) == "done"
    assert action.calls == 2 and client.commands == []


def test_after_the_watchdog_retracted_a_silent_process_the_hold_comes_first():
    client = FakeClient(fault_flags=SILENT)
    action = failing(ControllerFault("LAND", "RETRACT", SILENT))
    assert workflow.resending(client, action, client) == "done"
    assert action.calls == 2 and client.commands == ["HOLD"]


def test_a_fault_of_the_robot_is_raised_at_once():
    client = FakeClient(fault_flags=OTHER_FAULT)
    action = failing(ControllerFault("SWEEP", "RETRACT", OTHER_FAULT))
    with pytest.raises(ControllerFault):
        workflow.resending(client, action, client)
    assert action.calls == 1 and client.commands == []
    rejected = failing(CommandRejected("controller rejected LAND (command 2): field 'f_d': 30"))
    with pytest.raises(CommandRejected):
        workflow.resending(client, rejected, client)
    assert rejected.calls == 1


def test_it_gives_up_after_command_sends_attempts():
    client = FakeClient()
    action = failing(*[NEVER_RECEIVED] * workflow.COMMAND_SENDS)
    with pytest.raises(CommandRejected):
        workflow.resending(client, action, client)
    assert action.calls == workflow.COMMAND_SENDS
