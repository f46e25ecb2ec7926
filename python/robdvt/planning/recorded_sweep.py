"""Planning's sweeps: a path swept under force control while every US_FRAME pose and every
VESSEL_OBS of `seg serve` is recorded.

    SweepRecorder                       keeps every US_FRAME pose and VESSEL_OBS on the client's LCM
    recorded_sweep(client, recorder, model, settings)
                                        publish a path, LAND at s = 0, SWEEP to s = 1, RETRACT;
                                        the frames and observations of the SWEEP
    lift_off(client)                    RETRACT if a contact mode holds the probe on a path
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import numpy as np
from robdvt_lcm import us_frame_t, vessel_obs_t

from robdvt import _core
from robdvt.runtime import phases
from robdvt.runtime.lcm_client import ControllerClient, ControllerTimeout
from robdvt.runtime.phases import SweepSettings
from robdvt.runtime.recovery import repeat_after_lapse, retract

OBSERVATION_LAG = 0.5         # s of wall clock from a sweep's end that its last VESSEL_OBS may take
SEG_READY_TIMEOUT = 120.0     # s for seg serve to load its model and answer a frame


@dataclass
class SweepRecord:
    """What one sweep saw: the US frames acquired during the SWEEP and their observations."""

    frame_index: np.ndarray     # (F,) us_frame_t.index
    utime: np.ndarray           # (F,) µs of robot time
    position: np.ndarray        # (F, 3) T_B_P at acquisition
    orientation: np.ndarray     # (F, 4) w, x, y, z
    force: np.ndarray           # (F,) N
    in_contact: np.ndarray      # (F,) bool
    observations: list[vessel_obs_t] = field(default_factory=list)  # VESSEL_OBS of these frames
    probe_flipped: bool = False
    duration_s: float = 0.0     # s of robot time of the SWEEP
    robot_s: float = 0.0        # s of robot time from the path's publication to the RETRACT's end
    phase_s: dict[str, float] = field(default_factory=dict)  # of it, s per phase (path, tare, land,
                                                             # sweep, retract, answers)
    attempts: int = 1           # sweeps made (> 1: after a commander lapse)


class SweepRecorder:
    """Keeps every US_FRAME pose and every VESSEL_OBS that arrives on the client's LCM."""

    def __init__(self, client: ControllerClient) -> None:
        self.frames: list[tuple[int, int, list, list, float, bool]] = []
        self.frame_utime: dict[int, int] = {}  # us_frame_t.index → utime
        self.observations: list[vessel_obs_t] = []
        self.geometry: _core.UltrasoundGeometry | None = None  # of the first US frame
        client.lcm.subscribe(_core.channels.US_FRAME, self._on_frame)
        client.lcm.subscribe(_core.channels.VESSEL_OBS, self._on_observation)

    def _on_frame(self, channel: str, data: bytes) -> None:
        frame = us_frame_t.decode(data)
        if self.geometry is None:
            self.geometry = _core.UltrasoundGeometry(width=frame.width, height=frame.height,
                                                     footprint=frame.footprint, depth=frame.depth)
        self.frames.append((frame.index, frame.utime, list(frame.position),
                            list(frame.orientation), frame.force, frame.in_contact))
        self.frame_utime[frame.index] = frame.utime

    def _on_observation(self, channel: str, data: bytes) -> None:
        self.observations.append(vessel_obs_t.decode(data))

    def answered_after(self, utime: int) -> bool:
        """seg serve has answered a frame acquired after `utime` (it answers frames in order:
        every earlier frame it will answer is in)."""
        return any(self.frame_utime.get(o.frame_index, -1) > utime
                   for o in self.observations[-3:])

    def window(self, start_utime: int, end_utime: int) -> SweepRecord:
        frames = [f for f in self.frames if start_utime <= f[1] <= end_utime]
        indices = {f[0] for f in frames}
        observations = sorted((o for o in self.observations if o.frame_index in indices),
                              key=lambda o: o.frame_index)
        return SweepRecord(
            np.array([f[0] for f in frames], dtype=np.int64),
            np.array([f[1] for f in frames], dtype=np.int64),
            np.array([f[2] for f in frames], dtype=float).reshape(-1, 3),
            np.array([f[3] for f in frames], dtype=float).reshape(-1, 4),
            np.array([f[4] for f in frames], dtype=float),
            np.array([f[5] for f in frames], dtype=bool),
            observations)


def recorded_sweep(client: ControllerClient, recorder: SweepRecorder, model: _core.PathModel,
                   settings: SweepSettings) -> SweepRecord:
    """LAND at s = 0 of `model` and SWEEP to s = 1, then RETRACT; the frames acquired during
    the SWEEP. Swept anew from s = 0 (at most COMMAND_SENDS times in all) when it failed because
    of this process (a commander lapse, runtime/recovery.py). The probe leaves the skin before
    the workflow waits for the sweep's last VESSEL_OBS (at most OBSERVATION_LAG from the sweep's
    end) and computes on the frames (fits, plots: seconds without a command), not pressed on it
    meanwhile."""
    phase_s: dict[str, float] = {}
    clock = [client.robot_time]

    def timed(name: str) -> None:
        phase_s[name] = phase_s.get(name, 0.0) + client.robot_time - clock[0]
        clock[0] = client.robot_time

    def sweep(attempt: int) -> tuple[int, int, int]:
        lift_off(client)
        phases.path(client, model)
        timed("path")
        phases.tare(client)  # phases.press, timed: TARE where the probe is, then LAND
        timed("tare")
        phases.land(client, 0.0, settings.force, settings.controller, settings.gain)
        timed("land")
        start_utime = client.state.utime
        phases.sweep(client, 1.0, settings.speed, settings.force)
        timed("sweep")
        return start_utime, client.state.utime, attempt

    began = client.robot_time
    start_utime, end_utime, attempt = repeat_after_lapse(
        client, sweep, lambda _, error: print(f"plan: {error}; sweeping path {model.id} again",
                                              file=sys.stderr))
    swept_at = time.monotonic()
    if (failure := retract(client)) is not None:
        raise failure
    timed("retract")
    lag_left = OBSERVATION_LAG - (time.monotonic() - swept_at)
    if lag_left > 0.0 and not recorder.answered_after(end_utime):
        try:
            client.wait_for(lambda c: recorder.answered_after(end_utime), lag_left,
                            "a VESSEL_OBS of a frame after the sweep")
        except ControllerTimeout:
            pass  # seg serve dropped the last frames: the sweep is what it answered
    timed("answers")
    record = recorder.window(start_utime, end_utime)
    record.phase_s = phase_s
    record.probe_flipped = bool(client.status.probe_flipped)
    record.duration_s = (end_utime - start_utime) * 1e-6
    record.robot_s = client.robot_time - began
    record.attempts = attempt
    return record


def lift_off(client: ControllerClient) -> None:
    """RETRACTs the probe if a contact mode holds it on a path (the controller takes a new path
    only outside LAND and SWEEP)."""
    in_contact_mode = client.status is not None and client.status.mode in ("LAND", "SWEEP")
    if in_contact_mode and (failure := retract(client)) is not None:
        raise failure


def renumbered(model: _core.PathModel, model_id: int) -> _core.PathModel:
    """The same path under another id (a re-published path needs a new one)."""
    data = model.data()
    data.id = model_id
    return _core.PathModel(data)


def wait_for_segmentation(client: ControllerClient, recorder: SweepRecorder) -> None:
    client.wait_for(lambda c: bool(recorder.observations), SEG_READY_TIMEOUT,
                    "a VESSEL_OBS from seg serve")
