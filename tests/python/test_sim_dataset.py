"""`robdvt sim us-dataset`: layout, ground truth consistency, and randomised phantoms."""

from __future__ import annotations

import json
import re

import numpy as np
from PIL import Image

from robdvt import _core
from robdvt.cli import main
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, REPO_ROOT
from robdvt.sim import randomize


def test_dataset_layout_and_masks_match_their_records(tmp_path):
    assert main(["sim", "us-dataset", "--phantom", str(DEFAULT_PHANTOM), "--n", "12",
                 "--out", str(tmp_path), "--seed", "3"]) == 0
    summary = json.loads((tmp_path / "dataset.json").read_text())
    records = [json.loads(line) for line in (tmp_path / "samples.jsonl").read_text().splitlines()]
    assert summary["count"] == len(records) == 12
    pixel_mm2 = summary["geometry"]["col_spacing"] * summary["geometry"]["row_spacing"] * 1e6
    for record in records:
        image = np.array(Image.open(tmp_path / record["image"]))
        mask = np.array(Image.open(tmp_path / record["mask"])) > 0
        assert image.shape == mask.shape == (256, 256)
        assert abs(mask.sum() * pixel_mm2 - record["lumen_area_mm2"]) < 1e-6
        assert 0.2 <= record["force"] <= 15.0
        if mask.any():
            rows, cols = np.nonzero(mask)
            assert np.allclose(record["centroid_px"], [rows.mean(), cols.mean()])


def test_randomized_phantoms_vary_and_keep_consistent_anatomy(tmp_path):
    assert main(["sim", "us-dataset", "--n", "40", "--out", str(tmp_path), "--randomize",
                 "--seed", "5"]) == 0
    records = [json.loads(line) for line in (tmp_path / "samples.jsonl").read_text().splitlines()]
    phantoms = {record["phantom"]: record for record in records}
    assert len(phantoms) == 3  # 16 samples per phantom
    radii = {record["spec"]["vein"]["radius"] for record in phantoms.values()}
    gains = {record["ultrasound_params"]["gain_db"] for record in phantoms.values()}
    assert len(radii) == len(gains) == 3
    for record in phantoms.values():
        for key, (lo, hi) in randomize.ULTRASOUND_RANGES.items():
            assert lo <= record["ultrasound_params"][key] <= hi, key
        phantom = randomize.phantom_from_spec(record["spec"])
        assert randomize.check_anatomy(phantom, record["ultrasound_params"]) is None
        assert randomize.PHANTOM_RANGES["vein.radius"][0] <= phantom.spec["vein"]["radius"] \
            <= randomize.PHANTOM_RANGES["vein.radius"][1]


def test_anatomy_check_rejects_vessels_in_the_bone():
    default = _core.Phantom.from_file(str(DEFAULT_PHANTOM))
    params = _core.ultrasound_default_params()
    assert randomize.check_anatomy(default, params) is None
    problem = randomize.check_anatomy(default, {**params, "bone_radius_ratio": 0.45})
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
    defaults = _core.ultrasound_default_params()
    assert set(randomize.ULTRASOUND_RANGES) <= set(defaults)
