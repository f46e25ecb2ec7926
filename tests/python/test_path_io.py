"""Path model transport: JSON files, LCM path_model_t (Python and C++ codecs), CSV files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from robdvt_lcm import path_model_t

from robdvt import _core
from robdvt.path import (
    decode_lcm,
    encode_lcm,
    fit_path,
    load_model,
    load_model_data,
    receive_model,
    save_model,
)
from robdvt.path.io import model_to_json, read_waypoints_csv, write_evaluation_csv
from robdvt.path.reference import REFERENCE_PATHS

GOLDEN = Path(__file__).resolve().parents[1] / "data" / "golden_path_model.json"


@pytest.fixture(scope="module")
def model() -> _core.PathModel:
    return load_model(GOLDEN)


def _same(a: _core.PathModelData, b: _core.PathModelData) -> bool:
    return model_to_json(a) == model_to_json(b)


# ------------------------------------------------------------------------------------------ JSON
def test_json_round_trip_reproduces_the_model(tmp_path, model):
    points, axes = REFERENCE_PATHS["arc"].waypoints(300)
    fitted = fit_path(points, axes, source="optimized", model_id=42)
    save_model(fitted, tmp_path / "model.json")
    loaded = load_model(tmp_path / "model.json")
    assert (loaded.id, loaded.source) == (42, "optimized")
    s = np.linspace(0.0, 1.0, 101)
    np.testing.assert_array_equal(loaded.position(s), fitted.position(s))
    np.testing.assert_array_equal(loaded.orientation(s), fitted.orientation(s))


def _write_golden_variant(tmp_path: Path, edit) -> Path:
    document = json.loads(GOLDEN.read_text())
    edit(document)
    path = tmp_path / "model.json"
    path.write_text(json.dumps(document))
    return path


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (
            lambda d: d["weights_position"][2].pop(),
            "field 'weights_position': expected 3×41 numbers, got 40 in row 2",
        ),
        (lambda d: d.pop("qg"), "field 'qg': missing"),
        (lambda d: d.__setitem__("x0", [0.5, 0.1]), "field 'x0': expected 3 numbers, got 2"),
        (
            lambda d: d["weights_orientation"][0].__setitem__(5, float("nan")),
            "not valid JSON: line 1, column"  # json.dumps writes NaN, not JSON,
        ),
        (lambda d: d.__setitem__("version", 2), "field 'version': unsupported version 2"),
        (
            lambda d: d["position_kernels"].__setitem__("count", 1),
            "field 'position_kernels.count': 1 is outside [2, 256]",
        ),
        (lambda d: d.__setitem__("path_length", 1e-4), "field 'path_length': 0.0001 m is outside"),
        (lambda d: d.__setitem__("xg", [0.9, 0.1, 0.1]), "path: leaves the workspace box"),
        (lambda d: d.__setitem__("qg", [1.0, 0.1, 0.0, 0.0]), "field 'qg': not a unit quaternion"),
    ],
)
def test_bad_model_files_are_rejected_naming_file_and_field(tmp_path, edit, message):
    path = _write_golden_variant(tmp_path, edit)
    with pytest.raises(ValueError) as error:
        load_model(path)
    assert str(error.value).startswith(f"{path}: ")
    assert message in str(error.value)


def test_workspace_is_checked_only_when_given(tmp_path):
    path = _write_golden_variant(tmp_path, lambda d: None)
    narrow = _core.WorkspaceBox([0.3, 0.0, 0.0], [0.7, 0.25, 0.3])
    with pytest.raises(ValueError, match="leaves the workspace box"):
        load_model(path, narrow)
    assert load_model(path, narrow, check_workspace=False).id == 7


def test_missing_and_unparsable_files(tmp_path):
    with pytest.raises(FileNotFoundError, match="no_model.json: cannot read"):
        load_model_data(tmp_path / "no_model.json")
    (tmp_path / "broken.json").write_text('{"format": ')
    with pytest.raises(ValueError, match="broken.json: not valid JSON"):
        load_model_data(tmp_path / "broken.json")


# ------------------------------------------------------------------------------------------- LCM
def test_lcm_round_trip_in_python(model):
    back = decode_lcm(encode_lcm(model, utime=1_000_000))
    assert _same(back, model.data())


def test_the_wire_format_is_lcms_own(model):
    """What the controller's codec encodes, LCM's generated type (lcm-spy, any client) reads."""
    message = path_model_t.decode(encode_lcm(model, utime=5))
    assert message.utime == 5 and message.model_id == model.id and message.source == model.source
    assert message.n_position_kernels == model.position_kernel_count
    assert np.allclose(message.weights_position, model.data().weights_position)


def test_received_models_are_validated(model):
    assert receive_model(encode_lcm(model, utime=0)).id == model.id
    message = path_model_t.decode(encode_lcm(model, utime=0))
    message.weights_position = [list(row) for row in message.weights_position]
    message.weights_position[1][3] = float("nan")
    with pytest.raises(
        ValueError,
        match=r"path_model_t 7 \('golden'\) rejected: .*weights_position.*\[1\]\[3\] is not a finite",
    ):
        receive_model(message.encode())
    message = path_model_t.decode(encode_lcm(model, utime=0))
    message.xg = [1.5, 0.0, 0.1]
    with pytest.raises(ValueError, match="leaves the workspace box"):
        receive_model(message.encode())
    message = path_model_t.decode(encode_lcm(model, utime=0))
    message.n_position_kernels = 1
    message.weights_position = [row[:1] for row in message.weights_position]
    with pytest.raises(ValueError, match="position_kernels.count': 1 is outside"):
        receive_model(message.encode())


def test_garbage_messages_are_rejected_never_crash(model):
    """Truncations and random bytes: a ValueError with a reason, every time."""
    encoded = encode_lcm(model, utime=0)
    rng = np.random.default_rng(5)
    buffers = [encoded[:k] for k in range(0, len(encoded), 97)]
    buffers += [rng.bytes(int(n)) for n in rng.integers(0, 4000, 50)]
    flipped = bytearray(encoded)
    flipped[3] ^= 0xFF  # breaks the fingerprint
    buffers.append(bytes(flipped))
    count_at = 24 + 4 + len("golden") + 1 + 16  # n_position_kernels
    for count in (b"\x7f\xff\xff\xff", b"\xff\xff\xff\xff"):  # 2^31 - 1 and -1
        buffers.append(encoded[:count_at] + count + encoded[count_at + 4 :])
    for buffer in buffers:
        with pytest.raises(ValueError, match="path_model_t"):
            receive_model(buffer)
        with pytest.raises(ValueError):
            _core.path_model_data_from_lcm(buffer)


def test_malformed_data_cannot_be_encoded(model):
    data = model.data()
    data.weights_orientation = np.zeros((3, 10))
    with pytest.raises(ValueError, match="weights_orientation': expected 3×81 numbers, got 30"):
        encode_lcm(data, utime=0)
    with pytest.raises(ValueError, match="weights_orientation"):
        _core.path_model_data_to_lcm(data, 0)


# ------------------------------------------------------------------------------------------- CSV
def _write_csv(path: Path, header: str, rows: list[str]) -> Path:
    path.write_text("\n".join([header, *rows]) + "\n")
    return path


def test_waypoint_csv_reads_points_and_axes(tmp_path):
    path = _write_csv(
        tmp_path / "w.csv", "ax,ay,az,x,y,z", ["0,0,-1,0.5,0.0,0.1", "0,0,-1,0.5,0.1,0.1", ""]
    )
    points, axes = read_waypoints_csv(path)
    np.testing.assert_array_equal(points, [[0.5, 0.0, 0.1], [0.5, 0.1, 0.1]])
    np.testing.assert_array_equal(axes, [[0, 0, -1], [0, 0, -1]])


@pytest.mark.parametrize(
    ("header", "rows", "message"),
    [
        ("x,y,z,ax,ay", ["1,2,3,4,5"] * 2, "w.csv: missing column 'az'"),
        (
            "x,y,z,ax,ay,az",
            ["0.5,0,0.1,0,0,-1", "0.5,abc,0.1,0,0,-1"],
            "w.csv: line 3, column 'y': 'abc' is not a number",
        ),
        (
            "x,y,z,ax,ay,az",
            ["0.5,0,0.1,0,0,-1", "0.5,0,0.1,0,0"],
            "w.csv: line 3: expected 6 fields, got 5",
        ),
        (
            "x,y,z,ax,ay,az",
            ["0.5,0,0.1,0,0,-1", "0.5,0,inf,0,0,-1"],
            "w.csv: line 3, column 'z': 'inf' is not a number",
        ),
        ("x,y,z,ax,ay,az", ["0.5,0,0.1,0,0,-1"], "w.csv: expected at least 2 waypoints, got 1"),
    ],
)
def test_bad_waypoint_csv_names_file_line_and_column(tmp_path, header, rows, message):
    path = _write_csv(tmp_path / "w.csv", header, rows)
    with pytest.raises(ValueError) as error:
        read_waypoints_csv(path)
    assert str(error.value) == f"{tmp_path / message}"


def test_evaluation_csv_has_the_model_values(tmp_path, model):
    table = write_evaluation_csv(tmp_path / "out.csv", model, 11)
    lines = (tmp_path / "out.csv").read_text().splitlines()
    assert lines[0] == "s,x,y,z,qw,qx,qy,qz"
    assert len(lines) == 12
    read = np.loadtxt(tmp_path / "out.csv", delimiter=",", skiprows=1)
    np.testing.assert_allclose(read, table, rtol=1e-11, atol=1e-12)
    np.testing.assert_allclose(read[:, 1:4], model.position(read[:, 0]), atol=1e-12)
    np.testing.assert_allclose(read[:, 4:], model.orientation(read[:, 0]), atol=1e-11)
