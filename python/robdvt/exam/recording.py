"""The exam's record: every LCM channel goes to DIR/exam.lcmlog through LCM's own logger, and the
log is read back here into what the report needs, so that `robdvt report` rebuilds the exam from
the log alone.

    ExamLogger(path)           lcm-logger as a child process (flushes every 100 ms)
    read_exam_log(path)        ExamLog: events (EXAM_EVENT), observations (VESSEL_OBS), the
                               controller's status at ≤ STATUS_RATE Hz, the path models
                               (PATH_MODEL), the robot's final configuration
    us_frames(path, indices)   the US frames (US_FRAME) with those indices, in a second pass

A log cut short (the exam was killed) is read up to its last whole event, with a warning; a file
that is not an LCM log is a ValueError naming it.
"""

from __future__ import annotations

import json
import shutil
import warnings
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import lcm
import numpy as np
from robdvt_lcm import (
    controller_status_t,
    exam_event_t,
    robot_state_t,
    us_frame_t,
    vessel_obs_t,
)

from robdvt import _core
from robdvt.exam.verdict import Observation, VeinSighting
from robdvt.path.io import decode_lcm
from robdvt.runtime.processes import ChildProcess, set_fifo
from robdvt.runtime.sensors import UsFrame

CHANNELS = _core.channels
STATUS_RATE = 100.0  # Hz of robot time: the controller status kept for the force traces
LOGGER_PRIORITY = 20  # SCHED_FIFO of lcm-logger (the controller: tick 80, LCM thread 70)
COL_SPACING_MM = _core.UltrasoundGeometry().col_spacing * 1e3  # the probe's footprint per column


class ExamLogger(ChildProcess):
    """lcm-logger recording every channel of this LCM network to `path` (replacing it, or
    appending to it for a resumed exam)."""

    def __init__(self, path: Path, lcm_url: str | None = None, append: bool = False) -> None:
        binary = shutil.which("lcm-logger")
        if binary is None:
            raise RuntimeError("lcm-logger not found (Debian package liblcm-bin)")
        argv = [binary, "--quiet", "--append" if append else "--force", "--flush-interval=100"]
        if lcm_url:
            argv.append(f"--lcm-url={lcm_url}")
        super().__init__([*argv, str(path)], "lcm-logger")
        self.fifo = False

    def start(self) -> ExamLogger:
        """Starts the logger at SCHED_FIFO LOGGER_PRIORITY when permitted (under the controller's
        threads, above everything ordinary), so that a busy machine does not make it drop
        messages from its socket."""
        super().start()
        self.fifo = set_fifo(self.process.pid, LOGGER_PRIORITY)
        return self


@dataclass
class ExamEvent:
    t: float        # s, robot time (of its run's controller)
    event: str
    site: int
    s: float
    f_d: float
    detail: dict
    run: int = 0    # which run of the exam (a resumed exam appends a run to the log)


@dataclass(frozen=True)
class SiteObservation(Observation):
    """An Observation with what the report and the bench also use."""

    frame_index: int = -1
    position: tuple = (0.0, 0.0, 0.0)      # T_B_P at the frame, m
    centroid_b: tuple = (0.0, 0.0, 0.0)    # lumen centroid in B, m (found frames)
    confidence: float = 0.0
    run: int = 0                           # as ExamEvent.run
    orientation: tuple = (1.0, 0.0, 0.0, 0.0)  # T_B_P at the frame, quaternion w, x, y, z


@dataclass
class ExamLog:
    path: Path
    events: list[ExamEvent] = field(default_factory=list)
    observations: list[SiteObservation] = field(default_factory=list)
    status: dict[str, np.ndarray] = field(default_factory=dict)   # t, f, f_d, s, mode (≤ 100 Hz)
    path_models: dict[int, _core.PathModel] = field(default_factory=dict)
    final_q: np.ndarray | None = None
    us_frame_count: int = 0
    truncated: bool = False
    tick_compute_us: np.ndarray = field(default_factory=lambda: np.empty(0))  # every status
    ticks: int = 0          # the newest status' tick and late-tick count
    late_ticks: int = 0
    fault_union: int = 0    # every fault flag any status carried

    def first(self, name: str) -> ExamEvent | None:
        return next((e for e in self.events if e.event == name), None)


def event_from_message(message: exam_event_t, run: int = 0) -> ExamEvent:
    return ExamEvent(message.utime * 1e-6, message.event, message.site, message.s, message.f_d,
                     json.loads(message.detail or "{}"), run)


def observation_from_message(message: vessel_obs_t, run: int = 0) -> SiteObservation:
    veins = tuple(VeinSighting((vein.centroid_px[0], vein.centroid_px[1]), vein.area_mm2, vein.state,
                               tuple(vein.centroid_b)) for vein in message.veins)
    artery = (message.artery_centroid_px[0], message.artery_centroid_px[1]) if message.artery_found else None
    return SiteObservation(message.utime * 1e-6, message.force, bool(message.found),
                           message.lumen_area_mm2, message.lumen_state, veins, artery,
                           tuple(bool(c) for c in message.column_coupled), COL_SPACING_MM,
                           message.frame_index, tuple(message.position), tuple(message.centroid_b),
                           message.confidence, run, tuple(message.orientation))


def _events(path: Path) -> Iterator:
    """The events of an LCM log; stops with a warning at a log cut short."""
    if not path.is_file():
        raise FileNotFoundError(f"{path}: exam log not found")
    try:
        log = lcm.EventLog(str(path), "r")
    except OSError as error:
        raise ValueError(f"{path}: cannot open as an LCM log ({error})") from error
    count = 0
    whole = 0  # bytes of the log in whole events
    try:
        while True:
            try:
                event = log.read_next_event()
            except (OSError, ValueError) as error:
                if count == 0:
                    raise ValueError(f"{path}: not an LCM log ({error})") from error
                warnings.warn(f"{path}: the log is cut short after {count} events ({error}); "
                              "read up to there", stacklevel=3)
                return
            if event is None:
                if whole < log.size():
                    if count == 0:
                        raise ValueError(f"{path}: not an LCM log (no event in its "
                                         f"{log.size()} bytes)")
                    warnings.warn(f"{path}: the log is cut short after {count} events (the "
                                  f"last {log.size() - whole} bytes are not a whole event); "
                                  "read up to there", stacklevel=3)
                return
            count += 1
            whole = log.tell()
            yield event
    finally:
        log.close()


def read_exam_log(path: Path) -> ExamLog:
    path = Path(path)
    record = ExamLog(path)
    status_rows: list[tuple] = []
    compute: list[float] = []
    next_status_t = 0.0
    run = -1  # each exam_start begins a run (its own controller, its own robot clock)
    for event in _events(path):
        channel = event.channel
        try:
            if channel == CHANNELS.EXAM_EVENT:
                message = exam_event_t.decode(event.data)
                run += message.event == "exam_start"
                record.events.append(event_from_message(message, max(run, 0)))
            elif channel == CHANNELS.VESSEL_OBS:
                record.observations.append(observation_from_message(
                    vessel_obs_t.decode(event.data), max(run, 0)))
            elif channel == CHANNELS.CONTROLLER_STATUS:
                message = controller_status_t.decode(event.data)
                compute.append(message.tick_compute_us)
                record.ticks, record.late_ticks = message.tick, message.late_ticks
                record.fault_union |= message.fault_flags
                t = message.utime * 1e-6
                if t >= next_status_t:
                    status_rows.append((t, message.f, message.f_d, message.s, message.mode))
                    next_status_t = t + 1.0 / STATUS_RATE
            elif channel == CHANNELS.PATH_MODEL:
                model = _core.PathModel(decode_lcm(event.data))
                record.path_models[model.id] = model
            elif channel == CHANNELS.ROBOT_STATE:
                record.final_q = np.asarray(robot_state_t.decode(event.data).q)
            elif channel == CHANNELS.US_FRAME:
                record.us_frame_count += 1
        except ValueError as error:
            raise ValueError(f"{path}: a {channel} message does not decode ({error})") from error
    if record.first("exam_start") is None:
        raise ValueError(f"{path}: no exam_start event on {CHANNELS.EXAM_EVENT}: not a robdvt "
                         "exam log")
    last_run = max(e.run for e in record.events)
    record.truncated = not any(e.event == "exam_end" and e.run == last_run for e in record.events)
    record.tick_compute_us = np.asarray(compute)
    if status_rows:
        columns = list(zip(*status_rows, strict=True))
        record.status = {"t": np.array(columns[0]), "f": np.array(columns[1]),
                         "f_d": np.array(columns[2]), "s": np.array(columns[3]),
                         "mode": np.array(columns[4], dtype=str)}
    return record


def us_frames(path: Path, indices: Iterable[int]) -> dict[int, UsFrame]:
    """The US frames of the log with these indices (one more pass over the log)."""
    wanted = set(indices)
    frames: dict[int, UsFrame] = {}
    for event in _events(Path(path)):
        if len(frames) == len(wanted):
            break
        if event.channel != CHANNELS.US_FRAME:
            continue
        message = us_frame_t.decode(event.data)
        if message.index in wanted:
            frames[message.index] = UsFrame.from_lcm(message)
    return frames
