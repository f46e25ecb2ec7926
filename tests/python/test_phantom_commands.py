"""`robdvt phantom random` and `robdvt phantom truth`: the benchmarks' phantoms and their ground
truth from the command line; a bad seed or variant name is exit 2."""

from __future__ import annotations

import json

import numpy as np
import pytest

from robdvt import _core
from robdvt.cli import main
from robdvt.sim import randomize


def test_phantom_random_writes_the_benchmarks_phantom(tmp_path, capsys):
    out = tmp_path / "p.yaml"
    assert main(["phantom", "random", "--seed", "4", "--out", str(out)]) == 0
    phantom = _core.Phantom.from_file(str(out))
    _, spec, _ = randomize.bench_phantom(4)
    assert phantom.spec == randomize.phantom_from_spec(spec).spec
    assert "variants:" in capsys.readouterr().out
    assert main(["phantom", "random", "--seed", "4", "--out", str(out), "--variants",
                 "paired,partial"]) == 0
    spec = _core.load_phantom_spec(str(out))
    assert randomize.variants_of(spec) == ("paired", "partial")
    assert main(["phantom", "random", "--seed", "4", "--out", str(out), "--variants", "none"]) == 0
    assert randomize.variants_of(_core.load_phantom_spec(str(out))) == ()


@pytest.mark.parametrize("argv", [
    ["--seed", "-3"], ["--seed", "x"], ["--seed", "1.5"],
    ["--seed", "1", "--variants", "paired,twisted"], ["--seed", "1", "--variants", ","],
])
def test_a_bad_seed_or_variant_name_is_exit_2(tmp_path, capsys, argv):
    with pytest.raises(SystemExit) as stopped:
        main(["phantom", "random", "--out", str(tmp_path / "p.yaml"), *argv])
    assert stopped.value.code == 2
    err = capsys.readouterr().err
    assert "--seed" in err or "--variants" in err
    assert not (tmp_path / "p.yaml").exists()


def test_phantom_truth_scores_a_report_of_the_phantom(tmp_path, capsys):
    phantom_path = tmp_path / "p.yaml"
    assert main(["phantom", "random", "--seed", "2", "--out", str(phantom_path), "--variants",
                 "paired"]) == 0
    simulator = _core.UltrasoundSimulator(_core.Phantom.from_file(str(phantom_path)))
    position, quaternion = simulator.place_on_oracle_path(0.5, 2.0)
    frame = simulator.simulate(position, quaternion)
    veins = [{"vein": f"v{i + 1}", "position_b": np.asarray(v["center_b"]).tolist()}
             for i, v in enumerate(sorted((v for v in frame["veins"] if v["visible"]),
                                          key=lambda v: v["center_px"][1]))]
    report = {"compression": {"rest_force": 2.0, "max_force": 12.0},
              "sites": [{"index": 0, "s": 0.5, "position_b": position.tolist(),
                         "probe_quaternion": quaternion.tolist(), "veins": veins}]}
    (tmp_path / "report.json").write_text(json.dumps(report))
    out = tmp_path / "truth.json"
    assert main(["phantom", "truth", "--phantom", str(phantom_path), "--report",
                 str(tmp_path / "report.json"), "--json", str(out)]) == 0
    truth = json.loads(out.read_text())
    (site,) = truth["sites"]
    assert sorted(v["vein"] for v in site["veins"]) == sorted(v["vein"] for v in veins)
    assert {"vein", "thrombosed", "partial"} <= set(site["veins"][0])
    assert truth["artery_reported_as_vein"] == 0
    assert "wrote" in capsys.readouterr().out
    with pytest.raises(SystemExit) as stopped:
        main(["phantom", "truth", "--phantom", str(phantom_path), "--report",
              str(tmp_path / "nothing.json"), "--json", str(out)])
    assert stopped.value.code == 2
