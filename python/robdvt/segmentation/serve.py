"""`robdvt seg serve`: US_FRAME in, VESSEL_OBS out, always on the newest frame.

Each cycle drains every US_FRAME message already waiting on the socket, keeping only the
newest (older ones are counted as dropped and never segmented), then segments that one
frame and publishes its vessel_obs_t. Frames therefore never queue behind the segmenter: a
frame is at most one segmentation old when its turn comes. Gaps in the publisher's frame index
between received frames are counted separately as missed (lost in transport).

With rate K (`--rate K`, for a machine that cannot keep up), only frames whose index is a
multiple of K are candidates; the others are counted as skipped by rate and never segmented.
K is stated in every VESSEL_OBS (rate_divisor), as is the service's CPU share: its process CPU
time over wall time in the last CPU_WINDOW_S (all threads, so 1.0 is one core busy).

Each observation lists every vein of the frame (veins, left to right), the artery and the
frame's coupling quality (segmentation/segmenter.py); a VesselTracker follows the vessels from
frame to frame, tells an ambiguous artery from a vein by its pulse and keeps the target vein (the
one the top-level fields describe: vessel_obs_t.lcm) on the vein it followed.

Frames without contact (in_contact false: a black image) are answered with found = false, no
vessels, coupling quality 0 and lumen state "no_contact" without running the network. Frames of
another imaging depth (a depth preset) are resampled to the model's row spacing; frames whose
width or footprint differs from the model's are rejected with a message naming the field, and
counted.

Lockstep (a controller run with --lockstep marks its frames answer_awaited): after a frame is
answered (its VESSEL_OBS published first), skipped by rate or rejected, the service acknowledges
it on LOCKSTEP_ACK (participant "segmenter", the frame's index), and says it leaves when it stops;
the controller's robot time does not run on past a frame it has not yet acknowledged
(cpp/include/robdvt/loop/lockstep_gate.h). The service is then on the run's critical path, not
beside a real-time tick: from its first such frame it runs at its parent's (the workflow's) nice
value instead of SERVE_NICENESS.
"""

from __future__ import annotations

import json
import os
import select
import signal
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import lcm
import numpy as np
from robdvt_lcm import lockstep_ack_t, us_frame_t, vein_obs_t, vessel_obs_t
from tqdm import tqdm

from robdvt import _core
from robdvt.runtime.lcm_client import open_lcm
from robdvt.runtime.processes import set_niceness
from robdvt.runtime.sensors import UsFrame
from robdvt.segmentation.segmenter import Segmentation, Segmenter, VesselSegment, check_geometry
from robdvt.segmentation.tracking import VesselTracker

US_FRAME = _core.channels.US_FRAME
VESSEL_OBS = _core.channels.VESSEL_OBS
LOCKSTEP_ACK = _core.channels.LOCKSTEP_ACK
CPU_WINDOW_S = 1.0


class CpuMeter:
    """This process's CPU time over wall time, per window of `window` s (cores)."""

    def __init__(self, window: float = CPU_WINDOW_S) -> None:
        self.window = window
        self.started_wall = self.wall = time.monotonic()
        self.started_cpu = self.cpu = time.process_time()
        self.share = 0.0

    def update(self) -> float:
        """The share over the last complete window (0 until one has passed)."""
        wall, cpu = time.monotonic(), time.process_time()
        if wall - self.wall >= self.window:
            self.share = (cpu - self.cpu) / (wall - self.wall)
            self.wall, self.cpu = wall, cpu
        return self.share

    def overall(self) -> float:
        """The share since the meter was made."""
        return (time.process_time() - self.started_cpu) / max(time.monotonic() - self.started_wall,
                                                              1e-9)


@dataclass
class ServeStats:
    received: int = 0
    processed: int = 0
    dropped: int = 0      # received, superseded by a newer frame before segmentation
    skipped_by_rate: int = 0  # received, index not a multiple of the rate divisor
    missed: int = 0       # publisher indices that never arrived
    rejected: int = 0     # undecodable or of another geometry
    found: int = 0
    states: dict[str, int] = field(default_factory=dict)  # published lumen states
    infer_ms: list[float] = field(default_factory=list)
    latency_ms: list[float] = field(default_factory=list)
    cpu_share: float = 0.0  # CPU time over wall time of the whole run, cores

    def summary(self) -> dict:
        def percentile(values: list[float], q: float) -> float | None:
            return float(np.percentile(values, q)) if values else None

        return {
            "received": self.received, "processed": self.processed, "dropped": self.dropped,
            "skipped_by_rate": self.skipped_by_rate, "missed": self.missed,
            "rejected": self.rejected, "found": self.found, "states": dict(self.states),
            "cpu_share": self.cpu_share,
            "infer_ms_p50": percentile(self.infer_ms, 50), "infer_ms_p99": percentile(self.infer_ms, 99),
            "latency_ms_p50": percentile(self.latency_ms, 50),
            "latency_ms_p99": percentile(self.latency_ms, 99),
        }


class VesselService:
    """Subscribes to `in_channel` on `lc` and publishes vessel_obs_t on `out_channel`,
    segmenting frames whose index is a multiple of `rate`."""

    def __init__(self, segmenter: Segmenter, lc: lcm.LCM, in_channel: str = US_FRAME,
                 out_channel: str = VESSEL_OBS, rate: int = 1) -> None:
        if rate < 1:
            raise ValueError(f"--rate: must be ≥ 1 (segment every rate-th frame), got {rate}")
        self.segmenter = segmenter
        self.rate = rate
        self.cpu = CpuMeter()
        self.lc = lc
        self.in_channel = in_channel
        self.out_channel = out_channel
        self.stats = ServeStats()
        self._pending: tuple[us_frame_t, float] | None = None
        self._last_index: int | None = None
        self._warned: set[str] = set()
        self.tracker = VesselTracker()
        self._lockstep = False  # a frame asked for its answer to be acknowledged
        self._subscription = lc.subscribe(in_channel, self._on_frame)

    def close(self) -> None:
        """Stops listening to `in_channel` (the LCM instance stays usable); a lockstep
        controller is told that this service no longer answers."""
        if self._lockstep:
            self._acknowledge(-1, leaving=True)
            self._lockstep = False
        self.lc.unsubscribe(self._subscription)

    def _acknowledge(self, frame_index: int, leaving: bool = False) -> None:
        message = lockstep_ack_t()
        message.utime = 0
        message.participant = "segmenter"
        message.owner_id = 0
        message.frame_index = frame_index
        message.leaving = leaving
        self.lc.publish(LOCKSTEP_ACK, message.encode())

    def _handled(self, frame: us_frame_t) -> None:
        """A frame needs no more work here: acknowledged if its controller awaits it."""
        if frame.answer_awaited:
            if not self._lockstep:
                set_niceness(os.getpriority(os.PRIO_PROCESS, os.getppid()))
            self._lockstep = True
            self._acknowledge(frame.index)

    def _on_frame(self, channel: str, data: bytes) -> None:
        try:
            frame = us_frame_t.decode(data)
        except ValueError as error:
            self.stats.rejected += 1
            self._warn(f"{channel}: dropped a message that is not a us_frame_t ({error})")
            return
        self.stats.received += 1
        if self._last_index is not None and frame.index > self._last_index + 1:
            self.stats.missed += frame.index - self._last_index - 1
        self._last_index = frame.index
        if frame.index % self.rate:
            self.stats.skipped_by_rate += 1
            self._handled(frame)
            return
        if self._pending is not None:
            self.stats.dropped += 1
        self._pending = (frame, time.monotonic())

    def drain(self, timeout: float) -> None:
        """Waits up to `timeout` s for traffic, then dispatches everything already waiting."""
        ready, _, _ = select.select([self.lc.fileno()], [], [], timeout)
        while ready:
            self.lc.handle()
            ready, _, _ = select.select([self.lc.fileno()], [], [], 0.0)

    def _warn(self, text: str) -> None:
        if text not in self._warned:
            self._warned.add(text)
            print(f"seg serve: {text}", file=sys.stderr)

    def process_pending(self) -> vessel_obs_t | None:
        """Segments the newest pending frame and publishes its observation (None if no frame
        was pending or it was rejected)."""
        if self._pending is None:
            return None
        message_in, received_at = self._pending
        self._pending = None
        try:
            frame = UsFrame.from_lcm(message_in)
            check_geometry(frame.geometry, self.segmenter.geometry,
                           f"{self.in_channel} frame {frame.index}")
        except ValueError as error:
            self.stats.rejected += 1
            self._warn(str(error))
            self._handled(message_in)
            return None
        message = empty_observation(frame, self.rate)
        if frame.in_contact:
            result = self.segmenter.segment(frame.image, frame.geometry)
            self.stats.infer_ms.append(result.infer_ms)
            self.tracker.update(result, frame.utime * 1e-6, frame.force)
            fill_observation(message, result, frame, self.tracker)
            self.stats.found += int(message.found)
        message.dropped = self.stats.dropped
        self.stats.states[message.lumen_state] = self.stats.states.get(message.lumen_state, 0) + 1
        message.cpu_share = self.cpu.update()
        self.stats.cpu_share = self.cpu.overall()
        message.latency_ms = (time.monotonic() - received_at) * 1e3
        self.stats.latency_ms.append(message.latency_ms)
        self.lc.publish(self.out_channel, message.encode())
        self._handled(message_in)
        self.stats.processed += 1
        return message

    def run(self, duration: float | None = None, max_frames: int | None = None,
            progress: bool = True) -> dict:
        """Serves until SIGINT/SIGTERM, `duration` s of wall clock or `max_frames` processed
        frames; returns the statistics summary."""
        stop = False

        def request_stop(signum: int, frame: object) -> None:
            nonlocal stop
            stop = True

        previous = {sig: signal.signal(sig, request_stop) for sig in (signal.SIGINT, signal.SIGTERM)}
        deadline = None if duration is None else time.monotonic() + duration
        bar = tqdm(desc="seg serve", unit="frame", disable=not progress)
        try:
            while not stop:
                if deadline is not None and time.monotonic() >= deadline:
                    break
                if max_frames is not None and self.stats.processed >= max_frames:
                    break
                self.drain(0.05)
                if self.process_pending() is not None:
                    bar.update()
                    bar.set_postfix(dropped=self.stats.dropped, found=self.stats.found,
                                    cpu=f"{self.cpu.share:.0%}")
        finally:
            self.stats.cpu_share = self.cpu.overall()
            bar.close()
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        return self.stats.summary()


def empty_observation(frame: UsFrame, rate: int) -> vessel_obs_t:
    """The VESSEL_OBS of a frame with nothing segmented (no contact: lumen state no_contact)."""
    message = vessel_obs_t()
    message.utime = frame.utime
    message.frame_index = frame.index
    message.position = frame.position.tolist()
    message.orientation = frame.orientation.tolist()
    message.force = frame.force
    message.found = False
    message.centroid_px = [0.0, 0.0]
    message.centroid_b = [0.0, 0.0, 0.0]
    message.lumen_area_mm2 = 0.0
    message.confidence = 0.0
    message.lumen_state = "no_contact"
    message.state_probability = [0.0] * 4
    message.rate_divisor = rate
    message.vein_count = 0
    message.veins = []
    message.target_vein = -1
    message.artery_found = False
    message.artery_centroid_px = [0.0, 0.0]
    message.artery_centroid_b = [0.0, 0.0, 0.0]
    message.artery_area_mm2 = 0.0
    message.artery_confidence = 0.0
    message.coupling_quality = 0.0
    message.column_count = 0
    message.column_coupled = []
    return message


def _vein_message(vein: VesselSegment, frame: UsFrame, tracker: VesselTracker) -> vein_obs_t:
    entry = vein_obs_t()
    entry.utime = frame.utime
    row, col = (float(v) for v in vein.centroid_px)
    entry.centroid_px = [row, col]
    entry.centroid_b = frame.pixel_to_base(row, col)[0].tolist()
    entry.area_mm2 = vein.area_px * frame.geometry.pixel_area * 1e6
    entry.confidence = vein.confidence
    entry.state = vein.state
    entry.coupling = vein.coupling
    entry.artery_share = vein.artery_share
    pulse = tracker.pulsatility_of(vein)
    entry.pulsatility = -1.0 if pulse is None else pulse
    entry.track = tracker.track_of(vein)
    return entry


def fill_observation(message: vessel_obs_t, result: Segmentation, frame: UsFrame,
                     tracker: VesselTracker) -> None:
    """The observation of a segmented frame: every vein, the artery, the coupling, and the
    target vein in the top-level fields (vessel_obs_t.lcm)."""
    message.veins = [_vein_message(vein, frame, tracker) for vein in result.veins]
    message.vein_count = len(message.veins)
    message.target_vein = result.target
    message.coupling_quality = result.coupling_quality
    message.column_coupled = [not bool(shadow) for shadow in result.shadow_columns]
    message.column_count = len(message.column_coupled)
    message.lumen_state = result.state
    message.confidence = result.confidence
    if result.found:
        target = message.veins[result.target]
        message.found = True
        message.centroid_px = list(target.centroid_px)
        message.centroid_b = list(target.centroid_b)
        message.lumen_area_mm2 = target.area_mm2
    if result.artery is not None:
        row, col = (float(v) for v in result.artery.centroid_px)
        message.artery_found = True
        message.artery_centroid_px = [row, col]
        message.artery_centroid_b = frame.pixel_to_base(row, col)[0].tolist()
        message.artery_area_mm2 = result.artery.area_px * frame.geometry.pixel_area * 1e6
        message.artery_confidence = result.artery.confidence


SERVE_NICENESS = 10  # the nice value of `seg serve`: after the controller and the workflow


def serve(checkpoint: Path, lcm_url: str | None = None, duration: float | None = None,
          max_frames: int | None = None, threads: int = 1, in_channel: str = US_FRAME,
          out_channel: str = VESSEL_OBS, progress: bool = True, rate: int = 1,
          backend: str = "onnxruntime", niceness: int = SERVE_NICENESS) -> dict:
    """Answers US frames with VESSEL_OBS until `duration` s or `max_frames`; `threads` inference
    threads at `niceness` (below the controller's threads: it must never starve the tick)."""
    set_niceness(niceness)
    segmenter = Segmenter(checkpoint, threads, backend)
    lc = open_lcm(lcm_url)
    service = VesselService(segmenter, lc, in_channel, out_channel, rate)
    print(f"seg serve: {checkpoint} ({backend}) on {in_channel} → {out_channel}, every "
          f"{'' if rate == 1 else f'{rate}-th '}frame", file=sys.stderr, flush=True)
    try:
        summary = service.run(duration, max_frames, progress)
    finally:
        service.close()
    print(json.dumps({"seg_serve": summary}), flush=True)
    return summary
