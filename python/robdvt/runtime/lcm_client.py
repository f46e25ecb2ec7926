"""Talking to the controller over LCM: latest ROBOT_STATE / CONTROLLER_STATUS, EXAM_COMMANDs."""

from __future__ import annotations

import select
import time
from collections.abc import Callable, Sequence

import lcm
from robdvt_lcm import controller_status_t, exam_command_t, robot_state_t

ROBOT_STATE = "ROBOT_STATE"
CONTROLLER_STATUS = "CONTROLLER_STATUS"
EXAM_COMMAND = "EXAM_COMMAND"
PATH_MODEL = "PATH_MODEL"
HEARTBEAT_PERIOD = 0.05  # s: the last command is re-sent this often while waiting (watchdog)


class ControllerClient:
    """Keeps the newest state and status; sends commands with increasing ids and, while waiting,
    re-sends the last one as the exam workflow's heartbeat."""

    def __init__(self, url: str | None = None) -> None:
        self.lcm = lcm.LCM(url) if url else lcm.LCM()
        self.state: robot_state_t | None = None
        self.status: controller_status_t | None = None
        self.state_count = 0
        self.status_count = 0
        self._next_command_id = int(time.time() * 1e3)
        self._last_command: bytes | None = None
        self._last_heartbeat = 0.0
        self.lcm.subscribe(ROBOT_STATE, self._on_state)
        self.lcm.subscribe(CONTROLLER_STATUS, self._on_status)

    def _on_state(self, channel: str, data: bytes) -> None:
        self.state = robot_state_t.decode(data)
        self.state_count += 1

    def _on_status(self, channel: str, data: bytes) -> None:
        self.status = controller_status_t.decode(data)
        self.status_count += 1

    def handle(self, timeout: float) -> None:
        """Dispatches every message that arrives within `timeout` seconds."""
        deadline = time.monotonic() + timeout
        while (remaining := deadline - time.monotonic()) > 0:
            ready, _, _ = select.select([self.lcm.fileno()], [], [], remaining)
            if ready:
                self.lcm.handle()

    def wait_for(
        self, condition: Callable[[ControllerClient], bool], timeout: float, what: str
    ) -> None:
        deadline = time.monotonic() + timeout
        while not condition(self):
            now = time.monotonic()
            if now > deadline:
                raise TimeoutError(f"controller: {what} not seen within {timeout:g} s")
            if self._last_command is not None and now - self._last_heartbeat > HEARTBEAT_PERIOD:
                self.lcm.publish(EXAM_COMMAND, self._last_command)
                self._last_heartbeat = now
            self.handle(0.01)

    def wait_for_controller(self, timeout: float = 10.0) -> None:
        self.wait_for(lambda c: c.state is not None and c.status is not None, timeout,
                      "ROBOT_STATE and CONTROLLER_STATUS")

    def send(
        self,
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
    ) -> int:
        """Publishes an EXAM_COMMAND; returns its command id. Orientation is w, x, y, z."""
        message = exam_command_t()
        message.utime = int(time.time() * 1e6)
        self._next_command_id += 1
        message.command_id = self._next_command_id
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
        self._last_command = message.encode()
        self._last_heartbeat = time.monotonic()
        self.lcm.publish(EXAM_COMMAND, self._last_command)
        return message.command_id

    def publish_path(self, encoded_model: bytes, model_id: int, timeout: float = 10.0) -> None:
        """Publishes an encoded path_model_t until the controller reports it in use (UDP may
        drop a datagram when a receiver's buffer is full, as in --fast at 30× real time)."""
        deadline = time.monotonic() + timeout
        while not (self.status is not None and self.status.path_model_id == model_id):
            if time.monotonic() > deadline:
                raise TimeoutError(f"controller: path model {model_id} not in use within {timeout:g} s")
            self.lcm.publish(PATH_MODEL, encoded_model)
            self.handle(0.2)

    def command_and_wait(self, mode: str, timeout: float, **fields: object) -> None:
        """Sends a command and waits until the controller reports it accepted and finished in
        that mode. Raises ControllerFault if the controller left the mode for a fault (e.g. the
        force ceiling retracted the probe) or flagged the command."""
        command_id = self.send(mode, **fields)

        def finished(client: ControllerClient) -> bool:
            status = client.status
            if status is None or status.last_command_id != command_id:
                return False
            if status.fault_flags:
                raise ControllerFault(mode, status.mode, status.fault_flags)
            return status.mode == mode and status.motion_done

        self.wait_for(finished, timeout, f"{mode} (command {command_id}) accepted and done")


# Bits of controller_status_t.fault_flags (cpp/include/robdvt/loop/faults.h).
FAULT_NAMES = {
    1 << 0: "non-finite command",
    1 << 1: "non-finite state",
    1 << 2: "force limit",
    1 << 3: "left the workspace",
    1 << 4: "commander silent",
    1 << 5: "no path model",
}


class ControllerFault(RuntimeError):
    """The controller reported a fault while carrying out a command."""

    def __init__(self, commanded: str, mode: str, flags: int) -> None:
        self.flags = flags
        names = [name for bit, name in FAULT_NAMES.items() if flags & bit]
        super().__init__(f"controller fault during {commanded}: {', '.join(names)} "
                         f"(now in {mode})")
