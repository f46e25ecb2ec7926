"""Studies (robdvt.study): Wilson intervals against published values, the store's resume and
de-duplication, spec errors, and a two-task controller study end to end on local Ray."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from robdvt.bench.stats import wilson_interval
from robdvt.study.benchmarks import spec_from_dict
from robdvt.study.spec import SpecError
from robdvt.study.store import RESULTS_FILE, ResultStore

pytestmark = pytest.mark.process  # real processes (controller, LCM): not in `make test-fast`


@pytest.mark.parametrize(("successes", "trials", "low", "high"), [
    # Newcombe, Statistics in Medicine 17:857 (1998), Table I, method 3 (Wilson score).
    (81, 263, 0.2553, 0.3662),
    (15, 148, 0.0624, 0.1605),
    (0, 20, 0.0000, 0.1611),
    (1, 29, 0.0061, 0.1718),
    # 29 of 29 thrombosed sites found: the lower bound a 100-phantom study has to beat.
    (29, 29, 0.8830, 1.0),
])
def test_wilson_interval_matches_published_values(successes, trials, low, high):
    interval = wilson_interval(successes, trials)
    assert interval["estimate"] == pytest.approx(successes / trials)
    assert interval["low"] == pytest.approx(low, abs=5e-5)
    assert interval["high"] == pytest.approx(high, abs=5e-5)


def test_wilson_interval_without_trials_and_bad_counts():
    assert wilson_interval(0, 0)["low"] is None
    with pytest.raises(ValueError, match="successes ≤ trials"):
        wilson_interval(3, 2)


def test_store_resumes_drops_a_torn_line_and_never_counts_a_key_twice(tmp_path):
    store = ResultStore(tmp_path)
    assert store.add({"key": "a", "result": {"x": 1}})
    assert store.add({"key": "b", "result": {"x": 2}})
    assert not store.add({"key": "a", "result": {"x": 99}})  # a task that ran twice
    path = tmp_path / RESULTS_FILE
    # A record written again by another session, and a kill in the middle of a write.
    with open(path, "a") as file:
        file.write(json.dumps({"key": "b", "result": {"x": 3}}) + "\n")
        file.write('{"key": "c", "resu')
    again = ResultStore(tmp_path)
    assert sorted(again.records) == ["a", "b"]
    assert again.records["a"]["result"] == {"x": 1} and again.records["b"]["result"] == {"x": 2}
    assert (again.duplicates, again.torn_lines) == (1, 1)
    assert path.read_text().endswith("\n")  # truncated to its last whole line
    assert again.add({"key": "c", "result": {"x": 4}})
    assert sorted(ResultStore(tmp_path).records) == ["a", "b", "c"]


def test_store_refuses_a_corrupt_line_that_is_not_the_last(tmp_path):
    (tmp_path / RESULTS_FILE).write_text('{"key": "a"}\nnot json\n{"key": "b"}\n')
    with pytest.raises(ValueError, match=r"results.jsonl: line 2"):
        ResultStore(tmp_path)


@pytest.mark.parametrize(("data", "message"), [
    ({"benchmark": "exam", "phantom": {}}, "unknown key.*phantom"),
    ({"benchmark": "nope"}, "'benchmark': expected controllers"),
    ({"benchmark": "exam", "phantoms": {"random": -1}}, "'random': expected an integer ≥ 0"),
    ({"benchmark": "exam", "scenarios": {"mode": ["dancing"]}}, "scenarios.mode.*dancing"),
    ({"benchmark": "controllers", "controllers": ["pid"]}, "unknown controller 'pid'"),
    ({"benchmark": "controllers", "grid": {"force": [7.0]}}, "grid.force.*7.0"),
    ({"benchmark": "exam", "pacing": "warp"}, "'pacing': expected lockstep"),
])
def test_spec_errors_name_the_file_and_key(data, message):
    with pytest.raises(SpecError, match=message) as error:
        spec_from_dict(data, "my-study.yaml")
    assert "my-study.yaml" in str(error.value)


def _study(*args: str, timeout: float = 300.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "robdvt.cli", "study", *args, "--quiet"]
                          if args[0] == "run" else
                          [sys.executable, "-m", "robdvt.cli", "study", *args],
                          capture_output=True, text=True, timeout=timeout, check=False)


def test_two_task_controller_study_on_local_ray_runs_once_and_reports(tmp_path: Path):
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump({
        "benchmark": "controllers", "name": "two-task",
        "phantoms": {"default": True, "random": 0}, "sensor_seeds": 2,
        "controllers": ["proposed"], "grid": {"force": [6.0], "speed": [0.03]},
        "settings": {"extras": False}}))
    out = tmp_path / "study"
    first = _study("run", str(spec), "--out", str(out), "--workers", "2")
    assert first.returncode == 0, first.stdout + first.stderr
    records = [json.loads(line) for line in (out / RESULTS_FILE).read_text().splitlines()]
    assert sorted(r["key"] for r in records) == [
        "default/proposed_6N_30mms_seed0", "default/proposed_6N_30mms_seed1"]
    assert all(r["error"] is None for r in records), records
    results = [r["result"] for r in records]
    assert all(r["outcome"] == "completed" for r in results), results
    # Each run in its own process and namespace, paced --fast: the tracking figures are real.
    assert all(0 < r["sweep"]["force_error_max_n"] < 0.6 for r in results)
    report = json.loads((out / "report.json").read_text())
    assert (report["tasks"], report["finished"], report["failed_tasks"]) == (2, 2, 0)
    cell = next(c for c in report["summary"]["cells"]
                if c["controller"] == "proposed" and c["f_d"] == 6.0 and c["v"] == 0.03)
    assert cell["runs"] == 2 and cell["all"]["force_error_max_n"]["n"] == 2
    page = (out / "report.html").read_text()
    assert "data:image/png;base64," in page and "<table>" in page
    session = json.loads((out / "sessions.jsonl").read_text().splitlines()[0])
    assert session["ran"] == 2 and session["nodes"] == 1 and session["ray_start_s"] > 0

    again = _study("run", str(spec), "--out", str(out))
    assert again.returncode == 0, again.stdout + again.stderr
    assert "2 done before, 0 to run" in again.stdout
    assert len((out / RESULTS_FILE).read_text().splitlines()) == 2  # never run again

    other = tmp_path / "other.yaml"
    other.write_text(spec.read_text().replace("sensor_seeds: 2", "sensor_seeds: 1"))
    refused = _study("run", str(other), "--out", str(out))
    assert refused.returncode == 2 and "holds a study of another spec" in refused.stderr


def test_an_exam_study_scores_every_vein_against_the_truth_by_variant(tmp_path: Path):
    """The exam study on one random phantom, one site, lockstep: its task scores site × vein as
    `robdvt bench exam` does (before: the task died on bench.exam.site_truth, gone with the
    per-vein verdicts)."""
    spec = tmp_path / "spec.yaml"
    spec.write_text(yaml.safe_dump({
        "benchmark": "exam", "name": "one-exam", "phantoms": {"default": False, "random": 1},
        "scenarios": {"mode": ["autonomous"]}, "settings": {"max_sites": 1},
        "pacing": "lockstep"}))
    out = tmp_path / "study"
    run = _study("run", str(spec), "--out", str(out), "--workers", "1", timeout=600)
    assert run.returncode == 0, run.stdout + run.stderr
    (record,) = [json.loads(line) for line in (out / RESULTS_FILE).read_text().splitlines()]
    assert record["error"] is None, record
    result = record["result"]
    assert result["failure"] is None and len(result["sites"]) == 1, result
    judged = sum(result["counts"].get(k, 0) for k in ("tp", "fn", "tn", "fp", "inconclusive"))
    assert judged == len(result["sites"][0]["veins"]) >= 1, result
    summary = json.loads((out / "report.json").read_text())["summary"]
    assert summary["site_veins"]["judged"] == judged
    assert set(summary["by_variant"]) == set(result["variants"] or ["none"])
