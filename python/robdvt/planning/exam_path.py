"""The exam's own scan path: planned by `robdvt plan`'s stages into the exam's directory, or reused
from an earlier plan for the same patient there."""

from __future__ import annotations

import json
from pathlib import Path

from robdvt import _core
from robdvt.path.io import load_model
from robdvt.planning.workflow import PlanRequest, phantom_digest, run_planning
from robdvt.runtime.failures import WorkflowFailure

EXAM_PLAN_DIR = "plan"  # under the exam's --out: coarse.json, fine.json, their pictures, metrics
FINE_PATH_SOURCE = "planned: coarse path from the survey RGBD frame, fine path from its US sweep"


class ExamPlanFailed(WorkflowFailure):
    """The exam's own path could not be planned (the sensor data gave none, the controller
    refused it or faulted)."""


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
