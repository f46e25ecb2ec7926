"""The controller benchmark's statistics on records with known answers: paired differences to
the proposed law and the target cell's verdict (the statistics themselves: test_bench_stats.py)."""

from __future__ import annotations

import json
from dataclasses import asdict

import numpy as np
import pytest
from scipy import stats

from robdvt import _core
from robdvt.bench import controllers
from robdvt.bench.controllers import (
    CONTROLLERS,
    FORCES,
    SPEEDS,
    paired_differences,
    target_distribution,
)


def record(label, force, speed, phantom, seed, error, *, outcome="completed", overshoot=0.1,
           settling=0.3, law=controllers.DEFAULT_LANDING_LAW):
    return {"run": {"label": label, "force": force, "speed": speed, "phantom": phantom,
                    "seed": seed, "landing_law": law},
            "outcome": outcome, "fault": None if outcome == "completed" else {"message": "x"},
            "sweep": None if outcome != "completed" else
            {"true_force_error_mean_n": error, "force_error_mean_n": error,
             "force_error_max_n": 5 * error, "true_force_error_max_n": 5 * error},
            "landing": {"overshoot_n": overshoot, "settling_time_s": settling,
                        "true_overshoot_n": overshoot}}


def test_paired_differences_find_a_constant_offset_and_ignore_noise():
    rng = np.random.default_rng(3)
    records = []
    for phantom in ("default", "a", "b"):
        for seed in range(4):
            base = {(f, v): rng.uniform(0.02, 0.2) for f in FORCES for v in SPEEDS}
            for label, _, _ in CONTROLLERS:
                for (force, speed), value in base.items():
                    # "constrained" is 0.05 N worse everywhere; the others differ by noise only.
                    offset = {"proposed": 0.0, "constrained": 0.05}.get(label, rng.normal(0.0, 1e-4))
                    records.append(record(label, force, speed, phantom, seed, value + offset))
    comparisons = paired_differences(records, "true_force_error_mean_n", seeds=4)
    assert len(comparisons) == 4 * 9
    constrained = [c for c in comparisons if c["baseline"] == "constrained"]
    assert all(c["significant"] and c["difference"]["mean"] == pytest.approx(0.05)
               for c in constrained)
    assert all(c["difference"]["n"] == 12 for c in comparisons)
    others = [c for c in comparisons if c["baseline"] != "constrained"]
    # Noise of 1e-4 N over 12 pairs: at α = 0.05 after Holm, practically never significant.
    assert sum(c["significant"] for c in others) == 0


def test_identical_nonzero_differences_are_significant():
    records = [record("proposed", 3.0, 0.005, "default", s, 0.1) for s in range(3)]
    records += [record("constrained", 3.0, 0.005, "default", s, 0.2) for s in range(3)]
    comparison = next(c for c in paired_differences(records, "true_force_error_mean_n", seeds=3)
                      if c["baseline"] == "constrained" and c["f_d"] == 3.0 and c["v"] == 0.005)
    assert comparison["p"] == 0.0 and comparison["significant"]


def test_paired_differences_pair_by_phantom_and_seed_and_skip_faulted_runs():
    records = [record("proposed", 6.0, 0.015, "default", s, 0.1) for s in range(3)]
    records += [record("impedance", 6.0, 0.015, "default", 0, 0.3),
                record("impedance", 6.0, 0.015, "default", 1, 0.5),
                record("impedance", 6.0, 0.015, "default", 2, 0.0, outcome="faulted")]
    comparison = next(c for c in paired_differences(records, "true_force_error_mean_n", seeds=3)
                      if c["baseline"] == "impedance" and c["f_d"] == 6.0 and c["v"] == 0.015)
    assert comparison["difference"]["n"] == 2
    assert comparison["difference"]["mean"] == pytest.approx(0.3)
    assert comparison["p"] == pytest.approx(stats.ttest_1samp([0.2, 0.4], 0.0).pvalue)


def test_target_cell_verdict_uses_every_seed():
    label, force, speed = controllers.TARGET
    records = [record(label, force, speed, "default", seed, 0.1, overshoot=0.2,
                      settling=0.30 + 0.02 * seed) for seed in range(4)]
    verdict = target_distribution(records)
    assert [s["seed"] for s in verdict["per_seed"]] == [0, 1, 2, 3]
    assert verdict["limits"]["force_error_max_n"]["met_by_every_seed"]  # 0.5 ≤ 0.6
    settling = verdict["limits"]["settling_time_s"]
    assert not settling["met_by_every_seed"]  # 0.36 s > 0.35 s for seed 3
    assert settling["max"] == pytest.approx(0.36) and settling["median"] == pytest.approx(0.33)


def test_sensor_seeds_are_phantom_variants_that_differ_in_noise_seed_only(tmp_path):
    phantoms = [("default", controllers.DEFAULT_PHANTOM)]
    runs = controllers.grid_runs(phantoms, seeds=2, directory=tmp_path)
    # The grid, the target cell's other seeds and the paper's landing: every force at
    # LANDING_SPEED with 2 seeds, the target force with all TARGET_SEEDS.
    paper = [r for r in runs if r.landing_law == "paper"]
    assert len(runs) == (len(CONTROLLERS) * len(FORCES) * len(SPEEDS) * 2 + controllers.TARGET_SEEDS - 2
                         + len(paper))
    assert len(paper) == 2 * (len(FORCES) - 1) + controllers.TARGET_SEEDS
    assert all(r.label == "proposed" and r.speed == controllers.LANDING_SPEED for r in paper)
    assert len({r.key() for r in runs}) == len(runs)
    base = _core.load_phantom_spec(str(controllers.DEFAULT_PHANTOM))
    files = {}
    for run in runs:
        spec = _core.load_phantom_spec(run.phantom_path)
        assert spec["sensors"].pop("noise_seed") == controllers.NOISE_SEED_BASE + run.seed
        base["sensors"].pop("noise_seed", None)
        assert spec == base  # the same patient, plant and sensors but for the noise stream
        files.setdefault(run.seed, set()).add(run.phantom_path)
    assert sorted(files) == list(range(controllers.TARGET_SEEDS))
    assert all(len(paths) == 1 for paths in files.values())  # one file per seed, shared by cells


def test_landing_laws_are_compared_over_the_runs_both_completed_or_faulted():
    records = []
    for seed in range(3):
        records.append(record("proposed", 6.0, 0.015, "default", seed, 0.1, settling=0.15 + 0.01 * seed))
        records.append(record("proposed", 6.0, 0.015, "default", seed, 0.1, settling=0.40 + 0.01 * seed,
                              law="paper", outcome="faulted" if seed == 2 else "completed"))
    records.append(record("proposed", 6.0, 0.015, "default", 3, 0.1, settling=9.0))  # no paper pair
    comparison = controllers.landing_law_comparison(records, seeds=4)["6"]
    assert comparison["runs_per_law"] == 3
    mine, paper = comparison["laws"]["spring_lead"]["all"], comparison["laws"]["paper"]["all"]
    assert mine["settling_time_s"] == {"median": pytest.approx(0.16), "min": pytest.approx(0.15),
                                       "max": pytest.approx(0.17), "n": 3}
    assert paper["settling_time_s"]["n"] == 2 and paper["settling_time_s"]["max"] == pytest.approx(0.41)
    assert len(paper["faults"]) == 1 and paper["faults"][0].startswith("default seed 2")
    verdicts = {law: target_distribution(records, law) for law in controllers.LANDING_LAWS}
    assert len(verdicts["spring_lead"]["per_seed"]) == 4 and len(verdicts["paper"]["per_seed"]) == 3


def test_the_paper_landing_config_differs_from_the_shipped_one_in_that_field_only(tmp_path):
    import yaml

    assert controllers.landing_config(controllers.DEFAULT_LANDING_LAW, tmp_path) is None
    shipped = yaml.safe_load(controllers.CONFIG.read_text())
    assert shipped["contact"]["landing_law"] == controllers.DEFAULT_LANDING_LAW
    written = yaml.safe_load(controllers.landing_config("paper", tmp_path).read_text())
    assert written["contact"].pop("landing_law") == "paper"
    shipped["contact"].pop("landing_law")
    assert written == shipped


LAPSE = {"kind": "CommandRejected", "message": "controller rejected MOVE (command 1): heartbeat "
         "from 7, which does not own the controller", "rejection_kind": "not_owner"}


CELL_SPEC = {"benchmark": "controllers", "phantoms": {"default": True, "random": 0},
             "sensor_seeds": 1, "controllers": ["proposed"],
             "grid": {"force": [6.0], "speed": [0.015]}, "settings": {"extras": False}}


def no_ray(*args, **kwargs):
    pytest.fail("Ray started for a study with nothing to run")


def test_a_run_whose_commander_lapsed_is_tried_again_inside_its_task_and_never_again(
        tmp_path, monkeypatch):
    from robdvt.study import runner
    from robdvt.study.benchmarks import benchmark, spec_from_dict
    from robdvt.study.store import ResultStore

    spec = spec_from_dict(CELL_SPEC, "cell.yaml")
    (task,) = runner.prepare(spec, tmp_path)
    outcomes = iter([{"outcome": "faulted", "fault": LAPSE}, {"outcome": "completed", "fault": None}])
    monkeypatch.setattr(controllers, "attempt_run", lambda r: {"run": {}, **next(outcomes)})
    # What the task's process runs (study/task_process.py): the retry is inside the task.
    record = benchmark(task.benchmark).run(task.params, task.directory(tmp_path))
    assert record["outcome"] == "completed" and record["attempts"] == 2
    assert record["lapses"] == [LAPSE["message"]]
    ResultStore(tmp_path).add({"key": task.key, "result": record, "error": None})
    monkeypatch.setattr(controllers, "attempt_run", lambda r: pytest.fail("a finished run ran again"))
    monkeypatch.setattr(runner, "_start_ray", no_ray)
    session = runner.run_spec(spec, tmp_path, progress=False, say=lambda text: None)
    assert (session["tasks"], session["already_done"], session["ran"]) == (1, 1, 0)
    assert ResultStore(tmp_path).records[task.key]["result"] == record


def test_a_commander_that_keeps_lapsing_is_a_fault_after_the_last_attempt(tmp_path, monkeypatch):
    from robdvt.study.benchmarks import benchmark

    run = controllers.Run("default", str(controllers.DEFAULT_PHANTOM), "impedance", "impedance", 0.0,
                          12.0, 0.03, 1)
    calls = []
    monkeypatch.setattr(controllers, "attempt_run",
                        lambda r: calls.append(r) or {"run": {}, "outcome": "faulted", "fault": LAPSE})
    record = benchmark("controllers").run(asdict(run), tmp_path)
    assert calls == [run] * controllers.RUN_ATTEMPTS
    assert record["attempts"] == controllers.RUN_ATTEMPTS
    assert record["outcome"] == "faulted" and len(record["lapses"]) == controllers.RUN_ATTEMPTS - 1


def sweep_record(params: dict, error: float) -> dict:
    """A completed run's record as attempt_run returns it, with every figure the summary reads."""
    sweep = {m: error for m in controllers.METRICS + controllers.TRACKING_METRICS}
    return {"run": params, "outcome": "completed", "fault": None, "sweep": sweep,
            "landing": {"overshoot_n": 0.2, "true_overshoot_n": 0.25, "settling_time_s": 0.3,
                        "true_settling_time_s": 0.32},
            "controller_summary": {"tick_compute_us": {"p50": 5.0, "p99": 40.0 + error}},
            "true_errors_sample_n": [error, 2 * error], "attempts": 1, "lapses": []}


def test_bench_controllers_is_the_study_and_writes_its_summary_and_violins(tmp_path, monkeypatch):
    """`robdvt bench controllers` runs the controllers study in --work: with every run already
    recorded there, it runs none (no Ray), and --json / --plot are the study's summary and
    violins, with the keys the command always wrote."""
    from robdvt.cli import main
    from robdvt.study import runner
    from robdvt.study.benchmarks import spec_from_dict
    from robdvt.study.store import ResultStore

    work = tmp_path / "work"
    spec = spec_from_dict({"benchmark": "controllers", "name": "bench-controllers",
                           "phantoms": {"default": True, "random": 0}, "sensor_seeds": 1},
                          "robdvt bench controllers")
    tasks = runner.prepare(spec, work)
    labels = [label for label, _, _ in CONTROLLERS]
    store = ResultStore(work)
    for task in tasks:
        store.add({"key": task.key, "error": None,
                   "result": sweep_record(task.params, 0.1 + 0.01 * labels.index(task.params["label"]))})
    monkeypatch.setattr(runner, "_start_ray", no_ray)
    code = main(["bench", "controllers", "--random", "0", "--seeds", "1", "--work", str(work),
                 "--json", str(tmp_path / "summary.json"), "--plot", str(tmp_path / "plots")])
    assert code == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert set(summary) == {"phantoms", "seeds", "cells", "landing", "paired_vs_proposed", "target",
                            "target_by_landing_law", "landing_laws", "tick_compute_us",
                            "skipped_phantoms", "runs", "runs_tried_again_after_a_commander_lapse",
                            "faulted_runs", "failed_tasks"}
    assert summary["runs"] == len(tasks) and summary["phantoms"] == ["default"]
    assert summary["tick_compute_us"]["p99_max"] == pytest.approx(40.14)
    constrained = next(c for c in summary["paired_vs_proposed"]["true_force_error_mean_n"]
                       if c["baseline"] == "constrained" and c["f_d"] == 6.0 and c["v"] == 0.015)
    assert constrained["difference"]["mean"] == pytest.approx(0.01)
    assert len(summary["target"]["per_seed"]) == controllers.TARGET_SEEDS
    assert (tmp_path / "plots" / "violins.png").stat().st_size > 0
    assert (work / "report.html").is_file()


def test_bench_controllers_refuses_jobs_with_a_cluster_address(tmp_path, capsys):
    from robdvt.cli import main

    code = main(["bench", "controllers", "--jobs", "2", "--address", "10.0.0.1:6379",
                 "--work", str(tmp_path / "w"), "--json", str(tmp_path / "s.json")])
    assert code == 2
    assert "--jobs sizes a local Ray" in capsys.readouterr().err


def test_only_a_lapsed_commander_counts_as_a_lapse():
    silent = {"kind": "ControllerFault", "message": "controller fault during LAND: commander_silent",
              "names": ["commander_silent"]}
    speed = {"kind": "ControllerFault", "message": "controller fault during LAND: probe_speed",
             "names": ["probe_speed"]}
    owner = {"kind": "CommandRejected", "message": "owner 5 holds the controller (heard 0.1 s ago)",
             "rejection_kind": "owned_by_another"}
    assert controllers.commander_lapsed({"outcome": "faulted", "fault": LAPSE})
    assert controllers.commander_lapsed({"outcome": "faulted", "fault": silent})
    assert not controllers.commander_lapsed({"outcome": "faulted", "fault": speed})
    assert not controllers.commander_lapsed({"outcome": "faulted", "fault": owner})
    assert not controllers.commander_lapsed({"outcome": "completed", "fault": None})
