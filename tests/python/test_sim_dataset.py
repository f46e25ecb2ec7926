"""`robdvt sim us-dataset`: layout, ground truth consistency, and randomised phantoms."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from PIL import Image

from robdvt import _core
from robdvt.cli import main
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, REPO_ROOT
from robdvt.sim import randomize


def test_dataset_layout_and_labels_match_their_records(tmp_path):
    assert main(["sim", "us-dataset", "--phantom", str(DEFAULT_PHANTOM), "--n", "12",
                 "--out", str(tmp_path), "--seed", "3"]) == 0
    summary = json.loads((tmp_path / "dataset.json").read_text())
    records = [json.loads(line) for line in (tmp_path / "samples.jsonl").read_text().splitlines()]
    assert summary["count"] == len(records) == 12
    pixel_mm2 = summary["geometry"]["col_spacing"] * summary["geometry"]["row_spacing"] * 1e6
    for record in records:
        image = np.array(Image.open(tmp_path / record["image"]))
        labels = np.array(Image.open(tmp_path / record["labels"]))
        walls = np.array(Image.open(tmp_path / record["walls"])) > 0
        assert image.shape == labels.shape == walls.shape == (256, 256)
        (vein,) = record["veins"]
        assert (labels == 1).sum() == vein["pixels"]
        assert abs(vein["pixels"] * pixel_mm2 - vein["area_mm2"]) < 1e-6
        assert (labels == 255).sum() == record["artery"]["pixels"]
        assert 0.2 <= record["force"] <= 15.0
        assert len(record["column_coupled"]) == 256
        assert record["coupled_fraction"] == pytest.approx(record["column_coupled"].count("1") / 256)
        if vein["pixels"]:
            rows, cols = np.nonzero(labels == 1)
            assert np.allclose(vein["center_px"], [rows.mean(), cols.mean()], atol=2.0)
        assert walls.any() == (vein["collapse"] >= 0.85 and vein["visible"])


def test_randomized_phantoms_vary_show_every_variant_and_keep_consistent_anatomy(tmp_path):
    assert main(["sim", "us-dataset", "--n", "96", "--out", str(tmp_path), "--randomize",
                 "--seed", "5"]) == 0
    records = [json.loads(line) for line in (tmp_path / "samples.jsonl").read_text().splitlines()]
    phantoms = {record["phantom"]: record for record in records}
    assert len(phantoms) == 6  # 16 samples per phantom
    radii = {record["spec"]["vein"]["radius"] for record in phantoms.values()}
    gains = {record["ultrasound_params"]["gain_db"] for record in phantoms.values()}
    assert len(radii) == len(gains) == 6
    for record in phantoms.values():
        for key, (lo, hi) in randomize.ULTRASOUND_RANGES.items():
            assert lo <= record["ultrasound_params"][key] <= hi, key
        phantom = randomize.phantom_from_spec(record["spec"])
        assert randomize.check_anatomy(
            phantom, _core.UltrasoundParams.from_dict(record["ultrasound_params"])) is None
        assert record["variants"] == list(randomize.variants_of(record["spec"]))
    seen = {name for record in records for name in record["variants"]}
    assert len(seen) >= 4, seen  # each variant is drawn with probability ½
    kinds = {record["kind"] for record in records}
    assert kinds == {"scan", "ramp", "out_of_view"}
    summary = json.loads((tmp_path / "dataset.json").read_text())
    assert summary["stream"] == 4242 and summary["phantoms"] == 6
    # Every frame is in the model's geometry, whatever its phantom's depth preset.
    assert all(np.array(Image.open(tmp_path / r["image"])).shape == (256, 256) for r in records)


def test_anatomy_check_rejects_vessels_in_the_bone():
    default = _core.Phantom.from_file(str(DEFAULT_PHANTOM))
    params = _core.UltrasoundParams()
    assert randomize.check_anatomy(default, params) is None
    params.bone_radius_ratio = 0.45
    problem = randomize.check_anatomy(default, params)
    assert problem is not None and "bone" in problem


def test_header_ranges_match_the_randomizer():
    """ultrasound_simulator.h documents each randomised field's range in brackets."""
    header = (REPO_ROOT / "cpp/include/robdvt/sim/ultrasound_simulator.h").read_text()
    block = header[header.index("struct UltrasoundParams {"):]
    block = block[:block.index("};")]
    documented = {
        name: (float(lo), float(hi))
        for name, lo, hi in re.findall(
            r"double (\w+) = [^;]+;.*?\[([-\d.e]+), ([-\d.e]+)\]", block)
    }
    assert documented == randomize.ULTRASOUND_RANGES
    assert set(randomize.ULTRASOUND_RANGES) <= set(_core.UltrasoundParams.field_names())


def test_plant_fields_are_drawn_in_their_ranges_without_changing_the_other_draws(monkeypatch):
    base = _core.load_phantom_spec(DEFAULT_PHANTOM)
    rng = np.random.default_rng(17)
    spec = randomize.random_phantom_spec(base, rng)
    after = rng.integers(0, 2**31 - 1)
    r = randomize.PLANT_RANGES
    tissue, plant = spec["tissue"], spec["plant"]
    assert r["tissue.growth"][0] <= tissue["growth"] <= r["tissue.growth"][1]
    for key in ("fraction", "time_constant"):
        lo, hi = r[f"tissue.relaxation.{key}"]
        assert lo <= tissue["relaxation"][key] <= hi
    for key in ("along", "around"):
        lo, hi = r[f"tissue.variation.{key}"]
        assert lo <= tissue["variation"][key] <= hi
    scales = np.array(plant["friction"]["coulomb"]) / np.array(base["plant"]["friction"]["coulomb"])
    assert np.all((scales >= r["plant.friction.scale"][0]) & (scales <= r["plant.friction.scale"][1]))
    assert len(set(np.round(scales, 12))) == 7  # each joint drawn on its own
    assert abs(plant["payload_error"]["mass"]) <= r["plant.payload_error.mass"][1]
    assert max(abs(c) for c in plant["payload_error"]["com"]) <= r["plant.payload_error.com"][1]
    assert plant["friction"]["velocity"] == base["plant"]["friction"]["velocity"]
    assert base["tissue"]["growth"] == 60.0  # the base is not modified
    phantom = randomize.phantom_from_spec(spec)  # valid: growth < stiffness / 6 N
    assert phantom.spec["tissue"] == tissue

    # Other plant ranges: same anatomy, same generator state afterwards (their own stream).
    monkeypatch.setitem(randomize.PLANT_RANGES, "tissue.growth", (0.0, 1.0))
    rng = np.random.default_rng(17)
    again = randomize.random_phantom_spec(base, rng)
    assert rng.integers(0, 2**31 - 1) == after
    assert again["tissue"]["growth"] <= 1.0
    for key in ("arm", "vein", "artery", "thrombi", "seed"):
        assert again[key] == spec[key], key
