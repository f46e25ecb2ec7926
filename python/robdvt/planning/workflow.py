"""`robdvt plan`: the planning stages in one run of the real controller (in real time, its
sensor thread on) with `robdvt seg serve` beside it:

    survey      MOVE the wrist camera over the arm, one RGBD frame (planning/survey.py)
    coarse      the arm's skeleton path between the stickers (planning/coarse.py)
    fine        sweep the coarse path beside seg serve, re-centred sweeps where needed, the path
                over the vein's centre line (planning/fine_sweeps.py)
    evaluate    sweep each path once more and measure the vein's offset from the image centre

run_planning writes the paths, pictures and DIR/metrics.json. Its "outcome" is "completed",
"bad_input" (a PlanningError: no arm, a sticker missing, the vein lost; the path is never swept),
"refused" (the controller refused a path) or "faulted" (the controller faulted or retracted for
safety); the command exits 0, 2, 3 and 3. "planning_sweeps" lists each planning sweep
(fine_sweeps.sweep_summary), also when one lost the vein.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

from robdvt import _core
from robdvt.path.fit import fit_path
from robdvt.path.io import load_model, save_model
from robdvt.planning.coarse import CoarsePlan, CoarseSettings, PlanningError, plan_coarse
from robdvt.planning.fine import ArmSurface, FineSettings
from robdvt.planning.fine_sweeps import planned_fine
from robdvt.planning.recorded_sweep import (
    SweepRecord,
    SweepRecorder,
    recorded_sweep,
    renumbered,
    wait_for_segmentation,
)
from robdvt.planning.survey import load_cloud, save_cloud, survey_frame
from robdvt.runtime import phases
from robdvt.runtime.controller_process import ControllerProcess
from robdvt.runtime.failures import (
    EXIT_BAD_INPUT,
    EXIT_WORKFLOW_FAILED,
    WorkflowFailure,
    failure_record,
)
from robdvt.runtime.lcm_client import ControllerClient, PathRefused
from robdvt.runtime.phases import SweepSettings
from robdvt.runtime.processes import WORKFLOW_NICENESS, set_niceness, stopped
from robdvt.runtime.recovery import retract
from robdvt.runtime.seg_serve import SegServe
from robdvt.sim.motion import controller_arguments

COARSE_MODEL_ID = 101
EVALUATION_MODEL_ID = {"coarse": 201, "fine": 202}
# m/s, at most, of the evaluation sweeps (a measurement, not planning time): at 25 mm/s the
# first sweep of a default phantom's fine path tripped the controller's probe_speed (a measured
# 50 mm/s in contact), never at 10 mm/s.
EVALUATION_SPEED = 0.010
EXIT_CODES = {"completed": 0, "bad_input": EXIT_BAD_INPUT, "refused": EXIT_WORKFLOW_FAILED,
              "faulted": EXIT_WORKFLOW_FAILED}
# The planning sweeps (the defaults of commands.py's --force, --speed): the controller's least
# contact force (contact_filter.f_high; the veins of random phantoms that were lost at higher
# forces stayed 77–94 % open), at 25 mm/s: a frame every 0.8 mm at 30 Hz, five or more in the
# chain's ±3 mm support window (planning/fine.py) even with seg serve dropping a third of them
# under load (at 30 mm/s, the scan-speed limit, it dropped two thirds on a loaded machine).
PLANNING_SWEEP = SweepSettings(force=2.0, speed=0.025)


def coarse_model(plan: CoarsePlan) -> _core.PathModel:
    return fit_path(plan.points, plan.axes, source="coarse", model_id=COARSE_MODEL_ID)


def phantom_digest(phantom: Path) -> str:
    """SHA-256 of the phantom's canonical YAML (the patient a plan was made for)."""
    return hashlib.sha256(_core.Phantom.from_file(str(phantom)).to_yaml().encode()).hexdigest()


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
    sweep: SweepSettings = PLANNING_SWEEP
    first_centroid_px: tuple[float, float] | None = None
    coarse_settings: CoarseSettings = field(default_factory=CoarseSettings)
    fine_settings: FineSettings = field(default_factory=FineSettings)
    motion: Path | None = None        # the patient moves by this scenario (sim/motion.py)


def run_planning(request: PlanRequest, say=print) -> dict:
    """The stages of `request` in one controller run; writes and returns DIR/metrics.json."""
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
    robot: dict[str, float] = {}  # s of robot time per stage (ROBOT_STATE utime)
    failure: BaseException | None = None
    records: dict[str, SweepRecord] = {}
    set_niceness(WORKFLOW_NICENESS)  # its loop before seg serve's work
    with ControllerProcess(request.phantom, extra=controller_arguments(request.motion)) as controller, \
            SegServe() as seg:
        client = ControllerClient(keep_alive=True)
        client.watch(controller, seg)
        recorder = SweepRecorder(client)
        client.wait_for_controller(timeout=30.0)
        planning_start = client.robot_time
        try:
            if request.coarse:
                stage, robot_stage = time.monotonic(), client.robot_time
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
                robot["coarse_s"] = client.robot_time - robot_stage
                say(f"plan: coarse path {coarse.path_length * 1e3:.1f} mm → {out}/coarse.json")
            if request.fine:
                stage, robot_stage = time.monotonic(), client.robot_time
                wait_for_segmentation(client, recorder)
                surface = ArmSurface(cloud, normals, request.fine_settings)
                metrics["planning_sweeps"] = sweeps = []
                planned = planned_fine(client, recorder, coarse, surface, request.sweep,
                                       request.fine_settings, request.first_centroid_px, records,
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
                robot["fine_s"] = client.robot_time - robot_stage
                robot["planning_s"] = client.robot_time - planning_start
                say(f"plan: fine path from {len(planned.centreline.observations)} vein centres "
                    f"of {len(sweeps)} sweep(s) → {out}/fine.json")
            if request.evaluate:
                stage, robot_stage = time.monotonic(), client.robot_time
                for name, model in (("coarse", coarse), ("fine", fine)):
                    say(f"plan: evaluation sweep of the {name} path")
                    records[name] = recorded_sweep(
                        client, recorder, renumbered(model, EVALUATION_MODEL_ID[name]),
                        replace(request.sweep, speed=min(request.sweep.speed, EVALUATION_SPEED)))
                timing["evaluate_s"] = time.monotonic() - stage
                robot["evaluate_s"] = client.robot_time - robot_stage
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
        client.close()
        seg_summary, seg_ended = stopped(seg.summary)
        summary, controller_ended = stopped(controller.stop)
        if (ended := seg_ended or controller_ended) is not None and failure is None:
            failure, metrics["outcome"] = ended, "faulted"
    timing["total_s"] = time.monotonic() - started
    metrics["fault"] = failure_record(failure)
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
    metrics["robot_time"] = robot
    metrics["controller"] = None if summary is None else {
        key: summary[key] for key in ("tick_compute_us", "late_ticks", "ticks", "realtime_factor")}
    metrics["seg_serve"] = seg_summary
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    return metrics


def write_deviation_csv(per_frame: dict, path: Path) -> None:
    """path,frame_index,truth_mm,unet_mm: the evaluation sweeps' deviations per frame."""
    with open(path, "w") as file:
        file.write("path,frame_index,truth_mm,unet_mm\n")
        for name, frames in per_frame.items():
            file.writelines(f"{name},{index},{truth:.4f},{unet:.4f}\n" for index, truth, unet in zip(frames["frame_index"], frames["truth_mm"],
                                          frames["unet_mm"]))
