"""The compression–release test at one site, done by the robot (the exam's autonomous mode).

At site s: tare the F/T in free space and land there (the first site, and a landing anew after
a retract) or slide to it in contact at the scan speed, settle at the rest force, record the
veins at rest, raise the force until every vein closes or the maximum is held, release to the
rest force and record again. The verdict is per vein (exam/verdict.py). Each phase starts with an
EXAM_EVENT; a phase ends once the segmenter has answered a frame taken after it (so the live
exam and the log hold the same observations); site_end carries the live verdict.

Paced by what the segmenter sees, not by fixed waits:
  * rest: ends once the last REST_STABLE_OBSERVATIONS answers all show every vein of the window,
    each within REST_AREA_SPREAD of its median area, at the rest force — or after `rest_time`;
  * compression: f_d rises at `approach_rate` while every vein seen at rest keeps more than
    NARROWING_AREA_FRACTION of its rest area, then (once one has narrowed below it, for the rest
    of the ramp) at `rate`, the rate the closing force is read at (0.1 N a frame at 3 N/s, 30 Hz);
  * at the maximum force: held until every vein still open has stopped closing — at the rate
    its area shrank over the last HOLD_TREND_OBSERVATIONS answers it would not reach the closed
    area within HOLD_CLOSURE_HORIZON — or for MAX_HOLD_TIME (viscoelastic tissue creeps at
    constant force, and a vein under it keeps closing: the hold waits for that, and only that);
  * release: ends once every vein seen at rest is open again, at least REOPENED_AREA_FRACTION of
    its rest area, in REOPENED_OBSERVATIONS answers in a row — or after `rest_time`.
A site whose veins the segmenter does not see steadily waits the full `rest_time` and ramps at
`rate` throughout; every verdict keeps verdict.py's minimum numbers of answers.

Forces in N, times in s of robot time, speeds in m/s.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from robdvt_lcm import exam_event_t

from robdvt import _core
from robdvt.exam.recording import (
    ExamDigest,
    ExamEvent,
    SiteObservation,
    decode_observation,
    decoded,
    event_from_message,
    sha256_of,
)
from robdvt.exam.sites import site_series
from robdvt.exam.verdict import (
    CLOSED_AREA_FRACTION,
    SiteVerdict,
    VeinTrack,
    all_closed,
    in_contact,
    match,
    rest_tracks,
    site_verdict,
)
from robdvt.runtime import phases
from robdvt.runtime.arguments import refuse_what_the_controller_would
from robdvt.runtime.lcm_client import ControllerClient, ControllerFault, ControllerTimeout

EXAM_EVENT = _core.channels.EXAM_EVENT
VESSEL_OBS = _core.channels.VESSEL_OBS
FORCE_SETTLED = 0.3        # N: the force is within this of its target
SETTLE_TIMEOUT = 5.0       # s of robot time to settle at a force
ANSWER_TIMEOUT = 10.0      # s of wall clock for a busy segmenter to answer a frame
STALE_ANSWER = 0.25        # s of robot time: an older newest answer pauses the ramp
REST_OBSERVATIONS = 5      # answers at rest before the compression starts
MAX_FORCE_OBSERVATIONS = 3  # answers at the maximum force before releasing
RAMP_STEP = 0.1            # N: the ramp's f_d is sent in steps of at least this
REST_STABLE_OBSERVATIONS = 8   # answers (0.27 s at 30 Hz) that must agree before the rest ends
REST_AREA_SPREAD = 0.1         # (max − min) / median area of each vein over those answers
NARROWING_AREA_FRACTION = 0.6  # of the rest area: below it the ramp slows to `rate`
REOPENED_AREA_FRACTION = 0.8   # of the rest area: a vein back open after the release
REOPENED_OBSERVATIONS = 3      # answers in a row that must see every vein reopened
HOLD_TREND_OBSERVATIONS = 8    # answers at the maximum force a vein's closing rate is fitted to
HOLD_CLOSURE_HORIZON = 2.0     # s: a vein that would close within it at that rate is waited for
MAX_HOLD_TIME = 3.0            # s at the maximum force at most (first to last answer there)


@dataclass
class CompressionSettings:
    rest_force: float = 2.0      # N, light contact (the least the controller accepts)
    max_force: float = 12.0      # N, the most a compression presses (≤ safety.max_contact_force)
    rate: float = 3.0            # N/s of the compression ramp once a vein narrows
    approach_rate: float = 5.0   # N/s before (≤ the controller's f_d ramp, approach.max_force_rate)
    rest_time: float = 0.8       # s at most at rest before and after the compression
    scan_speed: float = 0.015    # m/s from site to site

    def validate(self, config: Path | None = None) -> None:
        """ValueError naming the setting when the controller (with `config`) would refuse the
        test's commands — its own rule, before anything starts — rest ≥ max force, or a ramp
        rate the controller's f_d ramp cannot follow."""
        if not self.rest_force < self.max_force:
            raise ValueError(f"rest force {self.rest_force:g} N: expected below the maximum "
                             f"force ({self.max_force:g} N)")
        controller_rate = _core.max_force_rate(None if config is None else str(config))
        if not 0 < self.rate <= self.approach_rate <= controller_rate:
            raise ValueError(f"compression rates {self.rate:g} and {self.approach_rate:g} N/s: "
                             f"expected 0 < rate ≤ approach_rate ≤ the controller's f_d ramp "
                             f"({controller_rate:g} N/s, approach.max_force_rate)")
        refuse_what_the_controller_would(f"rest force {self.rest_force:g} N, scan speed "
                                         f"{self.scan_speed:g} m/s", "SWEEP", config,
                                         f_d=self.rest_force, v_s=self.scan_speed)
        refuse_what_the_controller_would(f"--max-force {self.max_force:g}", "SWEEP", config,
                                         f_d=self.max_force, v_s=self.scan_speed)


class LiveExam:
    """The exam's events and the segmenter's observations as the exam sees them: it publishes
    EXAM_EVENT and keeps every VESSEL_OBS, in the types `robdvt report` reads from the log (a
    VESSEL_OBS that the report would drop is dropped here too, and counted). With a digest, it
    adds every event it publishes to it and writes it at the exam's start and end, after the
    path and at every site_end (recording.py)."""

    DIGEST_WRITTEN_AT = ("exam_start", "path", "site_end", "exam_end")

    def __init__(self, client: ControllerClient, digest: ExamDigest | None = None) -> None:
        self.client = client
        self.digest = digest
        self.events: list[ExamEvent] = []
        self.observations: list[SiteObservation] = []
        self.rejected_observations = 0
        client.lcm.subscribe(VESSEL_OBS, self._on_observation)

    def _on_observation(self, channel: str, data: bytes) -> None:
        observation, _ = decoded(decode_observation, data)
        if observation is None:
            self.rejected_observations += 1
        else:
            self.observations.append(observation)

    def publish(self, event: str, site: int = -1, s: float = 0.0, f_d: float = 0.0,
                detail: dict | None = None, t: float | None = None) -> ExamEvent:
        """Publishes an event at robot time t (default: the newest ROBOT_STATE's);
        RecordingFailed if the digest cannot be written."""
        message = exam_event_t()
        message.utime = self.client.state.utime if t is None else round(t * 1e6)
        message.event = event
        message.site = site
        message.s = s
        message.f_d = f_d
        message.detail = json.dumps(detail or {})
        data = message.encode()
        self.client.lcm.publish(EXAM_EVENT, data)
        record = event_from_message(message, sha256=sha256_of(data))
        self.events.append(record)
        if self.digest is not None:
            self.digest.add(record, self.events, self.observations)
            if event in self.DIGEST_WRITTEN_AT:
                self.digest.write()
        return record

    def answered_after(self, t: float) -> None:
        """Waits until the segmenter has answered a frame taken after robot time t."""
        deadline = time.monotonic() + ANSWER_TIMEOUT
        while not (self.observations and self.observations[-1].t >= t):
            if time.monotonic() > deadline:
                raise ControllerTimeout(f"seg serve: no VESSEL_OBS for a frame after t = {t:.2f} s "
                                        f"within {ANSWER_TIMEOUT:g} s")
            self.client.handle(0.01)

    def observed_since(self, t: float, count: int, what: str) -> None:
        """Waits (up to ANSWER_TIMEOUT) until `count` answers for frames after t have arrived;
        fewer leave the verdict to say so."""
        deadline = time.monotonic() + ANSWER_TIMEOUT
        while len(self.since(t)) < count and time.monotonic() < deadline:
            _in_sweep(self.client, what)
            self.client.handle(0.01)

    def since(self, t: float) -> list[SiteObservation]:
        return [o for o in self.observations if o.t >= t]


def _in_sweep(client: ControllerClient, what: str) -> None:
    """Raises ControllerFault if the controller left SWEEP or flagged a fault."""
    status = client.status
    if status.mode != "SWEEP" or status.fault_flags:
        raise ControllerFault(what, status.mode, status.fault_flags)


def _await(live: LiveExam, start: float, longest: float, enough, what: str) -> None:
    """Holds still from robot time `start` until `enough(answers since start)` or `longest` s
    have passed (a wait that ends with the controller's or a process's failure, as every wait)."""
    client = live.client
    end = start + longest

    def done(c: ControllerClient) -> bool:
        _in_sweep(c, what)
        return c.robot_time >= end or enough(live.since(start))

    client.wait_for(done, longest * 10 + 10.0, what)


def _areas(tracks: Sequence[VeinTrack], observation: SiteObservation) -> list[float | None]:
    """Per track, its open lumen's area in `observation` (None: not seen, or seen closed)."""
    return [None if v is None or v.state == "closed" else v.area_mm2
            for v in match(observation, tracks)]


def rest_is_stable(answers: Sequence[SiteObservation], rest_force: float) -> bool:
    """The rest reading has settled: the last REST_STABLE_OBSERVATIONS answers are at the rest
    force (within FORCE_SETTLED), show at least one vein, and every vein of that window in each
    of them, each within REST_AREA_SPREAD of its median area."""
    window = list(answers[-REST_STABLE_OBSERVATIONS:])
    if len(window) < REST_STABLE_OBSERVATIONS or any(
            abs(o.force - rest_force) >= FORCE_SETTLED or o.state == "no_contact" for o in window):
        return False
    tracks = rest_tracks(window)
    if not tracks:
        return False
    areas = [_areas(tracks, o) for o in window]
    for per_track in zip(*areas):
        if any(a is None for a in per_track):
            return False
        median = sorted(per_track)[len(per_track) // 2]
        if median <= 0 or max(per_track) - min(per_track) > REST_AREA_SPREAD * median:
            return False
    return True


def reopened(tracks: Sequence[VeinTrack], answers: Sequence[SiteObservation]) -> bool:
    """Every vein seen at rest is open again: at least REOPENED_AREA_FRACTION of its rest area in
    each of the last REOPENED_OBSERVATIONS answers (never with no vein seen at rest)."""
    window = list(answers[-REOPENED_OBSERVATIONS:])
    if not tracks or len(window) < REOPENED_OBSERVATIONS:
        return False
    return all(area is not None and area >= REOPENED_AREA_FRACTION * track.rest_area
               for o in window for track, area in zip(tracks, _areas(tracks, o)))


def still_closing(tracks: Sequence[VeinTrack], at_max: Sequence[SiteObservation]) -> bool:
    """Some vein seen at rest may yet close at the maximum force: fewer than
    HOLD_TREND_OBSERVATIONS answers there, a vein seen in only some of the last ones, or one whose
    area, at the rate a least-squares line through the last ones shrinks, would reach the closed
    area (verdict.CLOSED_AREA_FRACTION of its rest area) within HOLD_CLOSURE_HORIZON. A vein
    closed or not seen in all of them has nothing left to wait for."""
    window = list(at_max[-HOLD_TREND_OBSERVATIONS:])
    if len(window) < HOLD_TREND_OBSERVATIONS:
        return True
    times = np.array([o.t for o in window])
    per_answer = [_areas(tracks, o) for o in window]
    for track, areas in zip(tracks, zip(*per_answer)):
        seen = [a is not None for a in areas]
        if not any(seen):
            continue
        if not all(seen):
            return True
        shrink_rate = -np.polyfit(times - times[0], np.array(areas, dtype=float), 1)[0]  # mm²/s
        left = areas[-1] - CLOSED_AREA_FRACTION * track.rest_area                       # mm²
        if shrink_rate > 0 and left < shrink_rate * HOLD_CLOSURE_HORIZON:
            return True
    return False


def narrowest_fraction(tracks: Sequence[VeinTrack], observation: SiteObservation) -> float:
    """The smallest share of its rest area that a vein seen at rest keeps in `observation` (0
    for a vein not seen, or seen closed; 0 with no vein seen at rest)."""
    if not tracks:
        return 0.0
    return min(0.0 if area is None else area / track.rest_area
               for track, area in zip(tracks, _areas(tracks, observation)))


def _settle(client: ControllerClient, s: float, f_d: float, speed: float, what: str) -> None:
    """Holds path point s and waits until the force is within FORCE_SETTLED of f_d."""
    client.command_and_wait("SWEEP", phases.PHASE_TIMEOUT, f_d=f_d, v_s=speed, s_start=s,
                            s_end=s)
    start = client.robot_time

    def settled(c: ControllerClient) -> bool:
        _in_sweep(c, what)
        if c.robot_time - start > SETTLE_TIMEOUT:
            raise ControllerTimeout(f"{what}: the force stayed at {c.status.f:.2f} N, not "
                                    f"{f_d:g} N, for {SETTLE_TIMEOUT:g} s")
        return abs(c.status.f - f_d) < FORCE_SETTLED

    client.wait_for(settled, SETTLE_TIMEOUT * 10 + 10.0, what)


def compression_test(live: LiveExam, site: int, s: float, settings: CompressionSettings,
                     first: bool) -> SiteVerdict:
    """One site's test (module docstring); its live verdict. WorkflowFailure on a fault."""
    client = live.client
    live.publish("site_start", site, s)
    if first:
        phases.press(client, s, settings.rest_force)  # TARE in free space, then LAND
    else:
        phases.sweep(client, s, settings.scan_speed, settings.rest_force)
    _settle(client, s, settings.rest_force, settings.scan_speed, f"site {site}: rest force")
    rest = live.publish("rest", site, s, settings.rest_force)
    _await(live, rest.t, settings.rest_time, lambda answers: rest_is_stable(
        answers, settings.rest_force), f"site {site}: at rest")
    live.observed_since(rest.t, REST_OBSERVATIONS, f"site {site}: at rest")

    compress = live.publish("compress", site, s, settings.max_force)
    at_rest = [o for o in live.since(rest.t) if o.t < compress.t]
    _ramp(live, site, s, settings, compress.t, at_rest)
    release_t = client.robot_time
    live.answered_after(release_t)
    live.publish("release", site, s, settings.rest_force, t=release_t)
    _settle(client, s, settings.rest_force, settings.scan_speed, f"site {site}: release")
    tracks = rest_tracks(in_contact(at_rest))
    _await(live, client.robot_time, settings.rest_time,
           lambda answers: reopened(tracks, answers), f"site {site}: at rest after release")
    end_t = client.robot_time
    live.answered_after(end_t)  # every frame before end_t is answered (seg serve keeps order)
    verdict = verdict_of(live.observations, [*live.events, ExamEvent(end_t, "site_end", site,
                                                                      s, 0.0, {})],
                         site, settings.max_force)
    live.publish("site_end", site, s, detail=verdict.to_dict(), t=end_t)
    return verdict


def _ramp(live: LiveExam, site: int, s: float, settings: CompressionSettings, start: float,
          rest: list[SiteObservation]) -> None:
    """Raises f_d from the rest force until every vein seen at rest has closed (as the verdict
    would see it) or the maximum force is held with MAX_FORCE_OBSERVATIONS answers there and no
    vein still closing (still_closing; at most MAX_HOLD_TIME): at
    settings.approach_rate while every vein keeps more than NARROWING_AREA_FRACTION of its rest
    area, at settings.rate from the first answer where one does not (module docstring). The
    ramp pauses while the segmenter's newest answer is older than STALE_ANSWER (a busy machine):
    the force rises only as fast as the segmenter watches."""
    client = live.client
    what = f"site {site}: compression"
    target = settings.rest_force   # N: where the ramp is; `sent` trails it by < RAMP_STEP
    sent = settings.rest_force
    last_t = client.robot_time
    deadline = start + 3 * (settings.max_force - settings.rest_force) / settings.rate + 10.0
    tracks = rest_tracks(in_contact(rest))
    rate = settings.approach_rate if tracks else settings.rate
    judged = 0  # observations all_closed has seen: it is evaluated once per new answer
    while client.robot_time < deadline:
        client.handle(0.01)
        _in_sweep(client, what)
        now = client.robot_time
        fresh = bool(live.observations) and live.observations[-1].t >= now - STALE_ANSWER
        target = min(settings.max_force, target + (rate * (now - last_t) if fresh else 0))
        last_t = now
        if target - sent >= RAMP_STEP or (target == settings.max_force and sent != target):
            client.send("SWEEP", f_d=target, v_s=settings.scan_speed, s_start=s, s_end=s)
            sent = target
        observed = live.since(start)
        if len(observed) > judged:
            if any(narrowest_fraction(tracks, o) <= NARROWING_AREA_FRACTION
                   for o in observed[judged:]):
                rate = settings.rate
            judged = len(observed)
            if all_closed(rest, observed):
                return
        at_max = [o for o in observed if o.force >= settings.max_force - FORCE_SETTLED]
        if len(at_max) >= MAX_FORCE_OBSERVATIONS and (
                not still_closing(tracks, at_max) or at_max[-1].t - at_max[0].t >= MAX_HOLD_TIME):
            return
    # The force did not reach the maximum in time: the verdict says so.


def verdict_of(observations, events, site: int, max_force: float) -> SiteVerdict:
    """The verdict of `site` from the observations and events (live, or read from the log)."""
    rest, compress, release = site_series(observations, events, site)
    return site_verdict(rest, compress, release, max_force)


def settings_record(settings: CompressionSettings) -> dict:
    return asdict(settings)
