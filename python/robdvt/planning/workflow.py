"""The planning workflows over LCM, with the real controller (in real time, its sensor thread on)
and `robdvt seg serve` beside it:

    survey_frame      MOVE the wrist camera to its survey pose over the arm, CAMERA_REQUEST, and
                      the answering CAMERA_RGBD frame
    recorded_sweep    publish a path, LAND at s = 0, SWEEP to s = 1, recording every US_FRAME
                      pose and every VESSEL_OBS acquired during the SWEEP, RETRACT
    planned_fine      sweep the coarse path; where the chain lost the vein or saw it far off the
                      image centre (fine.py, step 5), sweep a path re-centred over the vein
                      the chain gives, up to FineSettings.max_sweeps sweeps in all; the fine
                      path from the last sweep
    run_planning      `robdvt plan [coarse|fine]`: the stages asked for in one controller run,
                      then RETRACT; writes the paths, pictures and DIR/metrics.json

metrics.json's "outcome" is "completed", "bad_input" (a PlanningError: no arm, a sticker
missing, the vein lost; the path is never swept), "refused" (the controller refused a path) or
"faulted" (the controller faulted or retracted for safety); the command exits 0, 2, 3 and 3.
Its "planning_sweeps" lists each planning sweep (sweep_summary), also when one lost the vein.
"""

from __future__ import annotations

import hashlib
import json
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from robdvt_lcm import camera_request_t, rgbd_frame_t, us_frame_t, vessel_obs_t

from robdvt import _core
from robdvt.exam import phases
from robdvt.exam.sweep import failure_record
from robdvt.path.fit import fit_path
from robdvt.path.io import load_model, save_model
from robdvt.planning.coarse import CoarsePlan, CoarseSettings, PlanningError, plan_coarse
from robdvt.planning.fine import (
    ArmSurface,
    Centreline,
    FineSettings,
    Observations,
    largest_offset,
    lost_message,
    project_to_surface,
    recentred_centres,
    trace_centroids,
)
from robdvt.runtime.controller_process import REPO_ROOT, ControllerProcess
from robdvt.runtime.failures import EXIT_BAD_INPUT, EXIT_WORKFLOW_FAILED, ProcessEnded
from robdvt.runtime.lcm_client import (
    CommandRejected,
    ControllerClient,
    ControllerFault,
    PathRefused,
    WorkflowFailure,
)
from robdvt.runtime.processes import ChildProcess, set_niceness
from robdvt.runtime.sensors import RgbdFrame

URDF = REPO_ROOT / "models" / "panda" / "panda.urdf"
SURVEY_HEIGHT = 0.42          # m, camera above the arm's ridge (the camera_survey_configuration default)
CAMERA_TIMEOUT = 20.0         # s of wall clock for an answered CAMERA_REQUEST
CAMERA_RETRY = 3.0            # s before a request is re-sent (a 1.5 MB datagram train may drop)
SEG_READY_TIMEOUT = 120.0     # s for seg serve to load its model and answer a frame
OBSERVATION_LAG = 0.5         # s of wall clock to wait after a sweep for its last VESSEL_OBS
COARSE_MODEL_ID, FINE_MODEL_ID = 101, 102
RECENTRED_MODEL_ID = 110  # + 10 · (sweep − 1) + tilt attempt: the re-centred paths
EVALUATION_MODEL_ID = {"coarse": 201, "fine": 202}
TILT_SCALES = (1.0, 0.85, 0.7, 0.55)  # of the skin normal's tilt, tried in turn (publish_fine_path)
EXIT_CODES = {"completed": 0, "bad_input": EXIT_BAD_INPUT, "refused": EXIT_WORKFLOW_FAILED,
              "faulted": EXIT_WORKFLOW_FAILED}
# The controller's answers to the heartbeats of a command it never received (a datagram lost
# while the machine was overloaded) or after this process fell silent past the commander
# timeout: the command is sent again, at most COMMAND_SENDS times in all (see lapsed).
LOST_COMMAND = ("heartbeat for command", "which does not own the controller")
COMMAND_SENDS = 3
COMMANDER_SILENT = next(f.flag for f in _core.FAULTS if f.name == "commander_silent")


@dataclass(frozen=True)
class SweepSettings:
    force: float = 2.0   # N, the controller's least (contact_filter.f_high): the veins of the
                         # random phantoms that lost them stayed 77–94 % open (README)
    speed: float = 0.010  # m/s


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
    attempts: int = 1           # sweeps made (> 1: this process fell silent, see lapsed)


class SweepRecorder:
    """Keeps every US_FRAME pose and every VESSEL_OBS that arrives on the client's LCM."""

    def __init__(self, client: ControllerClient) -> None:
        self.frames: list[tuple[int, int, list, list, float, bool]] = []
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

    def _on_observation(self, channel: str, data: bytes) -> None:
        self.observations.append(vessel_obs_t.decode(data))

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


class SegServe(ChildProcess):
    """`robdvt seg serve` as a child process (in this process's network namespace); stop()
    returns its statistics summary."""

    def __init__(self) -> None:
        super().__init__([sys.executable, "-m", "robdvt.cli", "seg", "serve", "--quiet"],
                         "robdvt seg serve")

    def summary(self) -> dict:
        """The statistics seg serve printed when it stopped; WorkflowFailure if it did not."""
        self.stop()
        lines = [line for line in self.stdout_lines if line.startswith('{"seg_serve"')]
        if self.returncode != 0 or not lines:
            raise ProcessEnded(self.exit_problem() or "robdvt seg serve printed no summary")
        return json.loads(lines[-1])["seg_serve"]


def lapsed(client: ControllerClient, error: WorkflowFailure) -> bool:
    """`error` came from this process, not from the robot: the controller never received the
    command (LOST_COMMAND), or this process fell silent for longer than the commander timeout
    (a starved workflow on a busy machine: the ownership lapsed, and in contact the watchdog
    retracted the probe, fault commander_silent). In that case the controller is made ready for
    the command again: the watchdog's retract is waited for and acknowledged with HOLD."""
    client.handle(1.0)  # the watchdog's RETRACT follows a refused heartbeat
    silent = bool(client.status.fault_flags & COMMANDER_SILENT) or (
        isinstance(error, ControllerFault) and "commander_silent" in error.names)
    if not silent:
        return isinstance(error, CommandRejected) and any(text in str(error)
                                                          for text in LOST_COMMAND)
    client.wait_for(lambda c: c.status.mode != "RETRACT" or c.status.motion_done,
                    phases.PHASE_TIMEOUT, "the watchdog's retract to end")
    client.command_and_wait("HOLD", phases.PHASE_TIMEOUT)  # clears the fault flags
    return True


def resending(client: ControllerClient, action, *args, **kwargs):
    """action(*args, **kwargs) on `client`, done again (at most COMMAND_SENDS times in all) when
    it failed because of this process (lapsed); any other failure is raised as it is."""
    for send in range(1, COMMAND_SENDS + 1):
        try:
            return action(*args, **kwargs)
        except (CommandRejected, ControllerFault) as error:
            if send == COMMAND_SENDS or not lapsed(client, error):
                raise
            print(f"plan: {error}; sending it again", file=sys.stderr)
    raise AssertionError("unreachable")


def retract(client: ControllerClient) -> WorkflowFailure | None:
    """phases.retract, resent if lost; the failure if it failed."""
    try:
        return resending(client, _raising_retract, client)
    except WorkflowFailure as failure:
        return failure


def _raising_retract(client: ControllerClient) -> None:
    if (failure := phases.retract(client)) is not None:
        raise failure


def survey_frame(client: ControllerClient, phantom: _core.Phantom, request_id: int = 1) -> RgbdFrame:
    """MOVEs the camera to the survey pose, returns the frame answering a CAMERA_REQUEST, and
    MOVEs the probe back to where it was (from the survey configuration, with the camera 0.42 m
    up and the wrist turned, a LAND's transit to the arm ran joint 7 into its limit)."""
    q = _core.camera_survey_configuration(phantom, str(URDF), SURVEY_HEIGHT)
    position, orientation = _core.KdlModel(str(URDF)).pose(q)
    home = np.array(client.state.position), np.array(client.state.orientation)
    resending(client, client.command_and_wait, "MOVE", phases.PHASE_TIMEOUT, position=position,
              orientation=orientation)
    answers: list[rgbd_frame_t] = []

    def keep(channel: str, data: bytes) -> None:
        message = rgbd_frame_t.decode(data)
        if message.request_id == request_id:
            answers.append(message)

    subscription = client.lcm.subscribe(_core.channels.CAMERA_RGBD, keep)
    deadline = time.monotonic() + CAMERA_TIMEOUT
    try:
        while not answers:
            if time.monotonic() > deadline:
                raise TimeoutError(f"no CAMERA_RGBD frame answered CAMERA_REQUEST {request_id} "
                                   f"within {CAMERA_TIMEOUT:g} s")
            request = camera_request_t()
            request.utime = int(time.time() * 1e6)
            request.request_id = request_id
            client.lcm.publish(_core.channels.CAMERA_REQUEST, request.encode())
            try:
                client.wait_for(lambda c: bool(answers), CAMERA_RETRY, "CAMERA_RGBD answer")
            except TimeoutError:
                continue
    finally:
        client.lcm.unsubscribe(subscription)
    resending(client, client.command_and_wait, "MOVE", phases.PHASE_TIMEOUT, position=home[0],
              orientation=home[1])
    return RgbdFrame.from_lcm(answers[0])


def recorded_sweep(client: ControllerClient, recorder: SweepRecorder, model: _core.PathModel,
                   settings: SweepSettings) -> SweepRecord:
    """LAND at s = 0 and SWEEP to s = 1 of `model`, then RETRACT; the frames acquired during the
    SWEEP. Swept anew from s = 0 (at most COMMAND_SENDS times in all) when it failed because of
    this process (lapsed). The probe leaves the skin before the workflow computes on the frames
    (fits, plots: seconds without a command), not pressed on it meanwhile."""
    for attempt in range(1, COMMAND_SENDS + 1):
        try:
            lift_off(client)
            phases.path(client, model)
            phases.tare(client)  # in free space: the F/T bias drifts between contacts
            phases.land(client, 0.0, settings.force)
            start = client.state.utime
            phases.sweep(client, 1.0, settings.speed, settings.force)
            end = client.state.utime
            break
        except (CommandRejected, ControllerFault) as error:
            if attempt == COMMAND_SENDS or not lapsed(client, error):
                raise
            print(f"plan: {error}; sweeping path {model.id} again", file=sys.stderr)
    client.handle(OBSERVATION_LAG)
    if (failure := retract(client)) is not None:
        raise failure
    record = recorder.window(start, end)
    record.probe_flipped = bool(client.status.probe_flipped)
    record.duration_s = (end - start) * 1e-6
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


# ------------------------------------------------------------------------------------ planning
def coarse_model(plan: CoarsePlan) -> _core.PathModel:
    return fit_path(plan.points, plan.axes, source="coarse", model_id=COARSE_MODEL_ID)


def sweep_observations(record: SweepRecord, path: _core.PathModel) -> Observations:
    found = [o for o in record.observations if o.found]
    return Observations.on_path([o.frame_index for o in found], [o.centroid_px for o in found],
                                [o.centroid_b for o in found], path)


def fine_centreline(record: SweepRecord, swept: _core.PathModel, image_width: int,
                    settings: FineSettings, first_centroid_px: tuple[float, float] | None = None,
                    ) -> tuple[Centreline, Observations]:
    """(centre line with its lost stretches, all observations) of a sweep of `swept`."""
    observations = sweep_observations(record, swept)
    centreline = trace_centroids(observations, image_width, swept.path_length, settings,
                                 first_centroid_px)
    return centreline, observations


def centre_points(centreline: Centreline) -> np.ndarray:
    """The chained vein centres (K×3, B) in order along the swept path."""
    order = np.argsort(centreline.observations.along, kind="stable")
    return centreline.observations.centroid_b[order]


def projected_model(centres: np.ndarray, surface: ArmSurface, tilt_scale: float, source: str,
                    model_id: int) -> _core.PathModel:
    """A path over vein centres (K×3, in order): projected onto the arm surface (Eq. 10), fitted."""
    points, axes = project_to_surface(centres, surface, tilt_scale)
    return fit_path(points, axes, source=source, model_id=model_id)


def publish_projected(client: ControllerClient, centres: np.ndarray, surface: ArmSurface,
                      source: str, first_id: int, say=print,
                      ) -> tuple[_core.PathModel, float, list[str]]:
    """Publishes the path over `centres` (projected_model), perpendicular to the skin if the
    controller can follow it so, else with the probe tilt from vertical scaled down by
    TILT_SCALES in turn (the vein stays on the image's centre line: the skin point moves along
    with the axis), as ids first_id, first_id + 1, ... Returns (model, tilt scale, the refusals
    on the way); PathRefused if even the last is refused."""
    refusals = []
    lift_off(client)
    for attempt, scale in enumerate(TILT_SCALES):
        model = projected_model(centres, surface, scale, source, first_id + attempt)
        try:
            phases.path(client, model)
            return model, scale, refusals
        except PathRefused as refused:
            if "unreachable" not in str(refused) or attempt == len(TILT_SCALES) - 1:
                raise
            refusals.append(str(refused))
            say(f"plan: {source} path with tilt × {scale:g} refused as unreachable; "
                f"tilt × {TILT_SCALES[attempt + 1]:g}")
    raise AssertionError("unreachable")


@dataclass
class FinePlan:
    model: _core.PathModel
    tilt_scale: float
    refusals: list[str]
    swept: _core.PathModel       # the path of the last sweep, on which the centre line lies
    record: SweepRecord          # the last sweep
    observations: Observations
    centreline: Centreline


def sweep_summary(path: _core.PathModel, observations: Observations,
                  centreline: Centreline) -> dict:
    """One sweep's entry of metrics.json's planning_sweeps."""
    return {"path_id": int(path.id), "path_length_mm": path.path_length * 1e3,
            "vein_found": len(observations), "centres": len(centreline.observations),
            "bridged_gaps": len(centreline.gaps),
            "longest_bridged_mm": max(((hi - lo) * 1e3 for lo, hi in centreline.gaps),
                                      default=0.0),
            "lost_mm": [[lo * 1e3, hi * 1e3] for lo, hi in centreline.lost]}


def planned_fine(client: ControllerClient, recorder: SweepRecorder, coarse: _core.PathModel,
                 surface: ArmSurface, request: PlanRequest, records: dict, sweeps: list[dict],
                 say=print) -> FinePlan:
    """Sweeps the coarse path and chains the vein centres; while the chain has lost the vein or
    has a centre more than recentre_offset off the image's centre line (and fewer than
    max_sweeps sweeps were made), sweeps the path re-centred over the vein the chain gives
    (fine.recentred_centres) and chains that sweep's centres. The fine path comes
    from the last sweep; PlanningError naming the stretch if it still lost the vein. Each
    sweep's record goes into `records`, its sweep_summary onto `sweeps` (also when one fails)."""
    settings = request.fine_settings
    swept, first_centroid_px = coarse, request.first_centroid_px
    for number in range(1, settings.max_sweeps + 1):
        say(f"plan: sweep {number}: path {swept.id} at {request.sweep.force:g} N, "
            f"{request.sweep.speed * 1e3:g} mm/s with seg serve")
        record = recorded_sweep(client, recorder, swept, request.sweep)
        records["planning_sweep" if number == 1 else f"planning_sweep_{number}"] = record
        centreline, observations = fine_centreline(record, swept, recorder.geometry.width,
                                                   settings, first_centroid_px)
        offset = largest_offset(centreline, recorder.geometry)
        sweeps.append(sweep_summary(swept, observations, centreline) | {
            "largest_offset_mm": offset * 1e3})
        if number == settings.max_sweeps or not (centreline.lost
                                                  or offset > settings.recentre_offset):
            break
        lost = ", ".join(f"{lo * 1e3:.0f}–{hi * 1e3:.0f}" for lo, hi in centreline.lost)
        say(f"plan: sweep {number} " + (f"lost the vein over {lost} mm" if lost else
                                        f"saw the vein {offset * 1e3:.1f} mm off the image "
                                        "centre") + "; sweeping a re-centred path")
        swept, _, _ = publish_projected(
            client, recentred_centres(centreline, swept, settings.recentre_spacing), surface,
            "recentred", RECENTRED_MODEL_ID + 10 * number, say)
        first_centroid_px = None  # the manual pick was a pixel of the first sweep's frames
    if centreline.lost:
        path_name = "coarse path" if swept is coarse else f"re-centred path (sweep {len(sweeps)})"
        raise PlanningError(lost_message(*centreline.lost[0], swept.path_length,
                                         settings.max_gap, path_name))
    fine, tilt_scale, refusals = publish_projected(client, centre_points(centreline), surface,
                                                   "fine", FINE_MODEL_ID, say)
    return FinePlan(fine, tilt_scale, refusals, swept, record, observations, centreline)


def save_cloud(path: Path, plan: CoarsePlan, frame: RgbdFrame) -> None:
    np.savez_compressed(path, cloud=plan.segmentation.cloud, normals=plan.segmentation.normals,
                        T_B_C=frame.T_B_C, plane=plan.segmentation.plane)


def load_cloud(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(cloud N×3, normals N×3) of an arm_cloud.npz written by `robdvt plan coarse`."""
    if not Path(path).is_file():
        raise FileNotFoundError(f"{path}: arm point cloud not found (written by robdvt plan "
                                "coarse beside coarse.json; give it with --cloud)")
    with np.load(path) as data:
        for key in ("cloud", "normals"):
            if key not in data or data[key].ndim != 2 or data[key].shape[1] != 3:
                raise ValueError(f"{path}: field '{key}' must be an N×3 array")
        cloud, normals = data["cloud"], data["normals"]
    if len(cloud) != len(normals) or not len(cloud):
        raise ValueError(f"{path}: field 'normals' has {len(normals)} rows for {len(cloud)} points")
    if not (np.isfinite(cloud).all() and np.isfinite(normals).all()):
        raise ValueError(f"{path}: field 'cloud' or 'normals' is not finite")
    return cloud, normals


@dataclass
class PlanRequest:
    """What `robdvt plan` is asked to do (the command line's arguments)."""

    phantom: Path
    out: Path
    coarse: bool = True               # survey and coarse path (else from coarse_path + cloud_path)
    fine: bool = True
    evaluate: bool = False
    coarse_path: Path | None = None
    cloud_path: Path | None = None
    sweep: SweepSettings = field(default_factory=SweepSettings)
    first_centroid_px: tuple[float, float] | None = None
    coarse_settings: CoarseSettings = field(default_factory=CoarseSettings)
    fine_settings: FineSettings = field(default_factory=FineSettings)


def run_planning(request: PlanRequest, say=print) -> dict:
    """The stages of `request` in one controller run; writes and returns DIR/metrics.json."""
    from robdvt.exam.exam import WORKFLOW_NICENESS
    from robdvt.planning import evaluation, plots

    out = request.out
    out.mkdir(parents=True, exist_ok=True)
    phantom = _core.Phantom.from_file(str(request.phantom))
    metrics: dict = {"phantom": str(request.phantom),
                     "phantom_sha256": phantom_digest(request.phantom), "sweep": asdict(request.sweep),
                     "outcome": "completed", "fault": None}
    coarse: _core.PathModel | None = None
    cloud = normals = None
    if not request.coarse:
        coarse = load_model(request.coarse_path)
        cloud, normals = load_cloud(request.cloud_path or request.coarse_path.parent / "arm_cloud.npz")
    started = time.monotonic()
    timing: dict[str, float] = {}
    failure: BaseException | None = None
    records: dict[str, SweepRecord] = {}
    set_niceness(WORKFLOW_NICENESS)  # its loop before seg serve's work
    with ControllerProcess(request.phantom) as controller, SegServe() as seg:
        client = ControllerClient(keep_alive=True)
        client.watch(controller, seg)
        recorder = SweepRecorder(client)
        client.wait_for_controller(timeout=30.0)
        try:
            if request.coarse:
                stage = time.monotonic()
                say("plan: MOVE the camera to the survey pose, CAMERA_REQUEST")
                frame = survey_frame(client, phantom)
                plan = plan_coarse(frame, request.coarse_settings)
                coarse = coarse_model(plan)
                cloud, normals = plan.segmentation.cloud, plan.segmentation.normals
                save_model(coarse, out / "coarse.json")
                save_cloud(out / "arm_cloud.npz", plan, frame)
                phases.path(client, coarse)
                metrics["coarse"] = evaluation.coarse_metrics(plan, coarse, frame)
                plots.plot_coarse(frame, plan, coarse, out / "coarse.png")
                timing["coarse_s"] = time.monotonic() - stage
                say(f"plan: coarse path {coarse.path_length * 1e3:.1f} mm → {out}/coarse.json")
            if request.fine:
                stage = time.monotonic()
                wait_for_segmentation(client, recorder)
                surface = ArmSurface(cloud, normals, request.fine_settings)
                metrics["planning_sweeps"] = sweeps = []
                planned = planned_fine(client, recorder, coarse, surface, request, records,
                                       sweeps, say)
                fine = planned.model
                save_model(fine, out / "fine.json")
                if planned.swept is not coarse:
                    save_model(planned.swept, out / "recentred.json")
                metrics["fine"] = evaluation.fine_metrics(planned.record, planned.observations,
                                                          planned.centreline, fine)
                metrics["fine"].update(tilt_scale=planned.tilt_scale, refusals=planned.refusals)
                plots.plot_fine(cloud, coarse, fine, planned.observations, planned.centreline,
                                phantom, out / "fine.png", swept=planned.swept)
                timing["fine_s"] = time.monotonic() - stage
                say(f"plan: fine path from {len(planned.centreline.observations)} vein centres "
                    f"of {len(sweeps)} sweep(s) → {out}/fine.json")
            if request.evaluate:
                stage = time.monotonic()
                for name, model in (("coarse", coarse), ("fine", fine)):
                    say(f"plan: evaluation sweep of the {name} path")
                    records[name] = recorded_sweep(
                        client, recorder, renumbered(model, EVALUATION_MODEL_ID[name]),
                        request.sweep)
                timing["evaluate_s"] = time.monotonic() - stage
                metrics["evaluation_sweep_attempts"] = {name: records[name].attempts
                                                        for name in ("coarse", "fine")}
        except PlanningError as error:
            failure, metrics["outcome"] = error, "bad_input"
        except PathRefused as error:
            failure, metrics["outcome"] = error, "refused"
        except (WorkflowFailure, TimeoutError) as error:
            failure, metrics["outcome"] = error, "faulted"
        if failure is not None:
            say(f"plan: {metrics['outcome']}: {failure}")
        if (retract_failure := retract(client)) is not None:
            failure = failure or retract_failure
            metrics["outcome"] = "faulted"
            say(f"plan: {retract_failure}")
        seg_summary = seg.summary()
        summary = controller.stop()
        client.close()
    timing["total_s"] = time.monotonic() - started
    metrics["fault"] = _failure_record(failure)
    if coarse is not None:
        metrics.setdefault("path_to_vein", {})["coarse"] = evaluation.path_to_vein(coarse, phantom)
    if "fine" in metrics:
        metrics["path_to_vein"]["fine"] = evaluation.path_to_vein(fine, phantom)
    if request.evaluate and metrics["outcome"] == "completed":
        deviation, per_frame = evaluation.deviation_metrics(records, phantom)
        metrics.update(deviation)
        plots.plot_deviation(per_frame, deviation, out / "deviation.png")
        write_deviation_csv(per_frame, out / "deviation.csv")
    metrics["timing"] = timing
    metrics["controller"] = {key: summary[key] for key in ("tick_compute_us", "late_ticks",
                                                          "ticks", "realtime_factor")}
    metrics["seg_serve"] = seg_summary
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    return metrics


def _failure_record(failure: BaseException | None) -> dict | None:
    if isinstance(failure, WorkflowFailure) or failure is None:
        return failure_record(failure)
    return {"kind": type(failure).__name__, "message": str(failure)}


def write_deviation_csv(per_frame: dict, path: Path) -> None:
    """path,frame_index,truth_mm,unet_mm: the evaluation sweeps' deviations per frame."""
    with open(path, "w") as file:
        file.write("path,frame_index,truth_mm,unet_mm\n")
        for name, frames in per_frame.items():
            file.writelines(f"{name},{index},{truth:.4f},{unet:.4f}\n" for index, truth, unet in zip(frames["frame_index"], frames["truth_mm"],
                                          frames["unet_mm"]))


EXAM_PLAN_DIR = "plan"  # under the exam's --out: coarse.json, fine.json, their pictures, metrics
FINE_PATH_SOURCE = "planned: coarse path from the survey RGBD frame, fine path from its US sweep"


class ExamPlanFailed(WorkflowFailure):
    """The exam's own path could not be planned (the sensor data gave none, the controller
    refused it or faulted)."""


def phantom_digest(phantom: Path) -> str:
    """SHA-256 of the phantom's canonical YAML (the patient a plan was made for)."""
    return hashlib.sha256(_core.Phantom.from_file(str(phantom)).to_yaml().encode()).hexdigest()


def plan_exam_path(phantom: Path, out: Path, say=print) -> tuple[_core.PathModel, str]:
    """(path, where it came from) for `robdvt exam` without --path: the fine path of
    out/plan/fine.json if an earlier run planned it for this same patient (an exam started again
    in the same directory), else planned now — survey, coarse path, sweep beside seg serve, fine
    path (run_planning, its own controller run) — into out/plan/. ExamPlanFailed naming the
    outcome (bad_input, refused, faulted) and why when planning fails."""
    plan_dir = out / EXAM_PLAN_DIR
    digest = phantom_digest(phantom)
    metrics_file = plan_dir / "metrics.json"
    if (plan_dir / "fine.json").is_file() and metrics_file.is_file():
        metrics = json.loads(metrics_file.read_text())
        if metrics.get("outcome") == "completed" and metrics.get("phantom_sha256") == digest:
            say(f"exam: reusing the fine path planned in {plan_dir}")
            return load_model(plan_dir / "fine.json"), f"{FINE_PATH_SOURCE} ({plan_dir / 'fine.json'}, reused)"
    say(f"exam: planning the scan path into {plan_dir}")
    metrics = run_planning(PlanRequest(phantom=phantom, out=plan_dir), say)
    if metrics["outcome"] != "completed":
        raise ExamPlanFailed(f"planning the exam's path: {metrics['outcome']}: "
                             f"{metrics['fault']['message']} ({metrics_file})")
    return load_model(plan_dir / "fine.json"), f"{FINE_PATH_SOURCE} ({plan_dir / 'fine.json'})"
