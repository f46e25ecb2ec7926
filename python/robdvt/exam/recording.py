"""The exam's record: every LCM channel goes to DIR/exam.lcmlog through LCM's own logger, and the
log is read back here into what the report needs, so that `robdvt report` rebuilds the exam from
the log alone.

    ExamLogger(path)           lcm-logger as a child process (flushes every 100 ms)
    read_exam_log(path)        ExamLog: events (EXAM_EVENT), observations (VESSEL_OBS), the
                               controller's status at ≤ STATUS_RATE Hz, the path models
                               (PATH_MODEL), the robot's final configuration (the last
                               ROBOT_STATE: the only one decoded)
    us_frames(path, indices)   the US frames (US_FRAME) with those indices, in a second pass
    cut_torn_tail(path)        a log ending in a part record (its writer was killed) cut back to
                               its last whole record before a resumed exam appends to it
    ExamDigest(path, run)      the exam's digest of what it published and judged on, written
                               beside the log (digest_path(log)) by the exam itself
    check_digest(log)          DigestCheck: the log's records recomputed against that digest

The digest (DIR/exam.digest.json, JSON, written whole at the exam's start, after its path, at
every site_end and at its end, so that a killed exam still vouches for the sites it finished)
holds, with SHA-256 over the records' bytes exactly as published and as lcm-logger stores them:

    runs.R   every EXAM_EVENT of run R in publication order as a hash chain (count, head) and
             the run's exam_start record (the report's settings and phantom come from run 0's)
    sites.I  of site I's last run: its EXAM_EVENT records and the VESSEL_OBS records its verdict
             was judged on (site_series), as a digest of their sorted record hashes and counts

A resumed exam continues the digest (a new run; a site tested again replaces its entry). The
hashes carry no key: they detect a log that changed after the exam judged it (a flipped bit, a
lost or zeroed record), not a forger who rewrites the log and its digest together.

A log cut short (the exam was killed) is read up to its last whole event, with a warning; a file
that is not an LCM log is a ValueError naming it. Every record is decoded by code that cannot
throw (decoded()): one that does not decode, or whose numbers are not finite and in range, is
dropped, kept in ExamLog.rejected with its channel, logger time and reason, and warned of.
"""

from __future__ import annotations

import hashlib
import json
import math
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
from robdvt.exam.sites import site_series
from robdvt.exam.verdict import Observation, VeinSighting
from robdvt.path.io import decode_lcm
from robdvt.runtime.failures import WorkflowFailure
from robdvt.runtime.files import write_atomically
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
    logged: float = 0.0  # s, the logger's clock when it received the event (0: not from a log)
    record_sha256: bytes = field(default=b"", repr=False)  # of the encoded record (b"": none)


@dataclass(frozen=True)
class RejectedRecord:
    """A log record dropped because it does not decode or its content is out of range."""

    channel: str
    logged: float   # s, the logger's clock when it received the record
    reason: str


@dataclass(frozen=True)
class SiteObservation(Observation):
    """An Observation with what the report and the bench also use."""

    frame_index: int = -1
    position: tuple = (0.0, 0.0, 0.0)      # T_B_P at the frame, m
    centroid_b: tuple = (0.0, 0.0, 0.0)    # lumen centroid in B, m (found frames)
    confidence: float = 0.0
    run: int = 0                           # as ExamEvent.run
    orientation: tuple = (1.0, 0.0, 0.0, 0.0)  # T_B_P at the frame, quaternion w, x, y, z
    record_sha256: bytes = field(default=b"", repr=False, compare=False)  # as ExamEvent's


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
    rejected: list[RejectedRecord] = field(default_factory=list)
    ticks: int = 0          # the newest status' tick and late-tick count
    late_ticks: int = 0
    fault_union: int = 0    # every fault flag any status carried
    lockstep_statuses: int = 0  # statuses of a controller in lockstep (robdvt exam --lockstep)
    event_records: list[tuple[int, bytes]] = field(default_factory=list)  # (run, SHA-256) of
    #                                         every EXAM_EVENT record in log order, decoded or not

    def first(self, name: str) -> ExamEvent | None:
        return next((e for e in self.events if e.event == name), None)


def sha256_of(data: bytes) -> bytes:
    return hashlib.sha256(data).digest()


def event_from_message(message: exam_event_t, run: int = 0, logged: float = 0.0,
                       sha256: bytes = b"") -> ExamEvent:
    detail = json.loads(message.detail or "{}")
    if not isinstance(detail, dict):
        raise TypeError(f"field 'detail': expected a JSON object, got {type(detail).__name__}")
    _require_finite(message, "s", "f_d")
    return ExamEvent(message.utime * 1e-6, message.event, message.site, message.s, message.f_d,
                     detail, run, logged, sha256)


def observation_from_message(message: vessel_obs_t, run: int = 0,
                             sha256: bytes = b"") -> SiteObservation:
    _require_finite(message, "force", "lumen_area_mm2", "confidence", "position", "centroid_b",
                    "orientation")
    if message.lumen_area_mm2 < 0.0:
        raise ValueError(f"field 'lumen_area_mm2': expected ≥ 0, got {message.lumen_area_mm2:g}")
    for vein in message.veins:
        _require_finite(vein, "centroid_px", "area_mm2", "centroid_b")
        if vein.area_mm2 < 0.0:
            raise ValueError(f"field 'veins[].area_mm2': expected ≥ 0, got {vein.area_mm2:g}")
    if message.artery_found:
        _require_finite(message, "artery_centroid_px")
    veins = tuple(VeinSighting((vein.centroid_px[0], vein.centroid_px[1]), vein.area_mm2, vein.state,
                               tuple(vein.centroid_b)) for vein in message.veins)
    artery = (message.artery_centroid_px[0], message.artery_centroid_px[1]) if message.artery_found else None
    return SiteObservation(message.utime * 1e-6, message.force, bool(message.found),
                           message.lumen_area_mm2, message.lumen_state, veins, artery,
                           tuple(bool(c) for c in message.column_coupled), COL_SPACING_MM,
                           message.frame_index, tuple(message.position), tuple(message.centroid_b),
                           message.confidence, run, tuple(message.orientation), sha256)


def _require_finite(message, *names: str) -> None:
    """ValueError naming the first field of `message` (a number or an array) that is not
    finite."""
    for name in names:
        value = getattr(message, name)
        values = value if isinstance(value, (list, tuple)) else (value,)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
            raise ValueError(f"field '{name}': expected finite numbers, got {value!r}")


def decode_event(data: bytes, run: int = 0, logged: float = 0.0) -> ExamEvent:
    return event_from_message(exam_event_t.decode(data), run, logged, sha256_of(data))


def decode_observation(data: bytes, run: int = 0) -> SiteObservation:
    return observation_from_message(vessel_obs_t.decode(data), run, sha256_of(data))


def decoded(decode, data: bytes, *args):
    """(decode(data, *args), None), or (None, the reason) for a record that does not decode or
    is out of range: never raises (the generated decoders raise ValueError, struct.error,
    UnicodeDecodeError, ...; json.loads raises on a damaged detail)."""
    try:
        return decode(data, *args), None
    except Exception as error:  # noqa: BLE001 (every failure of a record is its rejection)
        return None, f"{type(error).__name__}: {error}"


def _status_row(data: bytes) -> controller_status_t:
    message = controller_status_t.decode(data)
    _require_finite(message, "f", "f_d", "s", "tick_compute_us")
    return message


def _robot_q(data: bytes) -> np.ndarray:
    message = robot_state_t.decode(data)
    _require_finite(message, "q")
    return np.asarray(message.q)


def _us_frame(data: bytes) -> UsFrame:
    return UsFrame.from_lcm(us_frame_t.decode(data))


def _path_model(data: bytes) -> _core.PathModel:
    return _core.PathModel(decode_lcm(data))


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


def _whole_length(path: Path) -> int:
    """Bytes of the log up to the end of its last whole record."""
    log = lcm.EventLog(str(path), "r")
    whole = 0
    try:
        while True:
            try:
                if log.read_next_event() is None:
                    return whole
            except (OSError, ValueError):
                return whole
            whole = log.tell()
    finally:
        log.close()


def cut_torn_tail(path: Path) -> Path | None:
    """Cuts a log that ends in a part record back to its last whole record (a record appended
    after a part one would be read as the rest of it, and lost); the part record's bytes are
    kept in PATH.torn-N. Returns that file, or None if the log ended in a whole record."""
    path = Path(path)
    whole, size = _whole_length(path), path.stat().st_size
    if whole >= size:
        return None
    kept = next(path.with_name(f"{path.name}.torn-{n}") for n in range(1, 10_000)
                if not path.with_name(f"{path.name}.torn-{n}").exists())
    with open(path, "r+b") as log:
        log.seek(whole)
        kept.write_bytes(log.read())
        log.truncate(whole)
    return kept


def read_exam_log(path: Path) -> ExamLog:
    path = Path(path)
    record = ExamLog(path)
    status_rows: list[tuple] = []
    compute: list[float] = []
    next_status_t = 0.0
    run = -1  # each exam_start begins a run (its own controller, its own robot clock)
    last_robot_state: tuple[bytes, float] | None = None
    for event in _events(path):
        channel, logged = event.channel, event.timestamp * 1e-6
        reason = None
        if channel == CHANNELS.EXAM_EVENT:
            exam_event, reason = decoded(decode_event, event.data, max(run, 0), logged)
            if exam_event is not None:
                if exam_event.event == "exam_start":
                    run += 1
                    exam_event.run = run
                record.events.append(exam_event)
            record.event_records.append((max(run, 0), sha256_of(event.data)))
        elif channel == CHANNELS.VESSEL_OBS:
            observation, reason = decoded(decode_observation, event.data, max(run, 0))
            if observation is not None:
                record.observations.append(observation)
        elif channel == CHANNELS.CONTROLLER_STATUS:
            message, reason = decoded(_status_row, event.data)
            if message is not None:
                compute.append(message.tick_compute_us)
                record.ticks, record.late_ticks = message.tick, message.late_ticks
                record.fault_union |= message.fault_flags
                record.lockstep_statuses += bool(message.lockstep)
                t = message.utime * 1e-6
                if t >= next_status_t:
                    status_rows.append((t, message.f, message.f_d, message.s, message.mode))
                    next_status_t = t + 1.0 / STATUS_RATE
        elif channel == CHANNELS.PATH_MODEL:
            model, reason = decoded(_path_model, event.data)
            if model is not None:
                record.path_models[model.id] = model
        elif channel == CHANNELS.ROBOT_STATE:
            last_robot_state = (event.data, logged)
        elif channel == CHANNELS.US_FRAME:
            record.us_frame_count += 1
        if reason is not None:
            record.rejected.append(RejectedRecord(channel, logged, reason))
    if last_robot_state is not None:  # the final configuration (the others are not decoded)
        record.final_q, reason = decoded(_robot_q, last_robot_state[0])
        if reason is not None:
            record.rejected.append(RejectedRecord(CHANNELS.ROBOT_STATE, last_robot_state[1],
                                                  reason))
    if record.rejected:
        first = record.rejected[0]
        warnings.warn(f"{path}: {len(record.rejected)} records do not decode or are out of "
                      f"range and were dropped (the first: {first.channel}: {first.reason})",
                      stacklevel=2)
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


# ------------------------------------------------------------------------------------- digest
DIGEST_FORMAT = "robdvt exam digest 1"
CHAIN_START = bytes(32)  # the head of a run's event chain before its first event


class RecordingFailed(WorkflowFailure):
    """The exam could not write its digest (a full disk, ...): the sites after it could not be
    vouched for."""


def digest_path(log_path: Path) -> Path:
    """The digest beside a log: DIR/exam.lcmlog → DIR/exam.digest.json."""
    log_path = Path(log_path)
    return log_path.with_name(f"{log_path.stem}.digest.json")


def chained(head: bytes, record: bytes) -> bytes:
    """The event chain's next head: SHA-256 of the previous head and the record's hash."""
    return hashlib.sha256(head + record).digest()


def site_digest(observations, events, site: int) -> dict | None:
    """Site `site`'s entry of the digest from events and observations (live, or read from the
    log): its EXAM_EVENT records of its last run and the VESSEL_OBS records it was judged on
    (site_series), hashed in sorted order (the logger and the exam may receive them in another
    order); None if it has no event."""
    mine = [e for e in events if e.site == site]
    if not mine:
        return None
    run = mine[-1].run
    mine = [e for e in mine if e.run == run]
    judged = [o for series in site_series(observations, events, site) for o in series]
    digest = hashlib.sha256(b"site events")
    for record in sorted(e.record_sha256 for e in mine):
        digest.update(record)
    digest.update(b"observations judged")
    for record in sorted(o.record_sha256 for o in judged):
        digest.update(record)
    return {"sha256": digest.hexdigest(), "events": len(mine), "observations": len(judged)}


def _hex_digest(value, name: str) -> str:
    if not (isinstance(value, str) and len(value) == 64
            and all(c in "0123456789abcdef" for c in value)):
        raise ValueError(f"field '{name}': expected a SHA-256 in hex, got {value!r}")
    return value


def _count(value, name: str) -> int:
    if not (isinstance(value, int) and not isinstance(value, bool) and value >= 0):
        raise ValueError(f"field '{name}': expected a count ≥ 0, got {value!r}")
    return value


def _index_keys(entries, name: str) -> dict:
    if not isinstance(entries, dict) or not all(
            isinstance(key, str) and key.isdigit() and isinstance(entry, dict)
            for key, entry in entries.items()):
        raise ValueError(f"field '{name}': expected an object of objects keyed by index")
    return entries


def read_digest(path: Path) -> dict:
    """The digest file, checked field by field; ValueError naming the file and field."""
    path = Path(path)
    try:
        digest = json.loads(path.read_text())
        if not isinstance(digest, dict) or digest.get("format") != DIGEST_FORMAT:
            raise ValueError(f"field 'format': expected {DIGEST_FORMAT!r}")
        for key, run in _index_keys(digest.get("runs"), "runs").items():
            _count(run.get("events"), f"runs.{key}.events")
            _hex_digest(run.get("sha256"), f"runs.{key}.sha256")
            if run.get("exam_start") is not None:
                _hex_digest(run["exam_start"], f"runs.{key}.exam_start")
        for key, site in _index_keys(digest.get("sites"), "sites").items():
            _hex_digest(site.get("sha256"), f"sites.{key}.sha256")
            _count(site.get("events"), f"sites.{key}.events")
            _count(site.get("observations"), f"sites.{key}.observations")
    except (UnicodeDecodeError, ValueError, AttributeError) as error:
        raise ValueError(f"{path}: not an exam digest ({error})") from error
    return digest


class ExamDigest:
    """The digest an exam keeps of what it publishes and judges on (module docstring), for its
    run `run`, continuing the one already beside the log (a resumed exam)."""

    def __init__(self, path: Path, run: int, previous: dict | None = None) -> None:
        self.path = Path(path)
        self.data = previous or {"format": DIGEST_FORMAT, "runs": {}, "sites": {}}
        self.head = CHAIN_START
        self.run = {"events": 0, "sha256": CHAIN_START.hex(), "exam_start": None}
        self.data["runs"][str(run)] = self.run

    @classmethod
    def continuing(cls, path: Path, run: int, say=print) -> ExamDigest:
        """The digest of run `run` of the exam logged beside `path`: the existing digest
        continued, or a new one (none yet, or one that does not read: said)."""
        previous = None
        if run > 0 and Path(path).exists():
            try:
                previous = read_digest(path)
            except (OSError, ValueError) as error:
                say(f"exam: {error}: the sites done before cannot be vouched for; a new digest "
                    "starts with this run")
        return cls(path, run, previous)

    def add(self, event: ExamEvent, events, observations) -> None:
        """Adds a published event (the newest of `events`) to the digest, and at a site_end
        the site's entry from `events` and `observations` (what the exam judged on)."""
        self.head = chained(self.head, event.record_sha256)
        self.run["events"] += 1
        self.run["sha256"] = self.head.hex()
        if event.event == "exam_start" and self.run["exam_start"] is None:
            self.run["exam_start"] = event.record_sha256.hex()
        if event.event == "site_end":
            self.data["sites"][str(event.site)] = site_digest(observations, events, event.site)

    def write(self) -> None:
        """Writes the digest whole (RecordingFailed if it cannot)."""
        try:
            write_atomically(self.path, json.dumps(self.data, indent=1, sort_keys=True) + "\n")
        except OSError as error:
            raise RecordingFailed(f"cannot write the exam's digest {self.path}: "
                                  f"{error.strerror or error}") from error


@dataclass
class DigestCheck:
    """A log's records recomputed against the exam's digest beside it."""

    file: Path
    status: str                      # "checked"; "none": no digest (an exam recorded before
    #                                  digests); "unreadable"
    every_site: list[str] = field(default_factory=list)   # why no site can be vouched for
    sites: dict[int, list[str]] = field(default_factory=dict)  # why these sites cannot be
    problems: list[str] = field(default_factory=list)     # what else differs from the digest
    missing_sites: list[int] = field(default_factory=list)  # in the digest, not in the log

    def to_dict(self) -> dict:
        return {"file": str(self.file), "status": self.status,
                "problems": [*self.every_site, *self.problems],
                "missing_sites": self.missing_sites}


def _site_finished(log: ExamLog, site: int) -> bool:
    mine = [e for e in log.events if e.site == site]
    return any(e.event == "site_end" and e.run == mine[-1].run for e in mine)


def check_digest(log: ExamLog, path: Path | None = None) -> DigestCheck:
    """Recomputes the digest of `log` and compares it with the one written beside it (or at
    `path`): each run's event chain over the records the digest counts (a killed exam's log
    holds more) and its exam_start, and each site's entry."""
    path = digest_path(log.path) if path is None else Path(path)
    if not path.exists():
        return DigestCheck(path, "none")
    try:
        digest = read_digest(path)
    except (OSError, ValueError) as error:
        return DigestCheck(path, "unreadable", every_site=[f"{error}"])
    check = DigestCheck(path, "checked")
    records: dict[int, list[bytes]] = {}
    for run, record in log.event_records:
        records.setdefault(run, []).append(record)
    covered: set[tuple[int, bytes]] = set()  # the event records the digest counts
    for key, entry in sorted(digest["runs"].items(), key=lambda item: int(item[0])):
        run, counted = int(key), entry["events"]
        logged = records.get(run, [])
        covered.update((run, record) for record in logged[:counted])
        head = CHAIN_START
        for record in logged[:counted]:
            head = chained(head, record)
        if len(logged) < counted:
            check.problems.append(f"run {run}: the log holds {len(logged)} of the {counted} "
                                  "exam events the digest counts")
        elif head.hex() != entry["sha256"]:
            check.problems.append(f"run {run}: its exam events differ from the digest")
        start = next((e for e in log.events if e.run == run and e.event == "exam_start"), None)
        if entry["exam_start"] is not None and (
                start is None or start.record_sha256.hex() != entry["exam_start"]):
            reason = f"run {run}'s exam_start (its settings) differs from the digest"
            (check.every_site if run == 0 else check.problems).append(reason)
    logged_sites = sorted({e.site for e in log.events if e.site >= 0})
    for site in logged_sites:
        entry = digest["sites"].get(str(site))
        if entry is None:  # unless the exam stopped during it after its digest's last write
            events = [e for e in log.events if e.site == site]
            if _site_finished(log, site) or any((e.run, e.record_sha256) in covered
                                                for e in events):
                check.sites[site] = ["the digest has no entry for this site"]
            continue
        actual = site_digest(log.observations, log.events, site)
        if actual != entry:
            check.sites[site] = [(
                f"its records differ from the exam's digest (digest: {entry['events']} events, "
                f"{entry['observations']} observations judged; log: {actual['events']}, "
                f"{actual['observations']})")]
    check.missing_sites = sorted(int(key) for key in digest["sites"]
                                 if int(key) not in logged_sites)
    return check


def us_frames(path: Path, indices: Iterable[int]) -> dict[int, UsFrame]:
    """The US frames of the log with these indices (one more pass over the log)."""
    wanted = set(indices)
    frames: dict[int, UsFrame] = {}
    for event in _events(Path(path)):
        if len(frames) == len(wanted):
            break
        if event.channel != CHANNELS.US_FRAME:
            continue
        frame, _ = decoded(_us_frame, event.data)
        if frame is not None and frame.index in wanted:
            frames[frame.index] = frame
    return frames
