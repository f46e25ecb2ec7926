"""`robdvt report` on small exam logs written here: two sites with known answers (a healthy vein
that closes, a thrombosed one that keeps 80 % of its lumen), and one site with two veins (one
closes, one keeps 40 %: partially compressible), rendered to report.json and a self-contained
report.html that Debian's headless chromium renders with every vein of every site on its arm
map; a log cut short and a file that is not a log; damaged records (NaN-filled, and the log
fuzzer: cut, flipped and zeroed records) are dropped and named, never a crash, and the sites they
belong to are not vouched for. The log is written with the exam's digest beside it
(exam.digest.json, kept by the same ExamDigest as LiveExam keeps it): a record that still decodes
but differs from what the exam judged on is detected and its site named."""

from __future__ import annotations

import json
import random
import shutil
import struct
import subprocess
import warnings
from pathlib import Path

import lcm
import numpy as np
import pytest
from PIL import Image
from robdvt_lcm import controller_status_t, exam_event_t, us_frame_t, vein_obs_t, vessel_obs_t

from robdvt import _core, cli
from robdvt.exam.compression import CompressionSettings, LiveExam, settings_record
from robdvt.exam.recording import (
    ExamDigest,
    cut_torn_tail,
    decode_event,
    decode_observation,
    digest_path,
    read_exam_log,
)
from robdvt.exam.report import build_report, report_of
from robdvt.path.io import encode_lcm
from robdvt.runtime.controller_process import DEFAULT_PHANTOM
from robdvt.sim.oracle import oracle_path_model

CHANNELS = _core.channels
REST, MAX = 1.5, 12.0        # N
REST_AREA = 20.0             # mm²


class LogWriter:
    """Writes an exam log as lcm-logger would and, with `run` (not None), the exam's digest
    beside it as LiveExam keeps it (its run `run`, continuing a digest already there)."""

    def __init__(self, path: Path, run: int | None = 0) -> None:
        self.log = lcm.EventLog(str(path), "w", overwrite=True)
        self.frame = 0
        self.digest = None if run is None else ExamDigest.continuing(digest_path(path), run)
        self.events, self.observations = [], []  # as the live exam holds them

    def write(self, channel: str, message, t: float) -> bytes:
        data = message.encode()
        self.log.write_event(int(t * 1e6), channel, data)
        return data

    def event(self, t, name, site=-1, s=0.0, f_d=0.0, detail=None):
        message = exam_event_t()
        message.utime, message.event, message.site = round(t * 1e6), name, site
        message.s, message.f_d, message.detail = s, f_d, json.dumps(detail or {})
        data = self.write(CHANNELS.EXAM_EVENT, message, t)
        self.events.append(decode_event(data))
        if self.digest is not None:
            self.digest.add(self.events[-1], self.events, self.observations)
            if name in LiveExam.DIGEST_WRITTEN_AT:
                self.digest.write()

    def observation(self, t, force, area, position, veins=None, nan_filled=False):
        """A US frame, its VESSEL_OBS and a status at t; `veins`: (column, area, position_b) of
        every vein (default: the target vein alone, in the old single-vein form); `nan_filled`:
        every double of the VESSEL_OBS NaN."""
        self.frame += 1
        frame = us_frame_t()
        geometry = _core.UltrasoundGeometry()  # the shipped segmenter's
        frame.utime, frame.index = int(t * 1e6), self.frame
        frame.width, frame.height = geometry.width, geometry.height
        frame.footprint, frame.depth = geometry.footprint, geometry.depth
        frame.position, frame.orientation = list(position), [0.0, 1.0, 0.0, 0.0]
        frame.force, frame.in_contact = force, True
        frame.image_size = geometry.width * geometry.height
        frame.image = bytes(np.full(frame.image_size, 90, dtype=np.uint8))
        self.write(CHANNELS.US_FRAME, frame, t)
        message = vessel_obs_t()
        message.utime, message.frame_index = int(t * 1e6), self.frame
        message.found = bool(area > 0)
        message.centroid_px, message.centroid_b = [20.0, 32.0], list(position)
        message.lumen_area_mm2, message.confidence = area, 0.9
        message.position, message.orientation = list(position), [0.0, 1.0, 0.0, 0.0]
        message.force, message.latency_ms, message.dropped = force, 5.0, 0
        message.lumen_state = "open" if area > 0 else "closed"
        message.state_probability = [0.0] * 4
        message.rate_divisor, message.cpu_share = 1, 0.3
        for column, vein_area, where in veins or []:
            vein = vein_obs_t()
            vein.utime = int(t * 1e6)
            vein.centroid_px, vein.centroid_b = [60.0, column], list(where)
            vein.area_mm2, vein.confidence = vein_area, 0.9
            vein.state = "open" if vein_area > 0 else "closed"
            vein.coupling, vein.artery_share, vein.pulsatility, vein.track = 1.0, 0.0, -1.0, 0
            message.veins.append(vein)
        message.vein_count = len(message.veins)
        if veins:
            message.artery_found = True
            message.artery_centroid_px, message.artery_centroid_b = [70.0, 130.0], list(position)
            message.column_coupled, message.column_count = [True] * 256, 256
            message.coupling_quality = 1.0
        if nan_filled:  # every double of the message NaN
            nan = float("nan")
            message.centroid_px, message.centroid_b = [nan] * 2, [nan] * 3
            message.lumen_area_mm2 = message.confidence = message.force = nan
            message.latency_ms = message.cpu_share = nan
            message.position, message.orientation = [nan] * 3, [nan] * 4
            message.state_probability = [nan] * 4
        data = self.write(CHANNELS.VESSEL_OBS, message, t)
        if not nan_filled:  # the live exam drops it as the report does
            self.observations.append(decode_observation(data))
        status = controller_status_t()
        status.utime, status.tick, status.mode, status.phase = int(t * 1e6), int(t * 1e3), \
            "SWEEP", "sweeping"
        status.controller, status.command_rejection, status.path_rejection = "proposed", "", ""
        status.f, status.f_d, status.tick_compute_us, status.late_ticks = force, force, 15.0, 0
        self.write(CHANNELS.CONTROLLER_STATUS, status, t)


def site(writer: LogWriter, index: int, s: float, t: float, residual: float,
         position, nan_filled_observation: bool = False, stop_before: str | None = None) -> float:
    """One site's events and observations from robot time t; the time after it. `stop_before`
    (an event): the exam was killed there."""
    writer.event(t, "site_start", index, s)
    writer.event(t + 0.5, "rest", index, s, REST)
    for k in range(8):
        writer.observation(t + 0.55 + 0.05 * k, REST, REST_AREA, position,
                           nan_filled=nan_filled_observation and k == 3)
    t_c = t + 1.0
    if stop_before == "compress":
        return t_c
    writer.event(t_c, "compress", index, s, MAX)
    forces = np.linspace(REST, MAX, 24)
    for k, force in enumerate(forces):
        area = REST_AREA * max(1.0 - force / 4.0, residual)
        writer.observation(t_c + 0.02 + 0.1 * k, float(force), area, position)
    t_r = t_c + 2.6
    writer.event(t_r, "release", index, s, REST)
    for k in range(6):
        writer.observation(t_r + 0.05 + 0.05 * k, REST, REST_AREA, position)
    writer.event(t_r + 0.5, "site_end", index, s)
    return t_r + 0.6


SITE_S = (0.3, 0.6)
SITE_RESIDUAL = (0.0, 0.8)   # of the rest area at the maximum force: healthy, thrombosed


def write_small_log(path: Path, nan_filled_site: int | None = None, run: int | None = 0,
                    sites: tuple[int, ...] = (0, 1), killed_in_site: int | None = None) -> Path:
    """The exam log of `sites` (with a digest of run `run`; None: none); `killed_in_site`: the
    exam was killed there before its compression."""
    writer = LogWriter(path, run)
    phantom = _core.Phantom.from_file(str(DEFAULT_PHANTOM))
    model = oracle_path_model(DEFAULT_PHANTOM, model_id=4)
    writer.event(0.0, "exam_start", detail={
        "phantom": "default", "phantom_yaml": phantom.to_yaml(), "mode": "autonomous",
        "site_spacing": 0.01, "compression": settings_record(CompressionSettings()), "sites": 2,
        "first_site": sites[0]})
    writer.log.write_event(0, CHANNELS.PATH_MODEL, encode_lcm(model, 0))
    writer.event(0.1, "path", detail={"model_id": 4, "source": "oracle", "path_length": 0.29})
    t = 1.0
    for index in sites:
        s = SITE_S[index]
        killed = killed_in_site == index
        t = site(writer, index, s, t, SITE_RESIDUAL[index],
                 np.asarray(model.position(s)).tolist(), nan_filled_site == index,
                 stop_before="compress" if killed else None)
        if killed:
            writer.log.close()
            return path
    writer.event(t, "exam_end", detail={"outcome": "completed", "failure": None,
                                        "wall_time_s": t})
    writer.log.close()
    return path


@pytest.fixture(scope="module")
def small_log(tmp_path_factory) -> Path:
    return write_small_log(tmp_path_factory.mktemp("exam") / "exam.lcmlog")


PAIRED_RIGHT_B = [0.51, 0.02, 0.05]


@pytest.fixture(scope="module")
def paired_log(tmp_path_factory) -> Path:
    """One site with two veins: v1 healthy (closes at 4 N), v2 keeping 40 % (partially
    compressible, ratio 0.6), the artery between them."""
    path = tmp_path_factory.mktemp("paired") / "exam.lcmlog"
    writer = LogWriter(path)
    phantom = _core.Phantom.from_file(str(DEFAULT_PHANTOM))
    model = oracle_path_model(DEFAULT_PHANTOM, model_id=4)
    writer.event(0.0, "exam_start", detail={
        "phantom": "paired", "phantom_yaml": phantom.to_yaml(), "mode": "autonomous",
        "site_spacing": 0.01, "compression": settings_record(CompressionSettings()), "sites": 1})
    writer.log.write_event(0, CHANNELS.PATH_MODEL, encode_lcm(model, 0))
    writer.event(0.1, "path", detail={"model_id": 4, "source": "oracle", "path_length": 0.29})
    position = np.asarray(model.position(0.4)).tolist()

    def both(left: float, right: float):
        return [(80.0, left, position), (180.0, right, PAIRED_RIGHT_B)]
    t = 1.0
    writer.event(t, "site_start", 0, 0.4)
    writer.event(t + 0.5, "rest", 0, 0.4, REST)
    for k in range(8):
        writer.observation(t + 0.55 + 0.05 * k, REST, REST_AREA, position, both(REST_AREA, 15.0))
    t_c = t + 1.0
    writer.event(t_c, "compress", 0, 0.4, MAX)
    for k, force in enumerate(np.linspace(REST, MAX, 24)):
        left = REST_AREA * max(1.0 - force / 4.0, 0.0)
        right = 15.0 * max(1.0 - force / 6.0, 0.4)
        writer.observation(t_c + 0.02 + 0.1 * k, float(force), left, position, both(left, right))
    t_r = t_c + 2.6
    writer.event(t_r, "release", 0, 0.4, REST)
    for k in range(6):
        writer.observation(t_r + 0.05 + 0.05 * k, REST, REST_AREA, position, both(REST_AREA, 15.0))
    writer.event(t_r + 0.5, "site_end", 0, 0.4)
    writer.event(t_r + 0.6, "exam_end", detail={"outcome": "completed", "failure": None,
                                                "wall_time_s": t_r})
    writer.log.close()
    return path


def test_report_from_the_log_has_the_known_verdicts(small_log, tmp_path):
    report = build_report(small_log, tmp_path)
    healthy, thrombosed = report["sites"]
    assert healthy["verdict"] == "compressible"
    assert healthy["closing_force_n"] == pytest.approx(REST + 5 * (MAX - REST) / 23)
    assert thrombosed["verdict"] == "non-compressible"
    assert thrombosed["compression_ratio"] == pytest.approx(0.2)
    assert report["summary"]["suspected_dvt"] is True
    assert report["summary"]["non_compressible_sites"] == [1]
    assert report["outcome"] == "completed"
    assert json.loads((tmp_path / "report.json").read_text()) == json.loads(json.dumps(report))


def test_report_html_is_self_contained_and_names_the_finding(small_log, tmp_path):
    build_report(small_log, tmp_path)
    page = (tmp_path / "report.html").read_text()
    assert "Suspected DVT: a vein did not compress fully at site 1 v1 (non-compressible, compression 0.20)" in page
    assert page.count("data:image/png;base64,") == 2 + 2  # ratios, force, one per site
    assert "<svg" in page and page.count('data-vein="site-') == 2
    assert "src=\"http" not in page and "src='http" not in page


def test_robdvt_report_command(small_log, tmp_path, capsys):
    assert cli.main(["report", str(small_log), "--out", str(tmp_path / "r")]) == 0
    assert "Suspected DVT" in capsys.readouterr().out


def test_log_cut_short_is_read_up_to_the_cut(small_log, tmp_path):
    data = small_log.read_bytes()
    cut = tmp_path / "cut.lcmlog"
    cut.write_bytes(data[: int(len(data) * 0.7)])
    with pytest.warns(UserWarning, match="cut short"):
        report = build_report(cut, tmp_path / "out")
    assert report["outcome"] == "stopped"
    assert report["sites"][-1]["verdict"] == "inconclusive"
    assert report["log"]["truncated"] is True


def test_file_that_is_not_a_log_is_named(tmp_path, capsys):
    junk = tmp_path / "junk.lcmlog"
    junk.write_bytes(bytes(range(256)) * 10)
    assert cli.main(["report", str(junk), "--out", str(tmp_path / "r")]) == 2
    assert f"{junk}: not an LCM log" in capsys.readouterr().err


def test_report_lists_every_vein_of_every_site(paired_log, tmp_path):
    report = build_report(paired_log, tmp_path)
    (site,) = report["sites"]
    assert [v["vein"] for v in site["veins"]] == ["v1", "v2"]
    left, right = site["veins"]
    assert left["verdict"] == "compressible" and right["verdict"] == "partially compressible"
    assert right["compression_ratio"] == pytest.approx(0.6)
    assert site["verdict"] == "partially compressible"  # the worst of its veins
    assert right["position_b"] == pytest.approx(PAIRED_RIGHT_B, abs=1e-9)
    assert report["summary"]["suspected_dvt"] and report["summary"]["partially_compressible_sites"] == [0]
    assert "site 0 v2 (partially compressible, compression 0.60)" in report["summary"]["text"]
    assert report["compression"]["max_force"] == MAX


def _chromium(url: str, profile: Path, *extra: str) -> subprocess.CompletedProcess:
    chromium = shutil.which("chromium")
    assert chromium is not None, "Debian's chromium is missing (Makefile APT_PACKAGES)"
    return subprocess.run([chromium, "--headless", "--no-sandbox", "--disable-gpu",
                           "--disable-background-networking", "--no-first-run",
                           "--disable-component-update", "--disable-sync",
                           f"--user-data-dir={profile}", "--enable-logging=stderr", "--v=0",
                           *extra, url], capture_output=True, text=True, timeout=120, check=False)


def _console_lines(stderr: str) -> list[str]:
    return [line for line in stderr.splitlines() if ":CONSOLE" in line]


@pytest.mark.process  # starts chromium
def test_report_html_renders_in_headless_chromium_with_every_vein_on_the_arm_map(paired_log, small_log,
                                                                                   tmp_path):
    # The console check can fail: a page that logs an error is caught.
    bad = tmp_path / "bad.html"
    bad.write_text("<!DOCTYPE html><html><body><script>console.error('boom')</script></body></html>")
    assert _console_lines(_chromium(bad.as_uri(), tmp_path / "profile-bad", "--dump-dom").stderr)
    for name, log in (("paired", paired_log), ("small", small_log)):
        out = tmp_path / name
        report = build_report(log, out)
        url = (out / "report.html").as_uri()
        dom = _chromium(url, tmp_path / f"profile-{name}", "--dump-dom")
        assert dom.returncode == 0, dom.stderr[-2000:]
        assert not _console_lines(dom.stderr), _console_lines(dom.stderr)
        for site in report["sites"]:
            for vein in site["veins"]:
                key = f"site-{site['index']}-{vein['vein']}"
                assert f'data-vein="{key}"' in dom.stdout, key   # on the arm map
                assert f"data-row=\"{key}\"" in dom.stdout, key   # in the table
        shot = tmp_path / f"{name}.png"
        rendered = _chromium(url, tmp_path / f"profile-{name}-shot", f"--screenshot={shot}",
                             "--window-size=1100,1600")
        assert rendered.returncode == 0 and shot.stat().st_size > 10_000, rendered.stderr[-2000:]
        pixels = np.asarray(Image.open(shot).convert("L"), dtype=float)
        assert pixels.std() > 10  # text, the map and figures, not a blank page


def test_a_nan_filled_observation_is_dropped_named_and_its_site_not_vouched_for(tmp_path):
    """Issue 20 finding 12: `robdvt report` died on a NaN-filled VESSEL_OBS."""
    log = write_small_log(tmp_path / "exam.lcmlog", nan_filled_site=1)
    with pytest.warns(UserWarning, match="1 records do not decode or are out of range"):
        report = build_report(log, tmp_path / "out")
    assert report["log"]["rejected_records"] == {CHANNELS.VESSEL_OBS: 1}
    assert "field 'force': expected finite numbers" in report["log"]["rejections"][0]["reason"]
    assert [s["vouched"] for s in report["sites"]] == [True, False]
    assert report["summary"]["unvouched_sites"] == [1]
    assert "site 1 were dropped" in report["summary"]["text"]
    # The other observations still give the known verdicts.
    assert [s["verdict"] for s in report["sites"]] == ["compressible", "non-compressible"]
    json.loads((tmp_path / "out" / "report.json").read_text(),
               parse_constant=lambda constant: pytest.fail(f"report.json holds {constant}"))


LCM_SYNC = 0xEDA1DA01


def log_records(data: bytes) -> list[tuple[str, int, int, int]]:
    """(channel, logger timestamp µs, payload offset, payload length) of every record of an LCM
    log (sync word, event number, timestamp, channel length, data length, channel, data)."""
    records, offset = [], 0
    while offset + 28 <= len(data):
        sync, _, stamp, channel_length, data_length = struct.unpack_from(">IqqII", data, offset)
        assert sync == LCM_SYNC
        start = offset + 28 + channel_length
        channel = data[offset + 28:start].decode()
        records.append((channel, stamp, start, data_length))
        offset = start + data_length
    return records


def report_or_named_refusal(path: Path) -> dict | None:
    """The report of a damaged log, or None when it is refused with a ValueError naming it;
    any other exception fails the test."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            report = report_of(read_exam_log(path))
        except ValueError as error:
            assert str(path) in str(error), error
            return None
    json.dumps(report, allow_nan=False)  # a report is valid JSON (no NaN)
    return report


def site_outcomes(report: dict) -> dict:
    """What a reader takes from each site of a report."""
    return {s["index"]: (s["verdict"], s["reason"], s["compression_ratio"], s["closing_force_n"],
                         s["max_force_n"]) for s in report["sites"]}


def test_log_fuzzer_cut_flipped_and_zeroed_records_never_crash_the_report_nor_change_it_silently(
        small_log, tmp_path, capsys):
    """Every mutant of the log (cut, 1–3 bits flipped anywhere, a whole record zeroed) gives a
    report (valid JSON) or a refusal naming the file, never a crash; and no site's outcome
    changes without that site being named as not vouched for (the exam's digest)."""
    data = small_log.read_bytes()
    records = log_records(data)
    site_of_time = {}  # logger µs → the site during which the record arrived
    current = None
    for channel, stamp, start, length in records:
        if channel == CHANNELS.EXAM_EVENT:
            message = exam_event_t.decode(data[start:start + length])
            if message.event == "site_start":
                current = message.site
        site_of_time[start] = current
    clean = site_outcomes(report_of(read_exam_log(small_log)))
    rng = random.Random(20)
    mutant = tmp_path / "mutant.lcmlog"
    digest_path(mutant).write_bytes(digest_path(small_log).read_bytes())
    counts = {kind: dict.fromkeys(("reports", "refused", "changed", "detected", "silent"), 0)
              for kind in ("cut", "flipped", "zeroed")}

    def tally(kind: str) -> dict | None:
        report = report_or_named_refusal(mutant)
        tallied = counts[kind]
        if report is None:
            tallied["refused"] += 1
            return None
        tallied["reports"] += 1
        outcomes = site_outcomes(report)
        changed = {i for i in clean.keys() | outcomes.keys() if clean.get(i) != outcomes.get(i)}
        tallied["changed"] += bool(changed)
        tallied["detected"] += not report["summary"]["vouched"]
        tallied["silent"] += bool(changed - set(report["summary"]["unvouched_sites"]))
        return report

    for cut in sorted(rng.sample(range(1, len(data)), 150)):
        mutant.write_bytes(data[:cut])
        tally("cut")
    for _ in range(200):
        damaged = bytearray(data)
        for offset in rng.sample(range(len(data)), rng.randint(1, 3)):
            damaged[offset] ^= 1 << rng.randrange(8)
        mutant.write_bytes(bytes(damaged))
        tally("flipped")
    for _ in range(100):  # bits flipped inside the records the verdicts are judged from
        channel, _, start, length = rng.choice([r for r in records if r[0] in (
            CHANNELS.EXAM_EVENT, CHANNELS.VESSEL_OBS)])
        damaged = bytearray(data)
        for offset in rng.sample(range(start, start + length), rng.randint(1, 3)):
            damaged[offset] ^= 1 << rng.randrange(8)
        mutant.write_bytes(bytes(damaged))
        tally("flipped")
    decoded_channels = {CHANNELS.EXAM_EVENT, CHANNELS.VESSEL_OBS, CHANNELS.CONTROLLER_STATUS}
    candidates = [r for r in records if r[0] in decoded_channels and site_of_time[r[2]] is not None]
    for channel, _, start, length in rng.sample(candidates, 100):
        damaged = bytearray(data)
        damaged[start:start + length] = bytes(length)
        mutant.write_bytes(bytes(damaged))
        report = tally("zeroed")
        if report is not None:  # the site of a zeroed record is never vouched for
            site = site_of_time[start]
            assert site in report["summary"]["unvouched_sites"], (channel, site, report["log"])
    with capsys.disabled():
        print(f"\nlog fuzzer (mutants of a 2-site log with its digest): {counts}")
    assert [counts[kind]["silent"] for kind in counts] == [0, 0, 0]
    assert counts["cut"]["detected"] == counts["cut"]["reports"]  # every cut loses exam_end
    assert counts["flipped"]["changed"] > 0 and counts["zeroed"]["reports"] > 0


def flipped_exam_event(log: Path, out: Path, event: str, site: int) -> Path:
    """The log with three bytes of the robot time of `site`'s `event` flipped (the record still
    decodes), written to `out` with the digest of the original beside it."""
    data = bytearray(log.read_bytes())
    for channel, _, start, length in log_records(bytes(data)):
        message = (exam_event_t.decode(bytes(data[start:start + length]))
                   if channel == CHANNELS.EXAM_EVENT else None)
        if message is not None and message.event == event and message.site == site:
            for offset in (13, 14, 15):  # the fingerprint (8 bytes), then utime's low bytes
                data[start + offset] ^= 0x5A
    out.write_bytes(bytes(data))
    digest_path(out).write_bytes(digest_path(log).read_bytes())
    return out


def test_three_flipped_bytes_in_an_exam_event_are_detected_and_the_site_named(small_log,
                                                                              tmp_path, capsys):
    """Issue 20 finding 13: three flipped bytes in one EXAM_EVENT turned site 0 from
    compressible to inconclusive, and `robdvt report` exited 0 without a warning."""
    mutant = flipped_exam_event(small_log, tmp_path / "exam.lcmlog", "compress", 0)
    assert cli.main(["report", str(mutant), "--out", str(tmp_path / "r")]) == 3
    captured = capsys.readouterr()
    assert "cannot vouch for site(s) [0]" in captured.err
    report = json.loads((tmp_path / "r" / "report.json").read_text())
    assert report["sites"][0]["verdict"] == "inconclusive"  # what the damaged record says
    assert [s["vouched"] for s in report["sites"]] == [False, True]
    assert "its records differ from the exam's digest" in report["sites"][0][
        "not_vouched_because"][0]
    assert report["summary"]["unvouched_sites"] == [0]
    assert "does not hold what the exam judged on at site 0" in report["summary"]["text"]
    assert report["log"]["digest"]["status"] == "checked"
    assert "not vouched for" in (tmp_path / "r" / "report.html").read_text()


def test_the_report_of_an_intact_log_with_its_digest_vouches_for_every_site(small_log, tmp_path,
                                                                            capsys):
    assert cli.main(["report", str(small_log), "--out", str(tmp_path / "r")]) == 0
    report = json.loads((tmp_path / "r" / "report.json").read_text())
    assert report["summary"]["vouched"] is True
    assert report["log"]["digest"] == {"file": str(digest_path(small_log)), "status": "checked",
                                       "problems": [], "missing_sites": []}
    assert "No digest" not in report["summary"]["text"]


def test_a_log_without_a_digest_says_so_and_does_not_fail(tmp_path, capsys):
    """An exam recorded before digests: its report is vouched for by decoding alone."""
    log = write_small_log(tmp_path / "exam.lcmlog", run=None)
    assert not digest_path(log).exists()
    assert cli.main(["report", str(log), "--out", str(tmp_path / "r")]) == 0
    assert "No digest: the log's records could not be checked" in capsys.readouterr().out
    report = json.loads((tmp_path / "r" / "report.json").read_text())
    assert report["log"]["digest"]["status"] == "none"
    assert [s["vouched"] for s in report["sites"]] == [True, True]


def test_an_unreadable_digest_vouches_for_no_site(small_log, tmp_path):
    log = tmp_path / "exam.lcmlog"
    log.write_bytes(small_log.read_bytes())
    digest = json.loads(digest_path(small_log).read_text())
    digest["sites"]["0"]["sha256"] = "not hex"
    digest_path(log).write_text(json.dumps(digest))
    report = report_of(read_exam_log(log))
    assert report["log"]["digest"]["status"] == "unreadable"
    assert "field 'sites.0.sha256': expected a SHA-256 in hex" in \
        report["log"]["digest"]["problems"][0]
    assert [s["vouched"] for s in report["sites"]] == [False, False]


def test_a_killed_exam_still_vouches_for_the_sites_it_finished(tmp_path):
    """The digest written at site 0's end vouches for it; site 1, stopped before its
    compression, is inconclusive and has nothing to vouch for; a flip in site 0 is still named."""
    log = write_small_log(tmp_path / "exam.lcmlog", killed_in_site=1)
    report = report_of(read_exam_log(log))
    assert [s["verdict"] for s in report["sites"]] == ["compressible", "inconclusive"]
    assert report["sites"][1]["reason"] == "the exam stopped during this site"
    assert report["summary"]["vouched"] is True, report["summary"]["text"]
    mutant = flipped_exam_event(log, tmp_path / "mutant.lcmlog", "rest", 0)
    report = report_of(read_exam_log(mutant))
    assert report["summary"]["unvouched_sites"] == [0]


def test_a_resumed_exam_continues_its_digest(tmp_path):
    """Run 0 killed in site 1, run 1 (resumed) tests site 1: the log is both runs, the digest
    continued by the second; every site is vouched for, and a flip in run 1's site 1 is named."""
    first = write_small_log(tmp_path / "exam.lcmlog", killed_in_site=1)
    run_0 = first.read_bytes()
    second = tmp_path / "run1" / "exam.lcmlog"
    second.parent.mkdir()
    digest_path(second).write_bytes(digest_path(first).read_bytes())
    write_small_log(second, run=1, sites=(1,))
    first.write_bytes(run_0 + second.read_bytes())  # as lcm-logger --append writes it
    digest_path(first).write_bytes(digest_path(second).read_bytes())
    report = report_of(read_exam_log(first))
    assert [r["outcome"] for r in report["timing"]["runs"]] == ["stopped", "completed"]
    assert [s["verdict"] for s in report["sites"]] == ["compressible", "non-compressible"]
    assert report["summary"]["vouched"] is True, report["summary"]["text"]
    assert sorted(json.loads(digest_path(first).read_text())["runs"]) == ["0", "1"]
    mutant = flipped_exam_event(first, tmp_path / "mutant.lcmlog", "compress", 1)
    report = report_of(read_exam_log(mutant))
    assert report["summary"]["unvouched_sites"] == [1]


def test_a_resumed_exam_without_the_earlier_digest_names_the_sites_it_cannot_vouch_for(tmp_path):
    first = write_small_log(tmp_path / "exam.lcmlog", run=None, killed_in_site=1)
    run_0 = first.read_bytes()
    second = write_small_log(tmp_path / "run1.lcmlog", run=1, sites=(1,))
    first.write_bytes(run_0 + second.read_bytes())
    digest_path(first).write_bytes(digest_path(second).read_bytes())
    report = report_of(read_exam_log(first))
    assert report["summary"]["unvouched_sites"] == [0]
    assert report["sites"][0]["not_vouched_because"] == ["the digest has no entry for this site"]


def test_a_torn_tail_is_cut_before_appending_so_the_appended_records_are_read(small_log,
                                                                           tmp_path):
    """Issue 20 finding 3: records a resumed exam appended after a part record were read as its
    rest, and lost."""
    data = small_log.read_bytes()
    torn = tmp_path / "torn.lcmlog"
    last_start = log_records(data)[-1][2]
    torn.write_bytes(data[:last_start + 3])  # the last record (exam_end) torn in its payload

    def append_exam_start(path: Path) -> None:  # as lcm-logger --append writes a record
        message = exam_event_t()
        message.utime, message.event, message.site, message.detail = 0, "exam_start", -1, "{}"
        data, channel = message.encode(), CHANNELS.EXAM_EVENT.encode()
        with open(path, "ab") as log:
            log.write(struct.pack(">IqqII", LCM_SYNC, 10**6, 10**9, len(channel), len(data))
                      + channel + data)

    def exam_starts(path: Path) -> int:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            return sum(e.event == "exam_start" for e in read_exam_log(path).events)

    appended_blindly = tmp_path / "blind.lcmlog"
    appended_blindly.write_bytes(torn.read_bytes())
    append_exam_start(appended_blindly)
    assert exam_starts(appended_blindly) == 1  # what a resume did: the new run's start is lost

    kept = cut_torn_tail(torn)
    assert kept is not None and kept.read_bytes() == data[len(torn.read_bytes()):last_start + 3]
    append_exam_start(torn)
    assert exam_starts(torn) == 2
    assert cut_torn_tail(torn) is None  # a log ending in a whole record is left as it is
