"""The exam's own path (planning.exam_path.plan_exam_path, exam.exam.exam_path): a plan made for
the same patient under the exam's directory is reused, any other is planned anew, and a failed
plan stops the exam before it starts. run_planning (a controller run) is replaced here by a
stand-in that records its calls; the whole `robdvt plan` runs in tests/python/test_plan_lcm.py."""

from __future__ import annotations

import json
from pathlib import Path
from types import SimpleNamespace

import pytest

from robdvt.exam import exam
from robdvt.path.io import load_model, save_model
from robdvt.planning import exam_path
from robdvt.planning.fine_sweeps import FINE_MODEL_ID
from robdvt.planning.workflow import phantom_digest
from robdvt.runtime.controller_process import DEFAULT_PHANTOM
from robdvt.sim.oracle import oracle_path_model

OTHER_PHANTOM = Path(__file__).parent.parent / "data" / "phantoms" / "thrombus_near_start.yaml"


def write_plan(plan_dir: Path, phantom: Path, outcome: str = "completed") -> None:
    plan_dir.mkdir(parents=True, exist_ok=True)
    save_model(oracle_path_model(phantom, model_id=FINE_MODEL_ID), plan_dir / "fine.json")
    (plan_dir / "metrics.json").write_text(json.dumps({
        "outcome": outcome, "phantom_sha256": phantom_digest(phantom),
        "fault": None if outcome == "completed" else {"message": "controller refused path 102"}}))


@pytest.fixture
def planning(monkeypatch):
    """planning.calls: the PlanRequests run_planning was asked for; it writes a plan of the
    request's phantom with planning.outcome."""
    planning = SimpleNamespace(calls=[], outcome="completed")

    def run_planning(request, say=print):
        planning.calls.append(request)
        write_plan(request.out, request.phantom, planning.outcome)
        return json.loads((request.out / "metrics.json").read_text())

    monkeypatch.setattr(exam_path, "run_planning", run_planning)
    return planning


def test_a_plan_for_the_same_patient_is_reused(tmp_path, planning):
    write_plan(tmp_path / "plan", DEFAULT_PHANTOM)
    model, source = exam_path.plan_exam_path(DEFAULT_PHANTOM, tmp_path, say=lambda *a: None)
    assert not planning.calls
    assert model.path_length == pytest.approx(load_model(tmp_path / "plan" / "fine.json").path_length)
    assert source.startswith(exam_path.FINE_PATH_SOURCE) and "reused" in source


def test_a_plan_for_another_patient_or_a_failed_one_is_planned_anew(tmp_path, planning):
    write_plan(tmp_path / "plan", OTHER_PHANTOM)
    model, source = exam_path.plan_exam_path(DEFAULT_PHANTOM, tmp_path, say=lambda *a: None)
    assert [call.out for call in planning.calls] == [tmp_path / "plan"]
    assert planning.calls[0].phantom == DEFAULT_PHANTOM
    assert planning.calls[0].coarse and planning.calls[0].fine and not planning.calls[0].evaluate
    assert "reused" not in source and str(tmp_path / "plan" / "fine.json") in source
    assert model.path_length == pytest.approx(oracle_path_model(DEFAULT_PHANTOM).path_length)
    write_plan(tmp_path / "plan", DEFAULT_PHANTOM, outcome="refused")
    exam_path.plan_exam_path(DEFAULT_PHANTOM, tmp_path, say=lambda *a: None)
    assert len(planning.calls) == 2


def test_a_failed_plan_stops_the_exam_naming_why(tmp_path, planning):
    planning.outcome = "refused"
    with pytest.raises(exam_path.ExamPlanFailed, match="refused: controller refused path 102"):
        exam_path.plan_exam_path(DEFAULT_PHANTOM, tmp_path, say=lambda *a: None)
    with pytest.raises(exam.ExamFailed, match="planning the exam's path: refused"):
        exam.exam_path(DEFAULT_PHANTOM, None, tmp_path, say=lambda *a: None)


def test_a_given_path_file_is_used_as_it_is(tmp_path, planning):
    save_model(oracle_path_model(DEFAULT_PHANTOM, model_id=7), tmp_path / "given.json")
    model, source = exam.exam_path(DEFAULT_PHANTOM, tmp_path / "given.json", tmp_path)
    assert not planning.calls and model.id == 7 and source == f"file {tmp_path / 'given.json'}"
