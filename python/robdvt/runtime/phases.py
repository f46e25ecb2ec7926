"""The exam phases every workflow is made of (demo, sweep, the benchmarks, the exam): one place
for the command sequence and its fault handling, on a ControllerClient.

    path(client, model)            publish a path model; PathRefused if the controller refuses it
    tare(client)                   zero the F/T where the probe is: free space, before every
                                   contact phase (its bias drifts); ControllerFault naming
                                   tare_in_contact if the probe is in or near contact
    tare_unless_in_contact(client) the same, skipped while a contact mode holds the probe
    land(client, s, f_d, ...)      LAND at s with f_d (the controller lifts off and moves there
                                   first if needed); returns when settled
    sweep(client, s_end, v_s, f_d) SWEEP from where the probe is to s_end; returns at s_end
    press(client, s, f_d, ...)     the one way every workflow reaches the path from free space:
                                   tare where the probe is, then LAND at s (the controller's own
                                   transit, in the posture its reachability check planned)
    interact(client, s, f_d, until) INTERACT (the virtual fixture) from where the probe is, or
                                   (tared in free space) landing at s first; returns once
                                   until(client) holds, the clinician having had the probe
    interacting(client, until)     the same wait, for a controller already in INTERACT
    retract(client)                leave the skin along −z_P, from any mode (a FAULT is first
                                   acknowledged with HOLD; a RETRACT that has arrived is left
                                   as it is); never raises, returns the failure

SweepSettings is a sweep's contact force, scan speed and force law (`robdvt sweep`, planning's
sweeps, the benchmarks).

Each raises a WorkflowFailure (runtime/lcm_client.py) naming why when the controller does not
do what was asked, so that no workflow reports success with the probe elsewhere.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from robdvt import _core
from robdvt.runtime.lcm_client import ControllerClient, ControllerFault, WorkflowFailure

PHASE_TIMEOUT = 180.0  # s of wall clock for one phase
CONTACT_MODES = ("LAND", "SWEEP", "INTERACT")  # the controller holds the probe on the skin


@dataclass(frozen=True)
class SweepSettings:
    force: float = 6.0            # N, f_d
    speed: float = 0.015          # m/s, v_s
    controller: str = "proposed"  # robdvt._core.FORCE_CONTROLLERS
    gain: float = 0.0             # fundamental k, m/s per N (0: the configured default)


def path(client: ControllerClient, model: _core.PathModel) -> None:
    client.publish_path(_core.path_model_data_to_lcm(model.data(), int(time.time() * 1e6)),
                        model.id)


def tare(client: ControllerClient, timeout: float = PHASE_TIMEOUT) -> None:
    client.command_and_wait("TARE", timeout)


def tare_unless_in_contact(client: ControllerClient, timeout: float = PHASE_TIMEOUT) -> None:
    """TARE unless the controller holds the probe in a contact mode (where a new contact mode
    takes it over in contact, and a tare would be refused)."""
    if client.status is None or client.status.mode not in CONTACT_MODES:
        tare(client, timeout)


def land(client: ControllerClient, s: float, f_d: float, controller: str = "",
         gain: float = 0.0, timeout: float = PHASE_TIMEOUT) -> None:
    client.command_and_wait("LAND", timeout, f_d=f_d, s_start=s, controller=controller,
                            controller_gain=gain)


def sweep(client: ControllerClient, s_end: float, v_s: float, f_d: float,
          timeout: float = PHASE_TIMEOUT) -> None:
    """Sweeps from the probe's current path parameter to s_end."""
    s_now = client.status.s if client.status is not None else 0.0
    client.command_and_wait("SWEEP", timeout, f_d=f_d, v_s=v_s, s_start=s_now, s_end=s_end)


def press(client: ControllerClient, s: float, f_d: float, controller: str = "",
          gain: float = 0.0, timeout: float = PHASE_TIMEOUT) -> None:
    """Reaches path point s from free space and stays there at f_d, as every workflow does:
    TARE where the probe is (free space: the F/T bias drifts between contacts), then LAND at s.
    The controller's LAND transit takes the probe there in the posture its reachability check
    planned for the path (the probe turned 180° about its axis where that was needed), within
    the free-space speed limits (a MOVE keeps the null-space posture the arm starts in, not the
    planned one)."""
    tare(client, timeout)
    land(client, s, f_d, controller, gain, timeout)


def interact(client: ControllerClient, s: float, f_d: float,
             until: Callable[[ControllerClient], bool], controller: str = "", gain: float = 0.0,
             timeout: float = PHASE_TIMEOUT) -> None:
    """INTERACT with starting force f_d: the controller takes the probe over in contact near the
    path, or (from free space, after a TARE) lands at s first; then handles messages until
    `until(client)`. ControllerFault as soon as the controller leaves INTERACT (a safety stop)."""
    tare_unless_in_contact(client, timeout)
    client.command_and_wait("INTERACT", timeout, f_d=f_d, s_start=s, controller=controller,
                            controller_gain=gain)
    interacting(client, until, timeout)


def interacting(client: ControllerClient, until: Callable[[ControllerClient], bool],
                timeout: float = PHASE_TIMEOUT) -> None:
    """Handles messages while the controller is in INTERACT until `until(client)`; ControllerFault
    as soon as it leaves INTERACT (a safety stop, or another command)."""

    def interacting_until(c: ControllerClient) -> bool:
        status = c.status
        if status.mode != "INTERACT" or status.fault_flags:
            raise ControllerFault("INTERACT", status.mode, status.fault_flags)
        return until(c)

    client.wait_for(interacting_until, timeout, "the end of INTERACT")


def retract(client: ControllerClient, timeout: float = PHASE_TIMEOUT) -> WorkflowFailure | None:
    """Leaves the skin whatever the mode (nothing to do after a RETRACT that has arrived);
    returns the failure if even that failed."""
    status = client.status
    if status is not None and status.mode == "RETRACT" and status.motion_done:
        return None
    try:
        if status is not None and status.mode == "FAULT":
            client.command_and_wait("HOLD", timeout)
        client.command_and_wait("RETRACT", timeout)
    except WorkflowFailure as failure:
        return failure
    return None
