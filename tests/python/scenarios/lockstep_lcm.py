"""Scenario (run in a private network namespace): robdvt_controller --lockstep with the real
`seg serve` and a commander that acknowledges (ControllerClient), over LCM.

1. While both answer: every US frame is acquired on schedule (index gaps none, 1/30 s apart) and
   answered before robot time passes its acquisition + segmenter_lag: in the arrival order of one
   LCM socket (which keeps the publishers' causal order on loopback), no ROBOT_STATE later than
   that deadline comes before the frame's VESSEL_OBS.
2. The commander stops handling for 0.6 s of wall clock: robot time stays within commander_lag
   of its last ack.
3. seg serve is killed: the loop waits participant_timeout for it, drops it and runs on.
4. The commander falls silent for good: dropped after participant_timeout, robot time runs on.
Prints one JSON object.
"""

from __future__ import annotations

import itertools
import json
import signal
import sys
import tempfile
import time
from pathlib import Path

import yaml
from robdvt._core import channels
from robdvt_lcm import robot_state_t, us_frame_t, vessel_obs_t

from robdvt.runtime.controller_process import REPO_ROOT, ControllerProcess
from robdvt.runtime.lcm_client import ControllerClient
from robdvt.runtime.processes import ChildProcess

PARTICIPANT_TIMEOUT = 1.0  # s of wall clock (config lockstep.participant_timeout)


class Arrivals:
    """Every ROBOT_STATE / US_FRAME / VESSEL_OBS utime in the order this socket got them."""

    def __init__(self, client: ControllerClient) -> None:
        self.events: list[tuple[str, int, int]] = []  # (kind, utime, frame index)
        self.awaited: list[bool] = []
        client.lcm.subscribe(channels.ROBOT_STATE, self._on_state)
        client.lcm.subscribe(channels.US_FRAME, self._on_frame)
        client.lcm.subscribe(channels.VESSEL_OBS, self._on_obs)

    def _on_state(self, channel: str, data: bytes) -> None:
        self.events.append(("state", robot_state_t.decode(data).utime, -1))

    def _on_frame(self, channel: str, data: bytes) -> None:
        frame = us_frame_t.decode(data)
        self.awaited.append(bool(frame.answer_awaited))
        self.events.append(("frame", frame.utime, frame.index))

    def _on_obs(self, channel: str, data: bytes) -> None:
        obs = vessel_obs_t.decode(data)
        self.events.append(("obs", obs.utime, obs.frame_index))

    def newest_state(self) -> int:
        return max((u for kind, u, _ in self.events if kind == "state"), default=0)


def answered_in_time(events: list[tuple[str, int, int]], lag_us: int) -> dict:
    """For each frame: was its VESSEL_OBS seen before any state past its deadline?"""
    frames = {i: u for kind, u, i in events if kind == "frame"}
    answered_at: dict[int, int] = {}  # frame index → position of its obs in the arrival order
    for position, (kind, _, index) in enumerate(events):
        if kind == "obs":
            answered_at.setdefault(index, position)
    late = []
    for index, utime in frames.items():
        deadline = utime + lag_us
        first_past = next((p for p, (kind, u, _) in enumerate(events) if kind == "state"
                           and u > deadline), None)
        if first_past is None:
            continue  # robot time never passed it in this window
        if answered_at.get(index, len(events)) > first_past:
            late.append(index)
    return {"frames": len(frames), "late": late}


def main() -> None:
    scratch = Path(tempfile.mkdtemp(prefix="lockstep-"))
    config = yaml.safe_load((REPO_ROOT / "config" / "controller.yaml").read_text())
    config["lockstep"]["participant_timeout"] = PARTICIPANT_TIMEOUT
    config_path = scratch / "controller.yaml"
    config_path.write_text(yaml.safe_dump(config))
    lag_us = round(config["lockstep"]["segmenter_lag"] * 1e6)
    commander_lag = config["lockstep"]["commander_lag"]
    result: dict = {}
    segmenter = ChildProcess([sys.executable, "-m", "robdvt.cli", "seg", "serve", "--quiet"],
                             "robdvt seg serve")
    with ControllerProcess(pacing="lockstep", config=config_path, extra=("--rgbd-rate", "0")) \
            as controller, segmenter:
        client = ControllerClient()
        arrivals = Arrivals(client)
        client.wait_for_controller(timeout=30.0)
        client.wait_for(lambda c: any(k == "obs" for k, _, _ in arrivals.events), 60.0,
                        "seg serve's first VESSEL_OBS")
        client.command_and_wait("HOLD", 10.0)
        arrivals.events.clear()
        start = client.robot_time
        client.wait_for(lambda c: c.robot_time > start + 3.0, 60.0, "3 s of robot time")
        frames = [(u, i) for kind, u, i in arrivals.events if kind == "frame"]
        result["window"] = answered_in_time(arrivals.events, lag_us)
        result["frame_spacing_ms"] = sorted({round((b[0] - a[0]) / 1e3) for a, b in
                                             itertools.pairwise(frames)})
        result["frame_index_gaps"] = sum(b[1] - a[1] - 1 for a, b in itertools.pairwise(frames))
        result["answer_awaited"] = all(arrivals.awaited)
        result["status_lockstep"] = bool(client.status.lockstep)

        # 2. The commander pauses: robot time waits within commander_lag of its last ack.
        client.handle(0.05)
        acked = client.robot_time
        time.sleep(0.6)
        client.lcm.handle_timeout(0)
        deadline = time.monotonic() + 0.2
        while time.monotonic() < deadline:  # drain what was published meanwhile (no acks)
            client.lcm.handle_timeout(10)
        result["ahead_of_ack_s"] = (arrivals.newest_state() * 1e-6) - acked
        result["commander_lag_s"] = commander_lag

        # 3. seg serve dies: dropped after the participant timeout, robot time runs on.
        segmenter.process.send_signal(signal.SIGKILL)
        segmenter.wait()
        killed_at = client.robot_time
        wall = time.monotonic()
        client.wait_for(lambda c: c.robot_time > killed_at + 1.0, 30.0,
                        "robot time to run on without the segmenter")
        result["run_on_after_segmenter_kill_s"] = time.monotonic() - wall

        # 4. The commander falls silent: dropped, robot time runs on without it.
        silent_at = arrivals.newest_state()
        wall = time.monotonic()
        time.sleep(4.0 * PARTICIPANT_TIMEOUT)  # the lockstep drop, then --fast's own 2 s grace
        deadline = time.monotonic() + 0.3
        while time.monotonic() < deadline:
            client.lcm.handle_timeout(10)
        result["silent_commander_robot_time_s"] = (arrivals.newest_state() - silent_at) * 1e-6
        result["silent_wall_s"] = time.monotonic() - wall
        client.close()
        summary = controller.stop()
    result["lockstep"] = summary["lockstep"]
    print(json.dumps(result))


if __name__ == "__main__":
    main()
