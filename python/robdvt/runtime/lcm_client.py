"""Talking to the controller over LCM: the newest ROBOT_STATE / CONTROLLER_STATUS, and
EXAM_COMMANDs as one commander (owner) of the controller.

The controller takes commands from one owner at a time (cpp/include/robdvt/loop/
command_arbiter.h): this client's first command claims it for a random owner id, its command
ids increase, and while it waits it sends heartbeats (at least every HEARTBEAT_PERIOD of wall
clock and every HEARTBEAT_ROBOT_PERIOD of robot time, so that the robot-time watchdog never
trips on a live client, in --fast too). A client of a controller in real time can also have them
sent by a heartbeat keeper (robdvt/runtime/heartbeat_keeper.py), a process of its own at a
real-time priority, while this one is starved of CPU. Every way a command can fail raises a
WorkflowFailure naming why: the controller faulted, rejected the command, refused the path, or
another commander took over.

Every wait, however it is written, handles messages through handle(), which ends it with a named
failure as soon as what it waits for cannot come: a watched process ended (ProcessEnded), the
robot clock stopped advancing for ROBOT_CLOCK_STALL s of this client's own polling
(RobotClockStalled: the controller stopped, hung or unreachable), or another commander took the
controller (ControllerTakenOver); each wait also has a wall-clock bound.

A controller in lockstep (CONTROLLER_STATUS.lockstep; robdvt_controller --lockstep) lets its
robot time run only a little ahead of what its owner has handled: this client, once it owns it,
acknowledges on LOCKSTEP_ACK the newest state it has handled whenever it has caught up with the
messages waiting (handle()), and says it leaves when it is closed.
"""

from __future__ import annotations

import os
import random
import select
import struct
import subprocess
import sys
import time
from collections.abc import Callable, Sequence

import lcm
import numpy as np
from robdvt_lcm import controller_status_t, exam_command_t, lockstep_ack_t, robot_state_t

from robdvt import _core
from robdvt.runtime.failures import ProcessEnded, WorkflowFailure
from robdvt.runtime.processes import describe_exit, die_with_parent
from robdvt.runtime.session_key import publish_signed

ROBOT_STATE = _core.channels.ROBOT_STATE
CONTROLLER_STATUS = _core.channels.CONTROLLER_STATUS
EXAM_COMMAND = _core.channels.EXAM_COMMAND
PATH_MODEL = _core.channels.PATH_MODEL
LOCKSTEP_ACK = _core.channels.LOCKSTEP_ACK
HEARTBEAT_PERIOD = 0.05        # s of wall clock
HEARTBEAT_ROBOT_PERIOD = 0.05  # s of robot time (--fast runs tens of times faster than the wall)
# s of this client's own polling without a newer ROBOT_STATE: the robot clock has stopped. A
# --fast controller pauses for a silent commander for at most 2 s; a starved client's unscheduled
# time is not counted (at most LIVENESS_POLL_GAP of any gap between two polls).
ROBOT_CLOCK_STALL = 5.0
LIVENESS_POLL_GAP = 0.05
LIVENESS_CHECK_PERIOD = 0.05  # s of wall clock between checks of the watched processes
# s of polling for the controller to acknowledge a command (take it, refuse it or fault): it
# takes one within a tick of its LCM thread, so none means the command never reached it.
ACKNOWLEDGE_TIMEOUT = 3.0
# What a client writes to its heartbeat keeper's stdin: the id of the command to keep alive, or
# KEEPER_NO_COMMAND; one whenever it changes and at least every KEEPER_ALIVE_PERIOD of wall clock
# while the client's loop runs (each is its proof of life).
KEEPER_RECORD = struct.Struct("<q")
KEEPER_NO_COMMAND = -1
KEEPER_ALIVE_PERIOD = 0.1  # s of wall clock
# LCM's own default URL (loopback-only, ttl 0) with a 4 MiB socket receive buffer (the kernel
# caps it at net.core.rmem_max): 1 kHz ROBOT_STATE + CONTROLLER_STATUS and 30 Hz US frames fill
# the 208 KiB default in ~0.1 s, so a subscriber starved that long on a busy machine lost messages.
DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304"
ROBOT_STATE_UTIME = struct.Struct(">q")  # robot_state_t's first field, big-endian
RECORDED_COLUMNS = ("t", "tick", "mode", "phase", "x", "y", "z", "qw", "qx", "qy", "qz", "s",
                    "f_d", "f", "e_f", "probe_flipped", "fault_flags")


class PollingClock:
    """The time a process spent polling: wall clock, except that a gap between two ticks counts
    as at most LIVENESS_POLL_GAP (the time a starved process was not scheduled is not counted)."""

    def __init__(self) -> None:
        self.total = 0.0
        self._last: float | None = None

    def tick(self) -> float:
        now = time.monotonic()
        if self._last is not None:
            self.total += min(now - self._last, LIVENESS_POLL_GAP)
        self._last = now
        return self.total

    def reset(self) -> None:
        self.total = 0.0


def status_is_before(status: controller_status_t | None, command_id: int) -> bool:
    """The controller has neither taken command `command_id` (of this owner) nor anything later."""
    return status is None or status.last_command_id < command_id


class ControllerFault(WorkflowFailure):
    """The controller reported a fault while carrying out a command."""

    def __init__(self, commanded: str, mode: str, flags: int) -> None:
        self.commanded = commanded
        self.mode = mode
        self.flags = flags
        self.names = _core.fault_names(flags)
        super().__init__(f"controller fault during {commanded}: {', '.join(self.names)} "
                         f"(now in {mode})")


REJECTION_KIND_NAMES = {kind.value: kind.name for kind in _core.REJECTION_KINDS}
NOT_ACKNOWLEDGED = "not_acknowledged"  # this client's kind: no answer within ACKNOWLEDGE_TIMEOUT
# The kinds of a message dropped before it was judged: not this session's MAC, or a copy. Named
# under the owner and command id the message claims, which its sender may have forged.
AUTHENTICATION_REJECTIONS = {kind.value for kind in _core.REJECTION_KINDS
                             if kind.name in ("unauthenticated", "replayed")}


class CommandRejected(WorkflowFailure):
    """The controller dropped a command; `rejection_kind` names why (robdvt._core.REJECTION_KINDS:
    invalid_field, owned_by_another, not_owner, unknown_heartbeat, ...; or NOT_ACKNOWLEDGED: the
    controller never answered it)."""

    def __init__(self, message: str, rejection_kind: str) -> None:
        self.rejection_kind = rejection_kind
        super().__init__(message)


class PathRefused(WorkflowFailure):
    """The controller refused a path model (invalid, outside the workspace, or unreachable)."""


class ControllerTakenOver(WorkflowFailure):
    """Another commander took the controller (a HOLD or RETRACT with takeover)."""


class CommandsForged(CommandRejected):
    """The controller dropped EXAM_COMMANDs under this client's owner id that were not signed with
    the session's key, or were copies (`rejection_kind` unauthenticated or replayed): another
    process speaks in its name, or this client's key is not the controller's."""


class ControllerTimeout(WorkflowFailure):
    """What was waited for did not happen in time (the controller alive but not answering)."""


class RobotClockStalled(WorkflowFailure):
    """The robot clock stopped advancing: the controller stopped, hung or cannot be heard."""


def open_lcm(url: str | None = None) -> lcm.LCM:
    """An LCM instance on `url`, else $LCM_DEFAULT_URL, else DEFAULT_LCM_URL."""
    return lcm.LCM(url or os.environ.get("LCM_DEFAULT_URL") or DEFAULT_LCM_URL)


def new_owner_id() -> int:
    return random.SystemRandom().randrange(1, 2**62)


def command_message(
    owner_id: int,
    command_id: int,
    mode: str,
    *,
    position: Sequence[float] = (0.0, 0.0, 0.0),
    orientation: Sequence[float] = (1.0, 0.0, 0.0, 0.0),
    max_speed: float = 0.0,
    f_d: float = 0.0,
    v_s: float = 0.0,
    s_start: float = 0.0,
    s_end: float = 1.0,
    controller: str = "",
    controller_gain: float = 0.0,
    takeover: bool = False,
    detent: bool = False,
) -> exam_command_t:
    """An EXAM_COMMAND (not a heartbeat) of owner `owner_id`. Orientation is w, x, y, z;
    detent: INTERACT's fixture holds a detent at s_start."""
    message = exam_command_t()
    message.utime = int(time.time() * 1e6)
    message.owner_id = owner_id
    message.command_id = command_id
    message.heartbeat = False
    message.takeover = takeover
    message.mode = mode
    message.controller = controller
    message.controller_gain = controller_gain
    message.target_position = list(position)
    message.target_orientation = list(orientation)
    message.max_speed = max_speed
    message.f_d = f_d
    message.v_s = v_s
    message.s_start = s_start
    message.s_end = s_end
    message.detent = detent
    return message


def command_refusal(mode: str, config: str | os.PathLike | None = None,
                    **fields: object) -> str | None:
    """Why a controller with `config` (default config/controller.yaml) would refuse this command
    — its own decoding, validation and limits (robdvt._core.check_exam_command) — or None."""
    refusal = _core.check_exam_command(command_message(1, 1, mode, **fields).encode(),
                                       None if config is None else str(config))
    return None if refusal is None else refusal.reason


def heartbeat_message(owner_id: int, command_id: int) -> bytes:
    """An encoded EXAM_COMMAND heartbeat for `owner_id`'s command `command_id`."""
    message = exam_command_t()
    message.utime = int(time.time() * 1e6)
    message.owner_id = owner_id
    message.command_id = command_id
    message.heartbeat = True
    message.mode = ""
    message.controller = ""
    return message.encode()


class HeartbeatKeeperLink:
    """This side of a heartbeat keeper (robdvt/runtime/heartbeat_keeper.py): starts it, tells it
    the command to keep alive and that this process still runs, and ends it."""

    def __init__(self, owner_id: int, url: str | None) -> None:
        argv = [sys.executable, "-m", "robdvt.runtime.heartbeat_keeper", str(owner_id)]
        self.process = subprocess.Popen(argv + ([url] if url else []), stdin=subprocess.PIPE,
                                        preexec_fn=die_with_parent)  # noqa: PLW1509 (one prctl call)
        assert self.process.stdin is not None
        self._pipe = self.process.stdin.fileno()
        os.set_blocking(self._pipe, False)
        self._told: int | None = None
        self._told_at = 0.0
        self.lost: str | None = None  # why the keeper no longer hears this client

    def tell(self, command_id: int) -> None:
        """The command to keep alive (KEEPER_NO_COMMAND: none), said when it changes and at
        least every KEEPER_ALIVE_PERIOD. Never blocks."""
        now = time.monotonic()
        if self.lost is not None or (command_id == self._told
                                     and now - self._told_at < KEEPER_ALIVE_PERIOD):
            return
        try:
            os.write(self._pipe, KEEPER_RECORD.pack(command_id))
        except BlockingIOError:
            return  # the keeper is behind; the next record says the same
        except BrokenPipeError:
            code = self.process.poll()
            self.lost = "heartbeat keeper " + ("stopped reading" if code is None
                                               else describe_exit(code))
            print(f"robdvt: {self.lost}; heartbeats from the workflow only", file=sys.stderr)
            return
        self._told, self._told_at = command_id, now

    def close(self) -> None:
        """Ends the keeper: its stdin closes, it exits (killed if it has not within 2 s)."""
        if self.process.stdin is not None:
            self.process.stdin.close()
        try:
            self.process.wait(2.0)
        except subprocess.TimeoutExpired:
            self.process.kill()
            self.process.wait()


class ControllerClient:
    """Keeps the newest state and status; commands the controller as owner `owner_id`.
    `keep_alive`: also have a heartbeat keeper send the heartbeats (a controller in real time
    only: in --fast the controller waits for a silent commander, and the keeper would let it run
    ahead of this one)."""

    def __init__(self, url: str | None = None, owner_id: int | None = None,
                 keep_alive: bool = False) -> None:
        self.lcm = open_lcm(url)
        self.owner_id = owner_id if owner_id is not None else new_owner_id()
        self._keeper = HeartbeatKeeperLink(self.owner_id, url) if keep_alive else None
        # The newest messages, decoded when first read (they arrive at 1 kHz each).
        self._state_data: bytes | None = None
        self._status_data: bytes | None = None
        self._state: robot_state_t | None = None
        self._status: controller_status_t | None = None
        self.state_count = 0
        self.status_count = 0
        self.undecodable_messages = 0  # ROBOT_STATE / CONTROLLER_STATUS that did not decode
        self._next_command_id = 0
        self._last_command_id: int | None = None
        self._last_heartbeat_wall = 0.0
        self._last_heartbeat_robot = 0.0
        self._owned = False  # the controller has reported this client as its owner
        self._forgery_known = False  # CommandsForged was raised (once per client)
        self._acknowledged = False  # ... and taken one of its commands
        self._acked_utime: int | None = None  # lockstep: the robot time this client last acked
        self._watched: list = []  # processes whose end fails every wait (exit_problem())
        self._watched_checked = 0.0  # wall clock of the last look at them
        # The robot clock's liveness: the newest ROBOT_STATE time seen, and this client's
        # polling time since it last advanced (see ROBOT_CLOCK_STALL).
        self._newest_utime = -1
        self._stall = PollingClock()
        self._recording: list[tuple] | None = None  # rows of RECORDED_COLUMNS (start_recording)
        self._subscriptions = [self.lcm.subscribe(ROBOT_STATE, self._on_state),
                               self.lcm.subscribe(CONTROLLER_STATUS, self._on_status)]

    def close(self) -> None:
        """Drops this client's subscriptions, so that its LCM instance (and its sockets) is freed
        with the client: the handlers are bound methods, a reference cycle through the LCM object
        that Python's garbage collector cannot see, so without close() every client leaks its
        file descriptors (a benchmark of hundreds of runs ran out of them)."""
        if self._acked_utime is not None:
            self._publish_ack(self._acked_utime, leaving=True)
            self._acked_utime = None
        for subscription in self._subscriptions:
            self.lcm.unsubscribe(subscription)
        self._subscriptions = []
        if self._keeper is not None:
            self._keeper.close()
            self._keeper = None

    def _on_state(self, channel: str, data: bytes) -> None:
        self._state_data = data
        self.state_count += 1
        if len(data) >= ROBOT_STATE_UTIME.size + 8:
            (utime,) = ROBOT_STATE_UTIME.unpack_from(data, 8)  # after the 8-byte fingerprint
            if utime > self._newest_utime:
                self._newest_utime = utime
                self._stall.reset()

    def _on_status(self, channel: str, data: bytes) -> None:
        self._status_data = data
        self.status_count += 1
        if self._recording is not None and self.state is not None:
            status, state = self.status, self.state
            self._recording.append((
                status.utime * 1e-6, status.tick, status.mode, status.phase, *state.position,
                *state.orientation, status.s, status.f_d, status.f, status.e_f,
                int(status.probe_flipped), status.fault_flags))

    def start_recording(self) -> None:
        """From now on every CONTROLLER_STATUS (with the newest ROBOT_STATE) is kept: a trace of
        the controller as this client saw it, for a run whose controller another terminal owns.
        The controller publishes every tick in --realtime (at most 1000 per wall second in --fast)."""
        self._recording = []

    def recorded_trace(self) -> dict[str, np.ndarray]:
        """What start_recording kept, by column (RECORDED_COLUMNS; the names of a controller
        --trace, so the same metrics apply)."""
        rows = self._recording or []
        columns = list(zip(*rows, strict=True)) if rows else [()] * len(RECORDED_COLUMNS)
        return {name: np.array(values, dtype=str if name in ("mode", "phase") else float)
                for name, values in zip(RECORDED_COLUMNS, columns, strict=True)}

    @property
    def state(self) -> robot_state_t | None:
        """The newest ROBOT_STATE (None before the first; a message that does not decode is
        dropped and counted in undecodable_messages)."""
        if self._state_data is not None:
            self._state = self._decoded(robot_state_t, self._state_data, self._state)
            self._state_data = None
        return self._state

    @property
    def status(self) -> controller_status_t | None:
        """The newest CONTROLLER_STATUS (None before the first; as `state`)."""
        if self._status_data is not None:
            self._status = self._decoded(controller_status_t, self._status_data, self._status)
            self._status_data = None
        return self._status

    def _decoded(self, message_type, data: bytes, previous):
        try:
            return message_type.decode(data)
        except Exception:  # noqa: BLE001 (generated decoders raise ValueError, struct.error, ...)
            self.undecodable_messages += 1
            return previous

    @property
    def robot_time(self) -> float:
        """s of robot time of the newest ROBOT_STATE (0 before the first)."""
        return self.state.utime * 1e-6 if self.state is not None else 0.0

    def handle(self, timeout: float, what: str = "the controller") -> None:
        """Dispatches every message that arrives within `timeout` seconds, sending heartbeats
        meanwhile (a client that waits on the controller is alive). Raises as soon as what a
        wait needs cannot come (check_liveness), naming `what` was waited for."""
        deadline = time.monotonic() + timeout
        while (remaining := deadline - time.monotonic()) > 0:
            self.heartbeat_if_due()
            ready, _, _ = select.select([self.lcm.fileno()], [], [], 0.0)
            if not ready:
                self.acknowledge_if_lockstep()  # caught up: every message received is handled
                ready, _, _ = select.select([self.lcm.fileno()], [], [], min(remaining, 0.005))
            if ready:
                self.lcm.handle()
            self.check_liveness(what)

    def check_liveness(self, what: str) -> None:
        """Raises ProcessEnded if a watched process has ended, ControllerTakenOver if another
        commander took the controller this client owned, RobotClockStalled if the robot clock
        has not advanced for ROBOT_CLOCK_STALL s of this client's polling. Each is raised once
        (the ended process is no longer watched, the takeover is known, the stall is counted
        anew), so that what the workflow does about it (retract, record, report) can wait."""
        stalled_for = self._stall.tick() if self._newest_utime >= 0 else 0.0
        now = time.monotonic()
        if now - self._watched_checked >= LIVENESS_CHECK_PERIOD:
            self._watched_checked = now
            for process in self._watched:
                if (problem := process.exit_problem()) is not None:
                    self._watched.remove(process)
                    raise ProcessEnded(f"while waiting for {what}: {problem}")
        self._check_ownership(what)
        if stalled_for > ROBOT_CLOCK_STALL:
            self._stall.reset()
            raise RobotClockStalled(
                f"while waiting for {what}: the robot clock stopped at "
                f"t = {self._newest_utime * 1e-6:.3f} s (no newer ROBOT_STATE for "
                f"{ROBOT_CLOCK_STALL:g} s: the controller stopped, hung or cannot be heard)")

    def acknowledge_if_lockstep(self) -> None:
        """Lockstep: tells the controller this client (its owner) has handled every state up to
        the newest one's robot time, unless it said so already. Judged from the status this
        client last decoded (lockstep and the owner change rarely), so that a client of a
        controller in real time decodes nothing more than it reads."""
        status = self._status
        if status is None or not status.lockstep or status.owner_id != self.owner_id:
            return
        state = self.state
        if state is None or state.utime == self._acked_utime:
            return
        self._publish_ack(state.utime, leaving=False)
        self._acked_utime = state.utime

    def _publish_ack(self, utime: int, leaving: bool) -> None:
        message = lockstep_ack_t()
        message.utime = utime
        message.participant = "commander"
        message.owner_id = self.owner_id
        message.frame_index = -1
        message.leaving = leaving
        self.lcm.publish(LOCKSTEP_ACK, message.encode())

    def heartbeat_if_due(self) -> None:
        """Sends a heartbeat for the last command when one is due (none before any command, nor
        for a command the controller rejected, nor once another commander took over), and tells
        the heartbeat keeper what to keep alive."""
        status = self.status
        if self._last_command_id is not None and status is not None and (
                (status.rejected_owner_id == self.owner_id
                 and status.rejected_command_id == self._last_command_id
                 and status.command_rejection_kind not in AUTHENTICATION_REJECTIONS)
                or (self._owned and status.owner_id not in (0, self.owner_id))):
            self._last_command_id = None
        if self._keeper is not None:
            self._keeper.tell(KEEPER_NO_COMMAND if self._last_command_id is None
                              else self._last_command_id)
        if self._last_command_id is None:
            return
        now = time.monotonic()
        if (now - self._last_heartbeat_wall < HEARTBEAT_PERIOD
                and self.robot_time - self._last_heartbeat_robot < HEARTBEAT_ROBOT_PERIOD):
            return
        publish_signed(self.lcm, EXAM_COMMAND, heartbeat_message(self.owner_id, self._last_command_id))
        self._last_heartbeat_wall = now
        self._last_heartbeat_robot = self.robot_time

    def watch(self, *processes) -> None:
        """Every later wait fails at once with ProcessEnded when one of `processes` (anything
        with exit_problem(), e.g. ControllerProcess, ChildProcess) has ended."""
        self._watched.extend(processes)

    def wait_for(
        self, condition: Callable[[ControllerClient], bool], timeout: float, what: str
    ) -> None:
        """Handles messages until `condition` holds. Raises what handle() raises (a watched
        process ended, the robot clock stalled, another commander took over) as soon as it
        happens, ControllerTimeout after `timeout` s of wall clock."""
        deadline = time.monotonic() + timeout
        while True:
            self.check_liveness(what)
            if condition(self):
                return
            if time.monotonic() > deadline:
                raise ControllerTimeout(f"controller: {what} not seen within {timeout:g} s")
            self.handle(0.002, what)

    def _check_ownership(self, what: str) -> None:
        status = self.status
        if status is None:
            return
        if (status.rejected_owner_id == self.owner_id and not self._forgery_known
                and status.command_rejection_kind in AUTHENTICATION_REJECTIONS):
            self._forgery_known = True
            kind = REJECTION_KIND_NAMES[status.command_rejection_kind]
            raise CommandsForged(
                f"the controller dropped an EXAM_COMMAND under this client's owner id "
                f"{self.owner_id} (command {status.rejected_command_id}) as {kind}: "
                f"{status.command_rejection}; another process is sending commands in its name, "
                f"or this client's session key is not the controller's (while waiting for {what})",
                kind)
        if status.owner_id == self.owner_id:
            self._owned = True
            # The loop's last command lags the owner the bridge names: only once it has shown
            # one of this client's is a higher one somebody else's.
            if 0 < status.last_command_id <= self._next_command_id:
                self._acknowledged = True
            elif self._acknowledged and status.last_command_id > self._next_command_id:
                self._acknowledged = False
                raise ControllerTakenOver(
                    f"the controller took command {status.last_command_id} under this client's "
                    f"owner id {self.owner_id}, which it never sent (its newest is "
                    f"{self._next_command_id}), while waiting for {what}")
        elif self._owned and status.owner_id != 0:
            self._owned = False
            raise ControllerTakenOver(f"commander {status.owner_id} took over the controller "
                                      f"while waiting for {what} (now in {status.mode})")

    def wait_for_controller(self, timeout: float = 10.0) -> None:
        self.wait_for(lambda c: c.state is not None and c.status is not None, timeout,
                      "ROBOT_STATE and CONTROLLER_STATUS")

    def send(self, mode: str, **fields: object) -> int:
        """Publishes an EXAM_COMMAND (fields of command_message); returns its command id."""
        self._next_command_id += 1
        message = command_message(self.owner_id, self._next_command_id, mode, **fields)
        publish_signed(self.lcm, EXAM_COMMAND, message.encode())
        self._last_command_id = message.command_id
        self._last_heartbeat_wall = time.monotonic()
        self._last_heartbeat_robot = self.robot_time
        if self._keeper is not None:
            self._keeper.tell(message.command_id)
        return message.command_id

    def publish_path(self, encoded_model: bytes, model_id: int, timeout: float = 10.0) -> None:
        """Publishes an encoded path_model_t until the controller reports it in use (UDP may
        drop a datagram when a receiver's buffer is full, as in --fast at 30× real time).
        Raises PathRefused with the controller's reason if it rejects the model, and what
        handle() raises."""
        what = f"path model {model_id} in use"
        deadline = time.monotonic() + timeout
        while not (self.status is not None and self.status.path_model_id == model_id):
            if self.status is not None and self.status.rejected_path_id == model_id:
                raise PathRefused(f"controller refused path model {model_id}: "
                                  f"{self.status.path_rejection}")
            if time.monotonic() > deadline:
                raise ControllerTimeout(f"controller: {what} not seen within {timeout:g} s")
            self.check_liveness(what)
            publish_signed(self.lcm, PATH_MODEL, encoded_model)
            self.handle(0.2, what)

    def _check(self, mode: str, command_id: int) -> controller_status_t | None:
        """The status if it is about this command; raises on its rejection or a takeover."""
        status = self.status
        if status is None:
            return None
        if (status.rejected_owner_id == self.owner_id and status.rejected_command_id == command_id
                and status.command_rejection_kind not in AUTHENTICATION_REJECTIONS):
            raise CommandRejected(f"controller rejected {mode} (command {command_id}): "
                                  f"{status.command_rejection}",
                                  REJECTION_KIND_NAMES.get(status.command_rejection_kind, "unknown"))
        if status.last_command_id != command_id:
            # The controller holds a fault reaction until a HOLD acknowledges it (FAULT; RETRACT
            # with its flags, where a RETRACT is still taken): any other command is ignored.
            unacknowledged = status.mode == "FAULT" or (status.mode == "RETRACT"
                                                        and status.fault_flags != 0)
            if (unacknowledged and mode != "HOLD" and not (mode == "RETRACT" == status.mode)
                    and status.owner_id == self.owner_id):
                raise ControllerFault(mode, status.mode, status.fault_flags)
            return None
        return status

    def command_and_wait(self, mode: str, timeout: float, **fields: object) -> None:
        """Sends a command and waits until the controller reports it accepted and finished in
        that mode (MOVE and RETRACT: arrived; LAND: settled; SWEEP: at s_end). Raises
        ControllerFault if the controller left the mode for a fault (e.g. the force ceiling
        retracted the probe) or flagged the command, CommandRejected / ControllerTakenOver as
        they happen."""
        command_id = self.send(mode, **fields)
        polled = PollingClock()

        def finished(client: ControllerClient) -> bool:
            status = client._check(mode, command_id)
            if status is None:
                if status_is_before(client.status, command_id) and polled.tick() > ACKNOWLEDGE_TIMEOUT:
                    raise CommandRejected(
                        f"controller did not acknowledge {mode} (command {command_id}) within "
                        f"{ACKNOWLEDGE_TIMEOUT:g} s", NOT_ACKNOWLEDGED)
                return False
            # A RETRACT keeps retracting through a force or joint-limit finding: it fails only
            # when it cannot go on (the controller then holds in FAULT).
            if status.fault_flags and not (mode == "RETRACT" and status.mode == "RETRACT"):
                raise ControllerFault(mode, status.mode, status.fault_flags)
            return status.mode == mode and status.motion_done

        self.wait_for(finished, timeout, f"{mode} (command {command_id}) accepted and done")
