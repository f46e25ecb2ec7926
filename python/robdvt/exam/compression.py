"""The compression–release test at one site, done by the robot (the exam's autonomous mode).

At site s: tare the F/T in free space and land there (the first site, and a landing anew after
a retract) or slide to it in contact at the scan speed, settle at
the rest force, record the veins at rest, raise the force at `rate` until every vein closes or
the maximum is held, release to the rest force and record again. The verdict is per vein
(exam/verdict.py). Each phase starts with an
EXAM_EVENT; a phase ends once the segmenter has answered a frame taken after it (so the live
exam and the log hold the same observations); site_end carries the live verdict.

Forces in N, times in s of robot time, speeds in m/s.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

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
from robdvt.exam.verdict import SiteVerdict, all_closed, site_verdict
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


@dataclass
class CompressionSettings:
    rest_force: float = 2.0      # N, light contact (the least the controller accepts)
    max_force: float = 12.0      # N, the most a compression presses (≤ safety.max_contact_force)
    rate: float = 3.0            # N/s of the compression ramp
    rest_time: float = 0.8       # s at rest before and after the compression
    scan_speed: float = 0.015    # m/s from site to site

    def validate(self, config: Path | None = None) -> None:
        """ValueError naming the setting when the controller (with `config`) would refuse the
        test's commands — its own rule, before anything starts — or rest ≥ max force."""
        if not self.rest_force < self.max_force:
            raise ValueError(f"rest force {self.rest_force:g} N: expected below the maximum "
                             f"force ({self.max_force:g} N)")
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


def _dwell(client: ControllerClient, seconds: float, what: str) -> None:
    end = client.robot_time + seconds

    def done(c: ControllerClient) -> bool:
        _in_sweep(c, what)
        return c.robot_time >= end

    client.wait_for(done, seconds * 10 + 10.0, what)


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
    _dwell(client, settings.rest_time, f"site {site}: at rest")
    live.observed_since(rest.t, REST_OBSERVATIONS, f"site {site}: at rest")

    compress = live.publish("compress", site, s, settings.max_force)
    _ramp(live, site, s, settings, compress.t, [o for o in live.since(rest.t) if o.t < compress.t])
    release_t = client.robot_time
    live.answered_after(release_t)
    live.publish("release", site, s, settings.rest_force, t=release_t)
    _settle(client, s, settings.rest_force, settings.scan_speed, f"site {site}: release")
    _dwell(client, settings.rest_time, f"site {site}: at rest after release")
    end_t = client.robot_time
    live.answered_after(end_t)  # every frame before end_t is answered (seg serve keeps order)
    verdict = verdict_of(live.observations, [*live.events, ExamEvent(end_t, "site_end", site,
                                                                      s, 0.0, {})],
                         site, settings.max_force)
    live.publish("site_end", site, s, detail=verdict.to_dict(), t=end_t)
    return verdict


def _ramp(live: LiveExam, site: int, s: float, settings: CompressionSettings, start: float,
          rest: list[SiteObservation]) -> None:
    """Raises f_d from the rest force at settings.rate until every vein seen at rest has closed
    (as the verdict would see it) or the maximum force is held with MAX_FORCE_OBSERVATIONS
    answers there. The
    ramp pauses while the segmenter's newest answer is older than STALE_ANSWER (a busy machine):
    the force rises only as fast as the segmenter watches."""
    client = live.client
    what = f"site {site}: compression"
    target = settings.rest_force   # N: where the ramp is; `sent` trails it by < RAMP_STEP
    sent = settings.rest_force
    last_t = client.robot_time
    deadline = start + 3 * (settings.max_force - settings.rest_force) / settings.rate + 10.0
    judged = 0  # observations all_closed has seen: it is evaluated once per new answer
    while client.robot_time < deadline:
        client.handle(0.01)
        _in_sweep(client, what)
        now = client.robot_time
        fresh = bool(live.observations) and live.observations[-1].t >= now - STALE_ANSWER
        target = min(settings.max_force, target + (settings.rate * (now - last_t) if fresh else 0))
        last_t = now
        if target - sent >= RAMP_STEP or (target == settings.max_force and sent != target):
            client.send("SWEEP", f_d=target, v_s=settings.scan_speed, s_start=s, s_end=s)
            sent = target
        observed = live.since(start)
        if len(observed) > judged:
            judged = len(observed)
            if all_closed(rest, observed):
                return
        at_max = [o for o in observed if o.force >= settings.max_force - FORCE_SETTLED]
        if len(at_max) >= MAX_FORCE_OBSERVATIONS:
            return
    # The force did not reach the maximum in time: the verdict says so.


def verdict_of(observations, events, site: int, max_force: float) -> SiteVerdict:
    """The verdict of `site` from the observations and events (live, or read from the log)."""
    rest, compress, release = site_series(observations, events, site)
    return site_verdict(rest, compress, release, max_force)


def settings_record(settings: CompressionSettings) -> dict:
    return asdict(settings)
