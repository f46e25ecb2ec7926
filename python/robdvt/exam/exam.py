"""`robdvt exam`: the DVT compression exam end to end, recorded, with a report.

Starts the LCM logger (DIR/exam.lcmlog: every channel), the controller (real time, simulated
sensors on) and `seg serve`, plans the scan path, then tests a compression–release site every
`site_spacing` along it (exam/compression.py), retracts, and builds DIR/report.json and
DIR/report.html from the log alone (exam/report.py) — checking that the log's verdicts equal
the ones the exam reached live and that the report vouches for every site (the log holds what
the exam judged on: its digest, DIR/exam.digest.json, matches). Exits 0 when every site was tested, 3
when the exam could not finish (the report then covers the sites done and says why it stopped).
"""

from __future__ import annotations

import argparse
import shlex
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from robdvt import _core
from robdvt.exam.assisted import assisted_test
from robdvt.exam.compression import CompressionSettings, LiveExam, compression_test, settings_record
from robdvt.exam.recording import (
    ExamDigest,
    ExamLogger,
    RecordingFailed,
    cut_torn_tail,
    digest_path,
    read_exam_log,
)
from robdvt.exam.report import build_report
from robdvt.exam.sites import site_parameters
from robdvt.exam.verdict import SiteVerdict
from robdvt.path.io import load_model
from robdvt.runtime import phases
from robdvt.runtime.controller_process import ControllerProcess, pace_by_arguments, run_pacing
from robdvt.runtime.failures import Terminated, WorkflowFailure
from robdvt.runtime.lcm_client import ControllerClient
from robdvt.runtime.netns import enter_network
from robdvt.runtime.processes import WORKFLOW_NICENESS, set_niceness, stopped
from robdvt.runtime.recovery import lapse_name, repeat_after_lapse, retract
from robdvt.runtime.seg_serve import SegServe
from robdvt.sim.motion import controller_arguments

SEGMENTER_READY_TIMEOUT = 60.0  # s for seg serve to load its model and answer a frame


@dataclass
class ExamSettings:
    mode: str = "autonomous"
    style: str = "expert"                # the simulated clinician's (assisted mode)
    site_spacing: float = 0.010          # m of arc length between sites
    max_sites: int | None = None         # test only the first N sites (short exams in tests)
    compression: CompressionSettings = field(default_factory=CompressionSettings)


class ExamFailed(WorkflowFailure):
    """The exam could not finish (the report covers the sites done)."""


def _interruption(signal_exception: BaseException) -> str:
    return ("interrupted (SIGINT)" if isinstance(signal_exception, KeyboardInterrupt)
            else "terminated (SIGTERM)")


def _wait_for_segmenter(live: LiveExam) -> None:
    client = live.client
    client.wait_for(lambda c: bool(live.observations), SEGMENTER_READY_TIMEOUT,
                    "seg serve's first VESSEL_OBS")


def exam_path(phantom: Path, path_file: Path | None, out: Path,
              say=print) -> tuple[_core.PathModel, str]:
    """The path to examine along and where it came from: the file given, else the system's own
    plan (coarse from the survey RGBD frame, fine from its ultrasound sweep) under out/plan/."""
    if path_file is not None:
        return load_model(path_file), f"file {path_file}"
    from robdvt.planning.exam_path import ExamPlanFailed, plan_exam_path

    try:
        return plan_exam_path(phantom, out, say)
    except ExamPlanFailed as error:
        raise ExamFailed(str(error)) from error


def _site_test(live: LiveExam, index: int, s: float, plan: ExamPlan, first: bool) -> SiteVerdict:
    """The site's test in the exam's mode: the robot by itself, or the simulated clinician on
    the virtual fixture."""
    compression = plan.settings.compression
    if plan.settings.mode == "assisted":
        return assisted_test(live, index, s, compression, plan.model, plan.settings.style)
    return compression_test(live, index, s, compression, first=first)


def _test_site(live: LiveExam, index: int, s: float, plan: ExamPlan, say,
               first: bool) -> SiteVerdict:
    """_site_test, tried again from its landing after a commander lapse (runtime/recovery.py:
    the controller stopped listening to this starved or stopped process), each lapse a `retry`
    event in the log; any other failure ends the exam."""
    def on_lapse(attempt: int, error: BaseException) -> None:
        say(f"exam: site {index}: the controller stopped listening to this process ({error}); "
            "landing again")
        live.publish("retry", index, s, detail={"after": str(error), "lapse": lapse_name(error),
                                                "attempt": attempt + 1})

    return repeat_after_lapse(
        live.client, lambda attempt: _site_test(live, index, s, plan, first=first or attempt > 1),
        on_lapse)


@dataclass
class ExamPlan:
    """What an exam run examines: the patient, the path, the sites, and where it starts."""

    phantom: Path                # the spec file the controller loads
    phantom_yaml: str
    model: _core.PathModel
    source: str                  # where the path came from
    sites: np.ndarray            # s of every site of the exam
    settings: ExamSettings
    first_site: int = 0          # > 0: a resumed exam
    resumed_from: int = 0        # sites completed before this run
    run: int = 0                 # this run's index in the log (runs before it: resumed)


def new_plan(phantom: Path, settings: ExamSettings, path_file: Path | None, out: Path,
             say=print) -> ExamPlan:
    model, source = exam_path(phantom, path_file, out, say)
    sites = site_parameters(model.path_length, settings.site_spacing)
    if settings.max_sites is not None:
        sites = sites[:settings.max_sites]
    return ExamPlan(phantom, _core.Phantom.from_file(str(phantom)).to_yaml(), model, source,
                    sites, settings)


def resumed_plan(out: Path) -> ExamPlan:
    """The exam recorded in out/exam.lcmlog, to be continued after its last completed site on the
    same patient (its YAML from the log, written to out/phantom.yaml), path and settings."""
    log = read_exam_log(out / "exam.lcmlog")
    start, path_event = log.first("exam_start"), log.first("path")
    if path_event is None:
        raise ValueError(f"{out / 'exam.lcmlog'}: the exam stopped before its path was "
                         "published: start it again instead of resuming")
    detail = start.detail
    compression = CompressionSettings(**detail["compression"])
    settings = ExamSettings(mode=detail["mode"], style=detail.get("style", "expert"),
                            site_spacing=detail["site_spacing"], compression=compression)
    model = log.path_models[path_event.detail["model_id"]]
    sites = site_parameters(model.path_length, settings.site_spacing)[:detail["sites"]]
    done = sorted({e.site for e in log.events if e.event == "site_end"})
    first = done[-1] + 1 if done else 0
    if first >= len(sites):
        raise ValueError(f"{out / 'exam.lcmlog'}: every one of its {len(sites)} sites is done: "
                         "nothing to resume")
    phantom = out / "phantom.yaml"
    phantom.write_text(detail["phantom_yaml"])
    return ExamPlan(phantom, detail["phantom_yaml"], model, path_event.detail["source"], sites,
                    settings, first_site=first, resumed_from=len(done),
                    run=max(e.run for e in log.events) + 1)


def resume_command(out: Path) -> str:
    """The command line that continues the exam recorded in `out` (what a stopped exam prints),
    in this run's pacing."""
    lockstep = " --lockstep" if run_pacing() == "lockstep" else ""
    return f"robdvt exam --resume --out {shlex.quote(str(out))}{lockstep}"


def run_exam(phantom: Path, out: Path, settings: ExamSettings, path_file: Path | None = None,
             say=print, resume: bool = False, motion: Path | None = None) -> dict:
    """Runs the exam (or, with `resume`, continues the one in `out`); returns the report (also
    in out/report.json and out/report.html). `motion`: the patient moves by this scenario
    during the exam's sites (its times: the exam controller's robot time, the clock of
    exam.lcmlog; the planning before them sees a still patient)."""
    out.mkdir(parents=True, exist_ok=True)
    plan = resumed_plan(out) if resume else new_plan(phantom, settings, path_file, out, say)
    log_path = out / "exam.lcmlog"
    if resume and (torn := cut_torn_tail(log_path)) is not None:
        say(f"exam: {log_path} ended in a part record ({torn.stat().st_size} bytes, kept in "
            f"{torn}): cut back to its last whole record before appending")
    sites, compression = plan.sites, plan.settings.compression
    live_verdicts: dict[int, SiteVerdict] = {}
    failure: WorkflowFailure | None = None
    interrupted: BaseException | None = None  # SIGINT or SIGTERM during the sites
    started = time.monotonic()
    set_niceness(WORKFLOW_NICENESS)
    with ExamLogger(log_path, append=resume) as logger, ControllerProcess(plan.phantom, extra=controller_arguments(motion)) as controller, \
            SegServe() as segmenter:
        client = ControllerClient(keep_alive=True)
        client.watch(logger, controller, segmenter)
        live = LiveExam(client, ExamDigest.continuing(digest_path(log_path), plan.run, say))
        client.wait_for_controller(timeout=30.0)
        _wait_for_segmenter(live)
        live.publish("exam_start", detail={
            "phantom": str(plan.phantom), "phantom_yaml": plan.phantom_yaml,
            "mode": plan.settings.mode, "style": plan.settings.style,
            "site_spacing": plan.settings.site_spacing,
            "compression": settings_record(compression), "sites": len(sites),
            "first_site": plan.first_site})
        phases.path(client, plan.model)
        live.publish("path", detail={"model_id": plan.model.id, "source": plan.source,
                                     "path_length": plan.model.path_length})
        say(f"exam: {len(sites)} sites every {plan.settings.site_spacing * 1e3:g} mm along "
            f"{plan.model.path_length * 1e3:.0f} mm of path ({plan.source})"
            + (f"; resuming at site {plan.first_site}" if resume else ""))
        try:
            for index in range(plan.first_site, len(sites)):
                s = float(sites[index])
                verdict = _test_site(live, index, s, plan, say, first=index == plan.first_site)
                live_verdicts[index] = verdict
                say(f"exam: site {index} ({index + 1} of {len(sites)}, s = {s:.3f}): {verdict.verdict}: "
                    f"{verdict.reason}")
        except WorkflowFailure as error:
            failure = error
            say(f"exam: stopped at site {plan.first_site + len(live_verdicts)}: {error}")
        except (KeyboardInterrupt, Terminated) as signal_exception:
            # A second signal during what follows ends the command at once (the children stop).
            interrupted = signal_exception
            failure = ExamFailed(_interruption(signal_exception))
            say(f"exam: {failure} at site {plan.first_site + len(live_verdicts)}: retracting")
        if (retract_failure := retract(client)) is not None:
            failure = failure or retract_failure
        try:
            live.publish("exam_end", detail={
                "outcome": "completed" if failure is None else "stopped",
                "failure": None if failure is None else str(failure),
                "wall_time_s": time.monotonic() - started})
        except RecordingFailed as error:
            failure = failure or error
        try:
            client.handle(0.5)  # the logger flushes every 100 ms
        except WorkflowFailure as error:  # a child that died meanwhile
            failure = failure or error
        client.close()
        segmenter.stop()
        _, controller_ended = stopped(controller.stop)  # a dead one: its end, the log kept
        failure = failure or controller_ended
    try:
        report = build_report(log_path, out)
    except OSError as error:
        raise ExamFailed(f"cannot write the report into {out}: {error.strerror or error}; the "
                         f"exam {'stopped: ' + str(failure) if failure else 'finished'} and "
                         f"{log_path} keeps what was recorded") from error
    rebuilt = {site["index"]: site["verdict"] for site in report["sites"]}
    differing = [i for i, v in live_verdicts.items() if rebuilt.get(i) != v.verdict]
    if differing:
        raise ExamFailed(f"the verdicts rebuilt from {log_path} differ from the live ones at "
                         f"sites {differing}: the log lost observations")
    if report["summary"]["unvouched_sites"]:
        unvouched = ExamFailed(f"the report rebuilt from {log_path} cannot vouch for sites "
                               f"{report['summary']['unvouched_sites']}: "
                               f"{report['summary']['text']}")
        if failure is None:
            raise unvouched
        say(f"exam: {unvouched}")
    if failure is not None:
        done = plan.resumed_from + len(live_verdicts)
        message = (f"exam stopped after {done} of {len(sites)} sites: {failure} (report of the "
                   f"sites done: {out / 'report.html'}; `{resume_command(out)}` continues)")
        if interrupted is not None:
            say(message)
            raise interrupted
        raise ExamFailed(message)
    return report


def run_command(args: argparse.Namespace) -> int:
    """The command line's entry (robdvt.exam.commands registers the arguments)."""
    if args.resume and args.path is not None:
        raise ValueError("--resume continues along the path of the recorded exam: drop --path")
    compression = CompressionSettings(max_force=args.max_force)
    compression.validate()
    if args.style != "expert" and args.mode != "assisted":
        raise ValueError("--style is the simulated clinician's: only with --mode assisted")
    settings = ExamSettings(mode=args.mode, style=args.style, site_spacing=args.site_spacing,
                            max_sites=args.max_sites, compression=compression)
    pace_by_arguments(args)
    enter_network(owns_run=True)
    report = run_exam(args.phantom, args.out, settings, args.path, resume=args.resume,
                      motion=args.motion)
    summary = report["summary"]
    print(f"exam: {summary['text']}")
    print(f"exam: wrote {args.out}/report.html, report.json, exam.lcmlog")
    return 0
