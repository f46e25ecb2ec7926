"""The anatomy of issue 23 through the Python binding: every vein of a phantom, the artery's
pulse, skin patches without gel, the randomiser's variants, and the ground truth of a report's
sites (robdvt.sim.truth)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robdvt import _core
from robdvt.runtime.controller_process import DEFAULT_PHANTOM
from robdvt.sim import randomize
from robdvt.sim.compressibility import COMPRESSIBLE, NON_COMPRESSIBLE, PARTIALLY_COMPRESSIBLE
from robdvt.sim.truth import exam_truth, write_truth


def paired_spec() -> dict:
    spec = _core.load_phantom_spec(str(DEFAULT_PHANTOM))
    spec["artery"] = {**spec["artery"], "lateral_from_vein": 0.006, "depth_from_vein": 0.003}
    spec["other_veins"] = [{"id": "paired", "radius": 0.0025, "collapse_force": 2.5,
                            "depth": spec["vein"]["depth"],
                            "lateral": [u + 0.012 for u in spec["vein"]["lateral"]]}]
    spec["thrombi"] = [{"from": 0.55, "to": 0.7, "residual_open": 0.9, "compliance": 0.5,
                        "vein": "paired"},
                       {"from": 0.2, "to": 0.3, "residual_open": 0.8}]
    spec["coupling_loss"] = [{"from": 0.8, "to": 0.9, "lateral": [-0.05, 0.05], "gap": 0.004}]
    return spec


def test_every_vein_is_queried_by_index_and_the_spec_round_trips():
    phantom = randomize.phantom_from_spec(paired_spec())
    assert phantom.vein_count == 2 and phantom.vein_ids == ["vein", "paired"]
    assert phantom.vein_index("paired") == 1 and phantom.vein_index("ghost") == -1
    t = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(phantom.vein_center_of(0, t), phantom.vein_center(t))
    lateral = phantom.lateral_of_point(phantom.vein_center_of(1, t)) - phantom.vein_lateral(t)
    np.testing.assert_allclose(lateral, 0.012, atol=1e-12)
    assert phantom.thrombus_at(1, 0.6) == {"present": True, "residual_open": 0.9,
                                           "compliance": 0.5, "least_open": pytest.approx(0.45)}
    assert phantom.thrombus_at(0, 0.6)["present"] is False
    assert phantom.thrombus_at(0, 0.25)["least_open"] == pytest.approx(0.8)
    with pytest.raises(IndexError, match="vein index 2 out of range"):
        phantom.vein_center_of(2, 0.5)
    again = _core.Phantom.from_yaml(phantom.to_yaml(), "again.yaml")
    assert again.spec == phantom.spec
    # The artery pulses: ±7 % at 72 bpm.
    radius = phantom.artery_radius_at(np.linspace(0.0, 60.0 / 72.0, 200))
    assert radius.max() == pytest.approx(0.0022 * 1.07, rel=1e-3)
    assert radius.min() == pytest.approx(0.0022 * 0.93, rel=1e-3)
    # A patch without gel over t ∈ [0.8, 0.9]: a 4 mm air gap there, gel elsewhere.
    inside = phantom.arm_axis_point(0.85)
    outside = phantom.arm_axis_point(0.5)
    assert phantom.coupling_gap(inside[0], inside[1]) == pytest.approx(0.004)
    assert phantom.coupling_gap(outside[0], outside[1]) < 0


def test_the_simulator_images_every_vein_with_its_own_truth():
    phantom = randomize.phantom_from_spec(paired_spec())
    simulator = _core.UltrasoundSimulator(phantom)
    frame = simulator.simulate(*simulator.place_on_oracle_path(0.3, 1.0))
    target, paired = frame["veins"]
    assert target["id"] == "vein" and paired["id"] == "paired"
    assert target["visible"] and paired["visible"] and frame["artery"]["visible"]
    assert (frame["labels"] == 1).sum() == target["pixels"] > 100
    assert (frame["labels"] == 2).sum() == paired["pixels"] > 50
    assert (frame["labels"] == 255).sum() > 50
    assert frame["mask"].sum() == target["pixels"] + paired["pixels"]
    assert frame["coupled_fraction"] > 0.5 and frame["column_coupled"].shape == (256,)
    # Under the patch without gel (t ≈ 0.85: s = (0.85 − 0.08) / 0.84) the image is shadow
    # where the face presses the skin less than its 4 mm air gap; pressing harder couples more.
    s = (0.85 - 0.08) / 0.84
    light = simulator.simulate(*simulator.place_on_oracle_path(s, 1.0))
    hard = simulator.simulate(*simulator.place_on_oracle_path(s, 12.0))
    assert light["coupled_fraction"] < 0.5 * frame["coupled_fraction"]
    assert hard["coupled_fraction"] > light["coupled_fraction"] + 0.1


@pytest.mark.parametrize("variant", list(randomize.VARIANTS))
def test_each_variant_draws_the_anatomy_it_names(variant):
    phantom, spec, params = randomize.bench_phantom(3, variants=(variant,))
    assert randomize.variants_of(spec) == (variant,)
    assert randomize.check_anatomy(phantom, params) is None
    assert spec["name"].endswith(variant)
    veins = [spec["vein"], *spec["other_veins"]]
    lo, hi = randomize.VARIANT_RANGES["vein.radius"]
    assert all(lo <= vein["radius"] <= hi for vein in veins)
    if variant == "paired":
        (pair,) = spec["other_veins"]
        side = np.sign(spec["artery"]["lateral_from_vein"])
        assert np.all(side * (np.array(pair["lateral"]) - spec["vein"]["lateral"]) > 0)
    if variant == "merge":
        (tributary,) = spec["other_veins"]
        assert tributary["merge_into"] == spec["vein"]["id"]
    if variant == "deep":
        assert min(spec["vein"]["depth"]) >= 0.025 and max(spec["vein"]["depth"]) <= 0.035
    if variant == "partial":
        assert any(0.3 <= t["compliance"] <= 0.7 for t in spec["thrombi"])
    if variant == "coupling":
        assert 1 <= len(spec["coupling_loss"]) <= 2
    if variant == "presets":
        assert spec["ultrasound"]["depth"] in _core.ULTRASOUND_DEPTH_PRESETS
        assert spec["ultrasound"]["gain_db"] != 0.0


def test_bad_seeds_and_variant_names_are_refused():
    with pytest.raises(ValueError, match="variant 'twisted': expected one of paired, merge"):
        randomize.bench_phantom(1, variants=("twisted",))
    with pytest.raises(ValueError, match="--seed: expected a non-negative integer, got -1"):
        randomize.bench_phantom(-1)
    first = randomize.bench_phantom(5)[1]
    assert randomize.bench_phantom(5)[1] == first  # the same seed draws the same phantom


def test_a_draw_without_variants_is_the_draw_it_was_before_variants_existed():
    # The other benchmarks' phantoms (controllers, planning, vf) keep their anatomy: without
    # variants, random_phantom is random_phantom_spec's first consistent draw, as before.
    base = _core.load_phantom_spec(str(DEFAULT_PHANTOM))
    for seed in range(4):
        plain = randomize.random_phantom(base, np.random.default_rng(seed))[1]
        rng = np.random.default_rng(seed)
        while True:
            draw = randomize.random_phantom_spec(base, rng)
            params = randomize.random_ultrasound_params(rng)
            try:
                phantom = randomize.phantom_from_spec(draw)
            except ValueError:
                continue
            if randomize.check_anatomy(phantom, params) is None:
                break
        assert plain == draw
        assert plain["other_veins"] == [] and plain["coupling_loss"] == []


def _site(simulator, index: int, s: float, veins: list[dict]) -> dict:
    position, quaternion = simulator.place_on_oracle_path(s, 2.0)
    return {"index": index, "s": s, "position_b": position.tolist(),
            "probe_quaternion": quaternion.tolist(), "veins": veins}


def test_the_truth_of_a_report_matches_its_veins_by_place(tmp_path):
    spec = paired_spec()
    phantom_path = tmp_path / "paired.yaml"
    phantom_path.write_text(randomize.phantom_from_spec(spec).to_yaml())
    simulator = _core.UltrasoundSimulator(_core.Phantom.from_file(str(phantom_path)))
    sites = []
    for index, s in enumerate((0.3, 0.7)):
        frame = simulator.simulate(*simulator.place_on_oracle_path(s, 2.0))
        target, paired = frame["veins"]
        artery = frame["artery"]
        # The report saw v1 (the target vein), v2 (the paired vein) and, at the second site,
        # called the artery a vein (v3), plus a vein that is none (v4).
        veins = [{"vein": "v1", "position_b": np.asarray(target["center_b"]).tolist()},
                 {"vein": "v2", "position_b": np.asarray(paired["center_b"]).tolist()}]
        if index == 1:
            veins += [{"vein": "v3", "position_b": np.asarray(artery["center_b"]).tolist()},
                      {"vein": "v4", "position_b": (np.asarray(target["center_b"]) + [0, 0, -0.02]).tolist()}]
        sites.append(_site(simulator, index, s, veins))
    report = {"phantom": "paired", "compression": {"rest_force": 2.0, "max_force": 12.0},
              "sites": sites}
    (tmp_path / "report.json").write_text(json.dumps(report))
    truth = write_truth(phantom_path, tmp_path / "report.json", tmp_path / "truth.json")
    assert json.loads((tmp_path / "truth.json").read_text()) == json.loads(json.dumps(truth))
    first, second = truth["sites"]
    by_id = {v["phantom_vein"]: v for v in first["veins"]}
    assert by_id["vein"]["vein"] == "v1" and by_id["paired"]["vein"] == "v2"
    assert not by_id["vein"]["thrombosed"] and by_id["vein"]["expected_verdict"] == COMPRESSIBLE
    by_id = {v["phantom_vein"]: v for v in second["veins"]}
    paired = by_id["paired"]
    assert paired["thrombosed"] and paired["partial"]
    assert paired["expected_verdict"] == PARTIALLY_COMPRESSIBLE
    assert paired["expected_compression_ratio"] == pytest.approx(0.55, abs=0.05)  # 1 − 0.9·0.5
    assert second["artery"]["reported_as"] == "v3"
    assert second["false_veins"] == ["v4"]
    assert truth["artery_reported_as_vein"] == 1 and truth["false_veins"] == 1
    assert truth["missed_veins"] == 0
    # A rigid thrombus keeping 80 %: non-compressible, not partial.
    rigid = paired_spec()
    rigid["thrombi"][0]["compliance"] = 0.0
    rigid["thrombi"][0]["residual_open"] = 0.8
    rigid_path = tmp_path / "rigid.yaml"
    rigid_path.write_text(randomize.phantom_from_spec(rigid).to_yaml())
    rigid_truth = exam_truth(rigid_path, report)
    paired = {v["phantom_vein"]: v for v in rigid_truth["sites"][1]["veins"]}["paired"]
    assert paired["expected_verdict"] == NON_COMPRESSIBLE and not paired["partial"]


def test_truth_refuses_what_is_not_a_report(tmp_path):
    (tmp_path / "bad.json").write_text(json.dumps({"sites": [{"index": 0}]}))
    with pytest.raises(ValueError, match=r"field 'sites\[0\]': expected a site with 'index' and 'veins'"):
        write_truth(DEFAULT_PHANTOM, tmp_path / "bad.json", tmp_path / "t.json")
    with pytest.raises(FileNotFoundError, match="--report"):
        write_truth(DEFAULT_PHANTOM, tmp_path / "none.json", tmp_path / "t.json")
