"""`robdvt bench exam` is the exam study: its options make the study's spec, a study directory
already complete runs nothing, and its JSON is the study's summary; end to end (marked
process), two exams side by side each in its own network and a stopped benchmark that stops its
running exams and starts no more."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from robdvt.exam.verdict import COMPRESSIBLE, NON_COMPRESSIBLE
from robdvt.study.store import RESULTS_FILE, ResultStore

RUN_BENCH_KEYS = {"phantoms", "stream", "draws", "unreachable_draws", "settings", "site_veins",
                  "by_variant", "phantom_detection", "repeatability", "failed_exams", "exam",
                  "cpu_model", "per_phantom"}  # what `bench exam` always wrote


def bench_exam(*argv: str) -> list[str]:
    return [sys.executable, "-m", "robdvt.cli", "bench", "exam", *argv]


def exam_result(params: dict, thrombosed: bool) -> dict:
    """An exam's result as the study's task returns it: one site, one vein, judged right."""
    from robdvt.bench.exam import score_exam

    verdict = NON_COMPRESSIBLE if thrombosed else COMPRESSIBLE
    truth = {"artery_reported_as_vein": 0, "sites": [{"index": 0, "false_veins": [], "veins": [
        {"vein": "v1", "phantom_vein": "x", "thrombosed": thrombosed,
         "compliance": 0.0 if thrombosed else None, "coupled": 1.0, "partial": False}]}]}
    report = {"sites": [{"index": 0, "verdict": verdict, "reason": "r", "position_b": [0.5, 0, 0.1],
                         "placement_error_mm": 0.4,
                         "veins": [{"vein": "v1", "verdict": verdict, "reason": "r"}]}],
              "timing": {"robot_time_s": 12.0, "per_site_s": 12.0},
              "controller": {"late_ticks": 0, "ticks": 12000}}
    return {"name": params["name"], "k": params["k"], "phantom": f"random-{params['k']}",
            "variants": [], "mode": params["mode"], "style": params["style"],
            "noise_seed": params["noise_seed"], "pacing": params["pacing"],
            "planned": params["planned"], "failure": None, "exam_wall_s": 20.0,
            "cpu_model": "CPU X", **score_exam(truth, report)}


def test_bench_exam_is_the_exam_study_and_writes_its_summary(tmp_path, monkeypatch):
    from robdvt.cli import main
    from robdvt.study import runner
    from robdvt.study.benchmarks import spec_from_dict

    keep = tmp_path / "study"
    spec = spec_from_dict({"benchmark": "exam", "name": "bench-exam",
                           "phantoms": {"default": False, "random": 2},
                           "scenarios": {"mode": ["autonomous"]},
                           "settings": {"site_spacing": 0.02, "repeats": 1, "max_sites": None,
                                        "planned": True, "style": "expert", "keep_logs": True},
                           "pacing": "lockstep"}, "robdvt bench exam")
    tasks = runner.prepare(spec, keep)
    assert [t.key.split("/", 1)[1].rsplit("/", 1)[1] for t in tasks] == ["seed0", "seed1", "seed0"]
    assert all(t.params["planned"] and t.cpus == 1.0 for t in tasks)
    store = ResultStore(keep)
    for task in tasks:  # the first phantom thrombosed, the second healthy
        store.add({"key": task.key, "error": None,
                   "result": exam_result(task.params, task.params["name"] == tasks[0].params["name"])})
    monkeypatch.setattr(runner, "_start_ray", lambda *a, **k: pytest.fail("Ray started"))
    code = main(["bench", "exam", "--phantoms", "2", "--repeats", "1", "--site-spacing", "0.02",
                 "--planned", "--jobs", "2", "--keep", str(keep), "--json",
                 str(tmp_path / "bench.json")])
    assert code == 0
    summary = json.loads((tmp_path / "bench.json").read_text())
    assert RUN_BENCH_KEYS <= set(summary)
    assert summary["settings"]["planned"] and summary["settings"]["pacing"] == "lockstep"
    assert summary["settings"]["jobs"] == 2
    assert (summary["site_veins"]["tp"], summary["site_veins"]["tn"]) == (1, 1)
    assert summary["phantom_detection"]["sensitivity"] == 1.0
    assert summary["repeatability"]["phantoms"] == 1 and summary["failed_tasks"] == []
    assert (keep / "report.html").is_file()


def test_bench_exam_refuses_a_style_without_the_clinician(tmp_path, capsys):
    from robdvt.cli import main

    code = main(["bench", "exam", "--style", "novice", "--json", str(tmp_path / "b.json")])
    assert code == 2 and "--style is the simulated clinician's" in capsys.readouterr().err


@pytest.mark.process
def test_bench_exams_side_by_side_in_separate_networks_and_scores_the_repeat(tmp_path):
    # Two exams at once (the first bench phantom and its repeat with other sensor noise), each a
    # task in its own network namespace: on one LCM network their commanders would take each
    # other's controller and both would fail. Lockstep, the benchmark's default.
    keep = tmp_path / "study"
    run = subprocess.run(bench_exam("--phantoms", "1", "--repeats", "1", "--max-sites", "1",
                                    "--jobs", "2", "--keep", str(keep), "--json",
                                    str(tmp_path / "bench.json")),
                         capture_output=True, text=True, timeout=900, check=False)
    assert run.returncode == 0, run.stdout + run.stderr
    result = json.loads((tmp_path / "bench.json").read_text())
    assert result["failed_exams"] == 0 and result["failed_tasks"] == [], result["per_phantom"]
    (record,) = result["per_phantom"]
    (repeat,) = record["repeats"]
    assert record["sites"] == 1 and repeat["sites"] == 1, record
    assert repeat["position_difference_mm"]["max"] < 1.0, repeat
    assert repeat["verdict_agreement"] == 1.0, repeat
    assert result["settings"]["jobs"] == 2 and result["settings"]["pacing"] == "lockstep"
    records = [json.loads(line) for line in (keep / RESULTS_FILE).read_text().splitlines()]
    spans = []
    for stored in records:
        directory = keep / "tasks" / stored["key"].replace("/", "_")
        assert (directory / "exam" / "exam.lcmlog").is_file()
        assert (directory / "exam" / "truth.json").is_file()
        started = json.loads((directory / "attempts.jsonl").read_text().splitlines()[-1])["started"]
        spans.append((started, started + stored["wall_s"]))
    (a, b) = spans
    assert a[0] < b[1] and b[0] < a[1], spans  # side by side


def _processes_mentioning(text: str) -> list[str]:
    found = []
    for proc in Path("/proc").iterdir():
        try:
            cmdline = (proc / "cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if text in cmdline and proc.name.isdigit():
            found.append(cmdline)
    return found


@pytest.mark.process
def test_a_stopped_bench_stops_its_running_exams_and_starts_no_more(tmp_path):
    keep = tmp_path / "study"
    bench = subprocess.Popen(bench_exam("--phantoms", "4", "--repeats", "0", "--jobs", "2",
                                        "--max-sites", "1", "--keep", str(keep), "--json",
                                        str(tmp_path / "bench.json")),
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 180  # Ray's start-up: 10–30 s on a loaded machine
    while len([c for c in _processes_mentioning(str(keep)) if "robdvt.study.task_process" in c]) < 2:
        assert time.monotonic() < deadline and bench.poll() is None, "two exams never started"
        time.sleep(0.5)
    bench.send_signal(signal.SIGTERM)
    out, err = bench.communicate(timeout=180)
    assert bench.returncode == 143, out + err
    time.sleep(1.0)
    assert _processes_mentioning(str(keep)) == []  # the exams' controllers and seg serves too
    assert len(list((keep / "tasks").iterdir())) == 2, out + err  # no third exam started
    assert ResultStore(keep).records == {} and not (tmp_path / "bench.json").exists(), out + err
