"""`robdvt path fit|eval` and `robdvt bench path` through the real CLI entry point."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from robdvt import cli
from robdvt.bench import path as bench_path
from robdvt.path import load_model
from robdvt.path.fit import KERNEL_COUNTS
from robdvt.path.reference import REFERENCE_PATHS


def _waypoint_csv(path: Path, name: str = "s_curve", count: int = 300) -> Path:
    points, axes = REFERENCE_PATHS[name].waypoints(count)
    np.savetxt(path, np.hstack([points, axes]), delimiter=",", header="x,y,z,ax,ay,az", comments="")
    return path


def test_fit_then_eval(tmp_path, capsys):
    waypoints = _waypoint_csv(tmp_path / "waypoints.csv")
    model_path, plot = tmp_path / "model.json", tmp_path / "fit.png"
    argv = ["path", "fit", "--in", str(waypoints), "--out", str(model_path), "--plot", str(plot)]
    assert cli.main([*argv, "--source", "optimized", "--id", "3"]) == 0
    assert "s_N = 0.3075 m" in capsys.readouterr().out
    model = load_model(model_path)
    assert (model.id, model.source) == (3, "optimized")
    # The kernel counts are what the fit chose from the data (fit.py's KERNEL_COUNTS).
    assert {model.position_kernel_count, model.orientation_kernel_count} <= set(KERNEL_COUNTS)
    assert plot.stat().st_size > 10_000

    out = tmp_path / "out.csv"
    assert (
        cli.main(["path", "eval", "--model", str(model_path), "--n", "1000", "--csv", str(out)])
        == 0
    )
    table = np.loadtxt(out, delimiter=",", skiprows=1)
    assert out.read_text().splitlines()[0] == "s,x,y,z,qw,qx,qy,qz"
    assert table.shape == (1000, 8)
    np.testing.assert_allclose(table[:, 0], np.linspace(0.0, 1.0, 1000))
    np.testing.assert_allclose(table[:, 1:4], model.position(table[:, 0]), atol=1e-12)


def test_fit_reports_bad_input(tmp_path, capsys):
    bad = tmp_path / "waypoints.csv"
    bad.write_text("x,y,z,ax,ay\n0.5,0,0.1,0,0\n0.5,0.1,0.1,0,0\n")
    assert cli.main(["path", "fit", "--in", str(bad), "--out", str(tmp_path / "m.json")]) == 2
    assert f"{bad}: missing column 'az'" in capsys.readouterr().err
    assert not (tmp_path / "m.json").exists()


def test_fit_rejects_a_path_outside_the_workspace(tmp_path, capsys):
    waypoints = _waypoint_csv(tmp_path / "waypoints.csv")
    argv = [
        "path",
        "fit",
        "--in",
        str(waypoints),
        "--out",
        str(tmp_path / "m.json"),
        "--workspace",
        "0.3,0,0,0.7,0.25,0.3",
    ]
    assert cli.main(argv) == 2
    assert (
        f"{waypoints}: line 2: waypoint at (0.5, -0.15, 0.095) m is outside the workspace box "
        "[0.3, 0.7] × [0, 0.25] × [0, 0.3] m" in capsys.readouterr().err
    )
    assert not (tmp_path / "m.json").exists()


def test_eval_reports_a_malformed_model(tmp_path, capsys):
    document = json.loads(
        (Path(__file__).resolve().parents[1] / "data" / "golden_path_model.json").read_text()
    )
    document["weights_position"][0] = document["weights_position"][0][:40]
    model_path = tmp_path / "model.json"
    model_path.write_text(json.dumps(document))
    assert (
        cli.main(["path", "eval", "--model", str(model_path), "--csv", str(tmp_path / "o.csv")])
        == 2
    )
    err = capsys.readouterr().err
    assert f"{model_path}: field 'weights_position': expected 3×41 numbers, got 40 in row 0" in err


def test_bad_workspace_argument_is_a_usage_error(tmp_path):
    with pytest.raises(SystemExit):
        cli.main(["path", "eval", "--model", "m.json", "--csv", "o.csv", "--workspace", "1,2,3"])


def test_bench_writes_json_and_a_table_line(tmp_path, capsys, monkeypatch):
    # One cell of the spacing × noise table (the whole table is 80 cells).
    monkeypatch.setattr(bench_path, "TABLE_PATHS", {"arc": REFERENCE_PATHS["arc"]})
    monkeypatch.setattr(bench_path, "TABLE_SPACINGS_MM", (5.0,))
    monkeypatch.setattr(bench_path, "TABLE_NOISE_MM", (0.5,))
    monkeypatch.setattr(bench_path, "FIT_REPEATS", 3)  # the timings' medians: only their keys are
    monkeypatch.setattr(bench_path, "EVAL_CALLS", 20_000)  # checked here
    out = tmp_path / "bench.json"
    assert cli.main(["bench", "path", "--json", str(out), "--seeds", "1", "--table-seeds", "2"]) == 0
    result = json.loads(out.read_text())
    for key in (
        "max_pos_err_mm",
        "max_ori_err_deg",
        "eval_us_per_pose",
        "fit_ms",
        "noisy_max_pos_err_mm",
    ):
        assert np.isfinite(result[key]), key
    assert set(result["reference_paths"]) == set(REFERENCE_PATHS)
    assert result["reference_paths"]["arc"]["clean"]["endpoint_err_mm"] <= 0.01
    (cell,) = result["spacing_noise_table"]
    assert (cell["path"], cell["spacing_mm"], cell["noise_mm"]) == ("arc", 5.0, 0.5)
    assert cell["waypoints"] == 64 and cell["realisations"] == 2  # 0.314 m every 5 mm
    assert cell["max_pos_err_mm_ratio"] == cell["fit_max_pos_err_mm"] / cell["spline_max_pos_err_mm"]
    assert result["table_cells_fit_worse"] == int(
        cell["max_pos_err_mm_ratio"] > 1.0 or cell["max_ori_err_deg_ratio"] > 1.0
    )
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines[-4].startswith("| path model |") and lines[-4].endswith("|")
    assert lines[-3] == "| path | spacing | σ 0.5 mm |"
    assert lines[-1].startswith("| arc | 5 mm | ") and lines[-1].endswith("° |")
