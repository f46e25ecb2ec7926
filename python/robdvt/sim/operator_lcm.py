"""The simulated clinician over LCM (`robdvt sim operator`), and as a node that a workflow runs on
its own LCM instance (the benchmark: the ControllerClient's, so one loop dispatches both).

OperatorNode answers ROBOT_STATE: every `period` s of robot time it gives the Clinician the
newest state and status and publishes its hand on SIM_OPERATOR_WRENCH (wrench_t, stamped with
that state's robot time, applying for `hold` s) and the pedal on PEDAL (pedal_t, on change, at
10 Hz of wall clock and every 0.1 s of robot time), both signed with the session's key
(runtime/session_key.py). A --fast controller waits at the end of each
hold for the next answer (lockstep); in real time `hold` must cover the answer's jitter.

    robdvt sim operator --scenario scenarios/paper-phri.yaml [--phantom P | --path MODEL.json]
                        [--seed K] [--lcm-url URL] [--log FILE.json]

waits for the controller to be in INTERACT (commanded by the exam workflow), runs the scenario
and exits 0; it exits 3 naming the fault if the controller leaves INTERACT (a fault) before the
scenario ends, and lets go of the handle and the pedal whatever happens.
"""

from __future__ import annotations

import argparse
import json
import select
import struct
import sys
import time
from collections.abc import Callable
from pathlib import Path

import lcm
import numpy as np
from robdvt_lcm import controller_status_t, pedal_t, robot_state_t, wrench_t

from robdvt import _core
from robdvt.runtime.lcm_client import open_lcm
from robdvt.runtime.session_key import publish_signed
from robdvt.sim.operator import Clinician, Hand, Observation, load_scenario

ROBOT_STATE = _core.channels.ROBOT_STATE
CONTROLLER_STATUS = _core.channels.CONTROLLER_STATUS
PEDAL = _core.channels.PEDAL
SIM_OPERATOR_WRENCH = _core.channels.SIM_OPERATOR_WRENCH
PEDAL_WALL_PERIOD = 0.1    # s of wall clock between PEDAL messages
PEDAL_ROBOT_PERIOD = 0.1   # s of robot time (--fast runs faster than the wall)
# s: a real-time controller keeps a wrench this long between answers. It must cover the answer's
# latency: the wrench is stamped with the robot time of the state it answers, and one that
# arrives after stamp + hold has expired. On a loaded machine (load 24 on 2 cores) the clinician
# answered 154 ms late at the median, 571 ms at p99: held 50 ms, 83 % of its wrenches arrived
# expired and the controller felt a steady 4 N press as 0.1 N. A newer wrench replaces it, and
# letting go is a hold-0 wrench, so a long hold only keeps the hand's last force through a lag.
REALTIME_HOLD = 0.5
LOCKSTEP_PERIOD = 0.005    # s of robot time between answers
# A --fast controller pauses at the end of a hold; the state it last published is one tick older,
# and must already be due for an answer: the hold outlasts the period by two ticks.
LOCKSTEP_HOLD = LOCKSTEP_PERIOD + 0.002


class ControllerLeftInteract(RuntimeError):
    """The controller left INTERACT before the scenario ended (a fault, or another command)."""

    def __init__(self, status: controller_status_t) -> None:
        self.mode = status.mode
        self.names = _core.fault_names(status.fault_flags)
        super().__init__(f"controller left INTERACT for {status.mode}"
                         + (f": {', '.join(self.names)}" if self.names else ""))


class OperatorNode:
    """The Clinician on an LCM instance. Dispatch its messages with lc.handle() (or a
    ControllerClient's handle(), when it shares the client's instance)."""

    def __init__(self, lc: lcm.LCM, clinician: Clinician, period: float = LOCKSTEP_PERIOD,
                 hold: float = LOCKSTEP_HOLD,
                 lumen_closed: Callable[[], bool | None] | None = None) -> None:
        """lumen_closed: asked at every answer whether the image now shows the lumen closed
        (Observation.lumen_closed: a press with until_closed waits while it is None and stops
        once True); default never."""
        if not 0.0 < hold <= 1.0:
            raise ValueError(f"hold: expected (0, 1] s, got {hold:g}")
        self.lc = lc
        self.clinician = clinician
        self.period = period
        self.hold = hold
        self.lumen_closed = lumen_closed
        self.status: controller_status_t | None = None
        self.last_answer = -np.inf      # robot time of the last answer, s
        self.last_pedal_wall = -np.inf
        self.last_pedal_robot = -np.inf
        self.pedal_sent: bool | None = None
        # (robot time, phase, pedal, scenario step) per answer
        self.log: list[tuple[float, str, bool, int]] = []
        self.failure: ControllerLeftInteract | None = None
        self.active = False  # from the first status in INTERACT with the probe held (motion_done)
        self._subscriptions = [lc.subscribe(CONTROLLER_STATUS, self._on_status),
                               lc.subscribe(ROBOT_STATE, self._on_state)]

    @property
    def finished(self) -> bool:
        return self.clinician.done or self.failure is not None

    def _on_status(self, channel: str, data: bytes) -> None:
        self.status = controller_status_t.decode(data)
        if (not self.active and not self.finished and self.status.mode == "INTERACT"
                and self.status.motion_done):
            self.active = True

    def _on_state(self, channel: str, data: bytes) -> None:
        if not self.active or self.finished or self.status is None:
            return
        # The state's utime (after the 8-byte fingerprint) before decoding the rest: a state not
        # due for an answer costs no decode (at 1 kHz a loaded process fell behind decoding).
        if len(data) >= 16 and struct.unpack_from(">q", data, 8)[0] * 1e-6 - self.last_answer \
                < self.period:
            return
        state = robot_state_t.decode(data)
        t = state.utime * 1e-6
        if t - self.last_answer < self.period:
            return
        if self.status.mode != "INTERACT":
            self.failure = ControllerLeftInteract(self.status)
            self.release()
            return
        closed = False if self.lumen_closed is None else self.lumen_closed()
        observation = Observation(t, self.status.s, self.status.f_d, np.asarray(state.orientation),
                                  closed)
        hand = self.clinician.step(observation)
        self._publish(state.utime, hand, self.hold)
        self.last_answer = t
        self.log.append((t, hand.phase, hand.pedal, self.clinician.step_index))
        if self.clinician.done:
            self.release()

    def _publish(self, utime: int, hand: Hand, hold: float) -> None:
        message = wrench_t()
        message.utime = utime
        message.force = [float(v) for v in hand.force]
        message.torque = [float(v) for v in hand.torque]
        message.hold = hold
        publish_signed(self.lc, SIM_OPERATOR_WRENCH, message.encode())
        now = time.monotonic()
        robot = utime * 1e-6
        if (hand.pedal != self.pedal_sent or now - self.last_pedal_wall >= PEDAL_WALL_PERIOD
                or robot - self.last_pedal_robot >= PEDAL_ROBOT_PERIOD):
            pedal = pedal_t()
            pedal.utime = int(time.time() * 1e6)
            pedal.pressed = hand.pedal
            publish_signed(self.lc, PEDAL, pedal.encode())
            self.pedal_sent, self.last_pedal_wall, self.last_pedal_robot = hand.pedal, now, robot

    def release(self) -> None:
        """Lets go of the handle (hold 0) and releases the pedal."""
        utime = round(self.last_answer * 1e6) if np.isfinite(self.last_answer) else 0
        self._publish(utime, self.clinician.let_go(), 0.0)
        self.active = False

    def close(self) -> None:
        for subscription in self._subscriptions:
            self.lc.unsubscribe(subscription)


def phase_log_json(node: OperatorNode) -> dict:
    """The clinician's log as columns (robot time, phase, pedal, scenario step)."""
    return {"scenario": node.clinician.scenario.name,
            "t": [entry[0] for entry in node.log],
            "phase": [entry[1] for entry in node.log],
            "pedal": [entry[2] for entry in node.log],
            "step": [entry[3] for entry in node.log]}


def run_operator(scenario_path: Path, path: _core.PathModel, seed: int, lcm_url: str | None,
                 timeout: float, log: Path | None) -> int:
    """`robdvt sim operator`: returns the exit code (0 done, 3 the controller left INTERACT)."""
    scenario = load_scenario(scenario_path)
    lc = open_lcm(lcm_url)
    node = OperatorNode(lc, Clinician(scenario, path, seed), period=LOCKSTEP_PERIOD,
                        hold=REALTIME_HOLD)
    deadline = time.monotonic() + timeout
    print(f"sim operator: {scenario.name}: waiting for INTERACT", file=sys.stderr)
    try:
        while not node.finished:
            if time.monotonic() > deadline:
                raise TimeoutError(f"sim operator: scenario not finished within {timeout:g} s")
            was_active = node.active
            if select.select([lc.fileno()], [], [], 0.05)[0]:
                lc.handle()
            if node.active and not was_active:
                print(f"sim operator: INTERACT at s = {node.status.s:.3f}: {len(scenario.steps)} "
                      "steps", file=sys.stderr)
    finally:
        if node.active:
            node.release()
        if log is not None:
            log.parent.mkdir(parents=True, exist_ok=True)
            log.write_text(json.dumps(phase_log_json(node)) + "\n")
        node.close()
    if node.failure is not None:
        print(f"sim operator: {node.failure}", file=sys.stderr)
        return 3
    print(f"sim operator: {scenario.name} done", file=sys.stderr)
    return 0


def run_command(args: argparse.Namespace) -> int:
    """The command line's entry (robdvt.sim.commands registers the arguments)."""
    from robdvt.path.io import load_model
    from robdvt.runtime.netns import enter_network
    from robdvt.sim.oracle import oracle_path_model

    load_scenario(args.scenario)  # a bad scenario fails here, before any namespace
    enter_network(owns_run=False, lcm_url=args.lcm_url)  # the controller's run
    path = load_model(args.path) if args.path else oracle_path_model(args.phantom)
    return run_operator(args.scenario, path, args.seed, args.lcm_url, args.timeout, args.log)
