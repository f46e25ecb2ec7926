"""Every wait in every workflow ends on a dead child (issue 20.1): the controller — and, where the
workflow uses it, `seg serve` — SIGKILLed in each phase of `robdvt sweep`, `robdvt exam` and
`robdvt plan`, the kill sent when the workflow's own messages (CONTROLLER_STATUS, EXAM_EVENT)
show the phase (scenario tests/python/scenarios/workflow_killed.py). Each case: the workflow
exits 3 within EXIT_BOUND s of the kill, names the process that died (the failure it records
is that process's end, not a later timeout), leaves no process of its own running, and
keeps what it recorded (sweep: metrics.json and the trace; exam: a log that reads and the report
of the sites done; plan: metrics.json and the paths made before the kill)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from robdvt.exam.recording import read_exam_log
from robdvt.path.io import save_model
from robdvt.runtime.trace import load_trace
from robdvt.sim.oracle import oracle_path_model

pytestmark = pytest.mark.process  # real processes (controller, LCM): not in `make test-fast`

# s from the kill to the workflow's exit. What it is made of: the workflow names the dead
# process in the handle() that follows (≤ 0.05 s), then retracts — a RETRACT to a dead
# controller ends on the stalled robot clock (lcm_client.ROBOT_CLOCK_STALL, 5 s of polling) — and
# stops its other children (SIGINT; seg serve and lcm-logger exit in < 1 s); an exam then builds
# the report of the sites done from its log (its figures: about 5 s on a quiet machine). The
# rest is margin for a loaded one.
EXIT_BOUND = {"sweep": 15.0, "plan": 15.0, "exam-planned": 15.0, "exam": 30.0}
PHANTOM = Path(__file__).resolve().parents[2] / "models" / "phantoms" / "default.yaml"
DEAD = {"controller": "robdvt_controller killed by SIGKILL",
        "seg-serve": "robdvt seg serve killed by SIGKILL"}
PLAN_SPEED = ["--speed", "0.03"]  # planning sweeps at the scan-speed limit: the same waits, sooner

# (workflow, victim, trigger): the phase as CONTROLLER_STATUS or EXAM_EVENT shows it.
CASES = {
    "sweep-tare": ("sweep", "controller", "mode=TARE"),
    "sweep-transit": ("sweep", "controller", "mode=LAND,phase=transit"),
    "sweep-land": ("sweep", "controller", "mode=LAND,phase=landing"),
    "sweep-sweeping": ("sweep", "controller", "mode=SWEEP,s_min=0.1"),
    "sweep-retract": ("sweep", "controller", "mode=RETRACT"),
    "exam-plan-survey": ("exam-planned", "controller", "mode=MOVE"),
    "exam-transit": ("exam", "controller", "mode=LAND,phase=transit"),
    "exam-land": ("exam", "controller", "mode=LAND,phase=landing"),
    "exam-rest": ("exam", "controller", "event=rest"),
    "exam-compression": ("exam", "controller", "event=compress"),
    "exam-release": ("exam", "controller", "event=release"),
    "exam-retract": ("exam", "controller", "mode=RETRACT"),
    "exam-rest-seg": ("exam", "seg-serve", "event=rest"),
    "exam-compression-seg": ("exam", "seg-serve", "event=compress"),
    "exam-release-seg": ("exam", "seg-serve", "event=release"),
    "plan-survey": ("plan", "controller", "mode=MOVE"),
    "plan-coarse-sweep": ("plan", "controller", "mode=SWEEP,path_min=101,s_min=0.1"),
    "plan-fine": ("plan", "controller", "mode=SWEEP,path_min=110,s_min=0.1"),
    "plan-survey-seg": ("plan", "seg-serve", "mode=MOVE"),
    "plan-coarse-sweep-seg": ("plan", "seg-serve", "mode=SWEEP,path_min=101,s_min=0.1"),
    "plan-fine-seg": ("plan", "seg-serve", "mode=SWEEP,path_min=110,s_min=0.1"),
}


def in_real_time(workflow: str, victim: str) -> bool:
    """Whether the case runs in real time (marker realtime); the others run as fast as the CPUs
    allow, as the waits are tested, not real time. `robdvt sweep` runs its controller --fast; an
    exam whose controller is killed runs --lockstep (the lockstep gate dies with the controller:
    the wait ends on the watched process, the retract that follows on the stalled robot clock, as
    in real time). In real time: an exam whose seg serve is killed (in lockstep the live
    controller holds robot time for the dead segmenter's answer, up to its participant_timeout,
    5 s, so the retract that follows would end on the stalled robot clock with the probe still
    pressed, not what a user's real-time run does), and `robdvt plan` (in lockstep it was seen
    to stall on its own after the survey: docs/known-gaps.md)."""
    return workflow == "plan" or (workflow != "sweep" and victim == "seg-serve")


def workflow_argv(workflow: str, out: Path, victim: str) -> list[str]:
    pacing = [] if in_real_time(workflow, victim) else ["--lockstep"]
    if workflow == "sweep":
        return ["sweep", "--out", str(out)]
    if workflow == "plan":
        return ["plan", "--out", str(out), *PLAN_SPEED, *pacing]
    if workflow == "exam-planned":
        return ["exam", "--out", str(out), "--max-sites", "1", *pacing]
    path = out.parent / "oracle.json"  # a one-site exam along the oracle path
    save_model(oracle_path_model(PHANTOM, model_id=1), path)
    return ["exam", "--phantom", str(PHANTOM), "--path", str(path), "--out", str(out),
            "--max-sites", "1", *pacing]


def check_what_was_recorded(workflow: str, out: Path, victim: str) -> None:
    if workflow == "sweep":
        metrics = json.loads((out / "metrics.json").read_text())
        assert metrics["outcome"] == "faulted", metrics["fault"]
        assert metrics["fault"]["kind"] == "ProcessEnded", metrics["fault"]
        assert DEAD[victim] in metrics["fault"]["message"]
        load_trace(out / "trace.csv")
    elif workflow == "plan" or workflow == "exam-planned":
        plan_dir = out / "plan" if workflow == "exam-planned" else out
        metrics = json.loads((plan_dir / "metrics.json").read_text())
        assert metrics["outcome"] == "faulted", metrics["fault"]
        assert metrics["fault"]["kind"] == "ProcessEnded", metrics["fault"]
        assert DEAD[victim] in metrics["fault"]["message"]
        if "planning_sweeps" in metrics:  # the survey was done: its coarse path was kept
            assert (plan_dir / "coarse.json").is_file()
    else:
        log = read_exam_log(out / "exam.lcmlog")
        assert log.first("exam_start") is not None
        report = json.loads((out / "report.json").read_text())
        assert report["outcome"] == "stopped", report["summary"]
        assert DEAD[victim] in json.dumps(report), "the report says why the exam stopped"


# `make test` runs one case per workflow × killed process (the phase where that process's death
# ends the longest wait: the sweep, the force ramp, the coarse path's sweep); the whole matrix,
# every phase, is `make test-faults` (marker fault_matrix).
REPRESENTATIVE = ("sweep-sweeping", "exam-plan-survey", "exam-compression", "exam-compression-seg",
                  "plan-coarse-sweep", "plan-coarse-sweep-seg")
assert set(REPRESENTATIVE) <= set(CASES), "a representative case that is not in CASES"


@pytest.mark.filterwarnings("ignore:.*the last row is cut short")
@pytest.mark.parametrize("case", [
    pytest.param(case, marks=[
        *(() if case in REPRESENTATIVE else (pytest.mark.fault_matrix,)),
        *((pytest.mark.realtime,) if in_real_time(*CASES[case][:2]) else ())])
    for case in CASES])
def test_a_workflow_whose_process_is_killed_in_a_phase_stops_at_once(case, tmp_path, run_scenario):
    workflow, victim, trigger = CASES[case]
    out = tmp_path / "run"
    result = run_scenario("workflow_killed", str(tmp_path / "scenario"), victim, trigger, "--",
                          *workflow_argv(workflow, out, victim), timeout=600.0)
    context = json.dumps({k: result[k] for k in ("killed", "phases", "stderr", "stdout_tail")},
                         indent=1)
    assert result["killed"] is not None, f"the phase {trigger} was never seen: {context}"
    assert not result["hung"], f"still running {result['exit_after_kill_s']:.0f} s after the kill: {context}"
    assert result["returncode"] == 3, context
    assert result["exit_after_kill_s"] <= EXIT_BOUND[workflow], context
    first_failure = result["stderr"].strip().splitlines()
    assert any(DEAD[victim] in line for line in first_failure), context
    assert result["left_running"] == [], context
    print(f"{case}: exit {result['returncode']} {result['exit_after_kill_s']:.2f} s after the kill "
          f"({result['killed']['at_s']:.1f} s in)")
    check_what_was_recorded(workflow, out, victim)
