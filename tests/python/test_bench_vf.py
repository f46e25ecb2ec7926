"""robdvt.bench.vf's metrics on a hand-made trace with known answers: which ticks are moving and
which compressing, |e_f| statistics, the probe's speed, and its deviation from the path; its
default tracking law."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from robdvt.bench.controllers import CONFIG
from robdvt.bench.vf import DEFAULT_TRACKING_LAW, readme_table, vf_metrics, vf_samples
from robdvt.geometry import probe_axis, quaternion_multiply
from robdvt.runtime.controller_process import DEFAULT_PHANTOM
from robdvt.sim.oracle import oracle_path_model

OFF_PATH = 0.0005   # m across the path while compressing
TWIST_DEG = 2.0     # the last compressing tick turned about the probe axis


@pytest.fixture(scope="module")
def model():
    return oracle_path_model(DEFAULT_PHANTOM)


def made_trace(model) -> dict[str, np.ndarray]:
    # tick:     0       1       2          3          4          5          6..9
    mode = np.array(["LAND"] * 2 + ["INTERACT"] * 8)
    phase = np.array(["pressing"] * 2 + ["guiding"] * 4 + ["pressing"] * 4)
    s = np.array([0.20, 0.20, 0.20, 0.21, 0.22, 0.22, 0.22, 0.22, 0.22, 0.22])
    e_f = np.array([5.0, 5.0, 9.0, -0.1, 0.3, 9.0, 0.2, -0.4, 0.6, -0.2])
    speed = np.array([0.0, 0.0, 0.0, 0.010, 0.020, 0.0, 0.0, 0.0, 0.0, 0.0])  # m/s along x
    quaternions = np.asarray(model.orientation(s))
    positions = np.asarray(model.position(s))
    axes = probe_axis(quaternions)
    tangents = np.asarray(model.position_ds(s))
    across = np.cross(axes, tangents)
    across /= np.linalg.norm(across, axis=1, keepdims=True)
    positions[6:] += OFF_PATH * across[6:]
    half = np.radians(TWIST_DEG) / 2
    quaternions[9] = quaternion_multiply(quaternions[9], np.array([np.cos(half), 0, 0, np.sin(half)]))
    return {"mode": mode, "phase": phase, "s": s, "e_f": e_f, "probe_flipped": np.zeros(10),
            "x": positions[:, 0], "y": positions[:, 1], "z": positions[:, 2],
            "qw": quaternions[:, 0], "qx": quaternions[:, 1], "qy": quaternions[:, 2],
            "qz": quaternions[:, 3], "vx": speed, "vy": np.zeros(10), "vz": np.zeros(10)}


def test_moving_is_guiding_ticks_in_which_s_moved_and_compressing_is_the_pedal_held(model):
    samples = vf_samples(made_trace(model), model)
    np.testing.assert_allclose(samples["moving_error"], [0.1, 0.3])      # ticks 3 and 4
    np.testing.assert_allclose(samples["moving_speed"], [0.010, 0.020])
    np.testing.assert_allclose(samples["compressing_error"], [0.2, 0.4, 0.6, 0.2])  # ticks 6–9
    np.testing.assert_allclose(samples["compressing_deviation"], OFF_PATH, atol=2e-6)
    np.testing.assert_allclose(samples["compressing_angle"], [0, 0, 0, TWIST_DEG], atol=1e-3)


def test_the_figures_are_the_samples_statistics_in_the_reported_units(model):
    metrics = vf_metrics(vf_samples(made_trace(model), model))
    moving, compressing = metrics["moving"], metrics["compressing"]
    assert moving["force_error_mean_n"] == pytest.approx(0.2)
    assert moving["force_error_std_n"] == pytest.approx(0.1)
    assert moving["force_error_max_n"] == pytest.approx(0.3)
    assert moving["speed_max_mm_s"] == pytest.approx(20.0)
    assert moving["samples"] == 2
    assert compressing["force_error_mean_n"] == pytest.approx(0.35)
    assert compressing["force_error_std_n"] == pytest.approx(np.std([0.2, 0.4, 0.6, 0.2]))
    assert compressing["force_error_max_n"] == pytest.approx(0.6)
    assert compressing["deviation_mean_mm"] == pytest.approx(0.5, abs=0.002)
    assert compressing["deviation_std_mm"] == pytest.approx(0.0, abs=0.002)
    assert compressing["orientation_deviation_max_deg"] == pytest.approx(TWIST_DEG, abs=1e-3)
    assert compressing["samples"] == 4


def test_a_run_without_compression_reports_none_and_the_table_says_so(model):
    trace = made_trace(model)
    trace["phase"][6:] = "guiding"
    metrics = vf_metrics(vf_samples(trace, model))
    assert metrics["compressing"] is None and metrics["moving"]["samples"] == 2
    entry = {**metrics, "by_phantom": {"default": metrics}, "controller": "proposed",
             "tracking_law": "feed_forward", "style": "expert"}
    table = readme_table({"controllers": {"proposed/feed_forward/expert": entry}})
    rows = table.splitlines()
    assert rows[2].startswith("| proposed | – | paper, real phantom | 0.099 ± 0.079 | – | "
                              "0.35 ± 0.20 | 1.05 |")
    assert rows[3] == ("| proposed | feed_forward, expert | default phantom | 0.200 ± 0.100 | "
                       "0.30 | – | – | – | – | – | 20.0 |")


def test_the_overshoots_are_read_in_the_clinicians_dwells_after_a_lift_and_after_a_press(model):
    # The pedal held on ticks 6–9; the clinician (its log, one answer per tick from t = 0.6):
    # pressing on 6, still on 7 (after a press: f 0.3 N above f_d), lifting on 8, still on 9
    # (after a lift: f 0.25 N below f_d). Tick 5 is still but not pressing: not counted.
    trace = made_trace(model)
    trace["t"] = np.arange(10) * 0.1
    trace["f_d"] = np.full(10, 5.0)
    trace["f"] = np.array([5.0, 5.0, 5.0, 5.0, 5.0, 3.0, 5.1, 5.3, 4.9, 4.75])
    operator = {"t": [0.5, 0.6, 0.7, 0.8, 0.9],
                "phase": ["still", "compression", "still", "release", "still"]}
    samples = vf_samples(trace, model, operator)
    np.testing.assert_allclose(samples["press_overshoot"], [0.3])
    np.testing.assert_allclose(samples["release_overshoot"], [0.25])
    overshoot = vf_metrics(samples)["overshoot"]
    assert overshoot == {"release_n": pytest.approx(0.25), "press_n": pytest.approx(0.3)}


def test_the_targets_hold_the_expert_to_the_issue_and_the_novice_to_twice_that():
    from robdvt.bench.vf import TARGETS, targets

    def entry(scale: float) -> dict:
        moving = {f"force_error_{k}_n": scale * TARGETS[f"moving_force_error_{k}_n"]
                  for k in ("mean", "std", "max")}
        compressing = {f"force_error_{k}_n": scale * TARGETS[f"compressing_force_error_{k}_n"]
                       for k in ("mean", "std", "max")}
        compressing.update(deviation_mean_mm=scale * TARGETS["deviation_mean_mm"],
                           deviation_std_mm=scale * TARGETS["deviation_std_mm"])
        return {"moving": moving, "compressing": compressing, "by_phantom": {},
                "overshoot": {"release_n": scale * TARGETS["release_overshoot_n"],
                              "press_n": 0.0}}

    result = targets({"controllers": {"proposed/feed_forward/expert": entry(1.0),
                                      "proposed/feed_forward/novice": entry(1.9),
                                      "proposed/paper/expert": entry(1.1)}})
    assert all(result["feed_forward/expert"].values())
    assert all(result["feed_forward/novice"].values())  # 1.9× the expert targets: within 2×
    assert not any(result["paper/expert"].values())


def test_the_default_tracking_law_is_the_shipped_config_s_and_it_is_the_paper_law():
    """bench vf writes no config for a run of its default law: a default that is not the shipped
    config's would run the wrong law under the other's name. The default is `paper`: bench vf
    found `feed_forward` swinging the tissue force ±5 N about f_d on random phantom 418541524
    (docs/known-gaps.md)."""
    shipped = yaml.safe_load(CONFIG.read_text())["contact"]["tracking_law"]
    assert DEFAULT_TRACKING_LAW == shipped == "paper"
