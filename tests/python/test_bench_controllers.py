"""The controller benchmark's statistics on records with known answers: paired differences to
the proposed law and the target cell's verdict (the statistics themselves: test_bench_stats.py)."""

from __future__ import annotations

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


def test_a_run_whose_commander_lapsed_is_tried_again_and_its_attempts_are_kept(tmp_path, monkeypatch):
    run = controllers.Run("default", str(controllers.DEFAULT_PHANTOM), "proposed", "proposed", 0.0,
                          6.0, 0.015, 0)
    outcomes = iter([{"outcome": "faulted", "fault": LAPSE}, {"outcome": "completed", "fault": None}])
    monkeypatch.setattr(controllers, "attempt_run", lambda r: {"run": {}, **next(outcomes)})
    record = controllers.run_one(run, tmp_path)
    assert record["outcome"] == "completed" and record["attempts"] == 2
    assert record["lapses"] == [LAPSE["message"]]
    monkeypatch.setattr(controllers, "attempt_run", lambda r: pytest.fail("a finished run ran again"))
    assert controllers.run_one(run, tmp_path) == record  # resumed from WORK/runs


def test_a_commander_that_keeps_lapsing_is_a_fault_after_the_last_attempt(tmp_path, monkeypatch):
    run = controllers.Run("default", str(controllers.DEFAULT_PHANTOM), "impedance", "impedance", 0.0,
                          12.0, 0.03, 1)
    calls = []
    monkeypatch.setattr(controllers, "attempt_run",
                        lambda r: calls.append(r) or {"run": {}, "outcome": "faulted", "fault": LAPSE})
    record = controllers.run_one(run, tmp_path)
    assert len(calls) == controllers.RUN_ATTEMPTS == record["attempts"]
    assert record["outcome"] == "faulted" and len(record["lapses"]) == controllers.RUN_ATTEMPTS - 1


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
