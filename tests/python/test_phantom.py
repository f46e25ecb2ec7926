"""robdvt._core phantom binding: spec dicts, error messages, vectorised geometry, oracle path."""

from pathlib import Path

import numpy as np
import pytest

from robdvt import _core

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_SPEC = ROOT / "models" / "phantoms" / "default.yaml"
BAD_SPECS = ROOT / "tests" / "data" / "phantoms"

DESIGN_SPEC = {
    "name": "default-arm",
    "seed": 7,
    "arm": {
        "origin": [0.50, -0.18, 0.0],
        "yaw_deg": 90.0,
        "length": 0.34,
        "radius": [0.045, 0.038],
        "flatten": 0.85,
        "bumps": {"count": 12, "amplitude": 0.003, "width": 0.02},
        "stiffness": 1500.0,
        "damping": 30.0,
    },
    "vein": {
        "id": "vein",
        "radius": 0.003,
        "depth": [0.014, 0.012, 0.018],
        "lateral": [-0.010, 0.006, 0.012],
        "collapse_force": 4.0,
    },
    "other_veins": [],
    "artery": {"radius": 0.0022, "lateral_from_vein": 0.008, "depth_from_vein": 0.004,
               "pulse": 0.07, "heart_rate_bpm": 72.0, "collapse_force": 60.0},
    "thrombi": [{"from": 0.55, "to": 0.70, "residual_open": 0.8, "compliance": 0.0}],
    "coupling_loss": [],
    "ultrasound": {"depth": 0.055, "gain_db": 0.0},
    "stickers": {"start": 0.08, "end": 0.92},
    "sensors": {
        "noise_seed": 0,
        "depth_noise": 0.001,
        "ft": {
            "noise": {"force": 0.02, "torque": 0.002},
            "drift": {"force": 0.005, "torque": 0.0002},
            "initial_bias": [0.4, -0.3, 0.6, 0.01, -0.008, 0.005],
            "bandwidth": 100.0,
        },
        "joint_torque": {"noise": 0.05, "estimate_bandwidth": 30.0},
        "hand_eye_error": {"translation": 0.002, "rotation_deg": 0.5},
    },
    "tissue": {
        "growth": 60.0,
        "relaxation": {"fraction": 0.2, "time_constant": 1.0},
        "variation": {"along": 0.15, "around": 0.10},
    },
    "plant": {
        "ideal": False,
        "friction": {
            "coulomb": [0.273075, 0.43612, 0.32034, 0.6397, 0.41952, 0.151505, 0.282445],
            "velocity": [0.3908, 0.2206, 0.1973, 0.3578, 0.2396, 0.1167, 0.1935],
            "offset": [0.039533, 0.025882, -0.04607, 0.036194, 0.026226, -0.021047, 0.0035526],
            "viscous": [0.0] * 7,
        },
        "rotor_inertia": [0.1514, 0.1514, 0.1156, 0.1156, 0.0514, 0.0514, 0.0514],
        "payload_error": {"mass": 0.005, "com": [0.002, -0.002, 0.004]},
    },
}


@pytest.fixture(scope="module")
def phantom() -> _core.Phantom:
    return _core.Phantom.from_file(DEFAULT_SPEC)


def test_default_spec_dict_is_the_design() -> None:
    assert _core.load_phantom_spec(DEFAULT_SPEC) == DESIGN_SPEC
    assert _core.load_phantom_spec(str(DEFAULT_SPEC)) == DESIGN_SPEC
    assert _core.parse_phantom_spec("") == DESIGN_SPEC
    assert _core.Phantom().spec == DESIGN_SPEC
    assert _core.Phantom(DEFAULT_SPEC).name == "default-arm"


def test_partial_spec_and_yaml_round_trip() -> None:
    phantom = _core.Phantom.from_yaml("seed: 3\narm: {yaw_deg: 30}\nthrombi: []\n", "inline.yaml")
    expected = dict(DESIGN_SPEC, seed=3, thrombi=[], arm=dict(DESIGN_SPEC["arm"], yaw_deg=30.0))
    assert phantom.spec == expected
    assert _core.Phantom.from_yaml(phantom.to_yaml(), "again.yaml").spec == expected


@pytest.mark.parametrize(
    ("file_name", "message"),
    [
        (
            "bad_radius_count.yaml",
            (
                "bad_radius_count.yaml: field 'arm.radius': expected a list of 2 positive numbers, "
                "got 3 items"
            ),
        ),
        (
            "misspelled_field.yaml",
            "misspelled_field.yaml: field 'arm.lenght': unknown field (known: ",
        ),
        (
            "thrombus_reversed.yaml",
            "thrombus_reversed.yaml: field 'thrombi[0].to': must be greater than 'from' (0.55)",
        ),
        ("syntax_error.yaml", "syntax_error.yaml: invalid YAML at line "),
    ],
)
def test_bad_files_raise_value_error_naming_file_and_field(file_name: str, message: str) -> None:
    with pytest.raises(ValueError) as error:
        _core.load_phantom_spec(BAD_SPECS / file_name)
    assert str(error.value).startswith(message)
    with pytest.raises(ValueError) as again:
        _core.Phantom.from_file(BAD_SPECS / file_name)
    assert str(again.value) == str(error.value)
    assert isinstance(error.value, _core.PhantomSpecError)


def test_inline_errors_and_missing_file() -> None:
    with pytest.raises(ValueError, match=r"^inline\.yaml: field 'vein\.depth': must have the same"):
        _core.Phantom.from_yaml("vein: {depth: [0.01, 0.012]}", "inline.yaml")
    with pytest.raises(ValueError, match=r"field 'stickers\.end': must be greater than 'start'"):
        _core.parse_phantom_spec("stickers: {start: 0.5, end: 0.2}")
    missing = BAD_SPECS / "no_such_phantom.yaml"
    with pytest.raises(ValueError, match="cannot open phantom spec '.*no_such_phantom.yaml'"):
        _core.Phantom(missing)


def test_vectorised_surface_queries(phantom: _core.Phantom) -> None:
    x, y = np.meshgrid(np.linspace(0.42, 0.58, 7), np.linspace(-0.2, 0.18, 5))
    heights = phantom.surface_height(x, y)
    assert heights.shape == (5, 7)
    assert heights[2, 3] == pytest.approx(phantom.surface_height(float(x[2, 3]), float(y[2, 3])))
    assert isinstance(phantom.surface_height(0.5, 0.0), float)
    normals = phantom.surface_normal(x, y)
    assert normals.shape == (5, 7, 3)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=-1), 1.0, atol=1e-12)
    assert np.all(normals[..., 2] > 0)
    gradient = phantom.surface_gradient(x, y)
    np.testing.assert_allclose(normals[..., :2], -gradient * normals[..., 2:], atol=1e-12)
    # Broadcasting: one y for a row of x.
    assert phantom.surface_height(np.linspace(0.4, 0.6, 11), 0.0).shape == (11,)
    assert phantom.on_arm(0.5, 0.0) is True
    assert phantom.on_arm(0.3, 0.0) is False
    assert phantom.on_arm(x, y).dtype == bool


def test_anatomy_queries(phantom: _core.Phantom) -> None:
    t = np.linspace(0.0, 1.0, 21)
    centres = phantom.vein_center(t)
    assert centres.shape == (21, 3)
    assert phantom.vein_center(0.5).shape == (3,)
    depth_below_skin = phantom.surface_height(centres[:, 0], centres[:, 1]) - centres[:, 2]
    np.testing.assert_allclose(depth_below_skin[[0, 10, 20]], [0.014, 0.012, 0.018], atol=1e-12)
    np.testing.assert_allclose(depth_below_skin, phantom.vein_depth(t), atol=1e-12)
    np.testing.assert_allclose(phantom.t_of_point(centres), t, atol=1e-12)
    np.testing.assert_allclose(
        phantom.lateral_of_point(centres)[[0, 10, 20]], [-0.010, 0.006, 0.012], atol=1e-12
    )
    offset = phantom.artery_center(t) - centres
    np.testing.assert_allclose(offset @ phantom.lateral_direction, 0.008, atol=1e-12)
    np.testing.assert_allclose(offset[:, 2], -0.004, atol=1e-12)
    open_fraction = phantom.thrombus_residual_open(np.array([0.5, 0.6, 0.69, 0.75]))
    np.testing.assert_array_equal(open_fraction, [1.0, 0.8, 0.8, 1.0])
    start = phantom.sticker_center(True)
    assert phantom.t_of_point(start) == pytest.approx(0.08)
    assert start[2] == phantom.surface_height(start[0], start[1])
    assert phantom.sticker_radius() == 0.006
    assert phantom.vein_radius(0.3) == 0.003
    assert phantom.artery_radius() == 0.0022


def test_oracle_path(phantom: _core.Phantom) -> None:
    points, axes, s = phantom.oracle_path(120)
    assert points.shape == (120, 3)
    assert axes.shape == (120, 3)
    assert s.shape == (120,)
    assert s[0] == 0.0
    assert s[-1] == pytest.approx(1.0, abs=1e-15)
    assert np.all(np.diff(s) > 0)
    np.testing.assert_allclose(
        points[:, 2], phantom.surface_height(points[:, 0], points[:, 1]), atol=1e-15
    )
    np.testing.assert_allclose(
        axes, -phantom.surface_normal(points[:, 0], points[:, 1]), atol=1e-15
    )
    vein = phantom.vein_center(np.linspace(0.08, 0.92, 120))
    offset = vein - points
    along = np.sum(offset * axes, axis=1)
    off_axis = np.linalg.norm(offset - along[:, None] * axes, axis=1)
    assert np.all(along > 0.011)
    assert off_axis.max() < 1e-4  # the probe axis passes within 0.1 mm of the vein centre
    with pytest.raises(ValueError):
        phantom.oracle_path(1)


def test_heightfield_dict_layout(phantom: _core.Phantom, tmp_path: Path) -> None:
    grid = phantom.heightfield(0.002)
    data = grid["data"]
    assert data.dtype == np.float32
    assert data.shape == (grid["nrow"], grid["ncol"])
    assert data.max() == 1.0 and data.min() == 0.0
    cx, cy = grid["center"]
    size = grid["size"]
    rows = [0, grid["nrow"] // 3, grid["nrow"] // 2, grid["nrow"] - 1]
    cols = [0, grid["ncol"] // 2, 2 * grid["ncol"] // 3, grid["ncol"] - 1]
    for r in rows:
        for c in cols:
            x = cx - size[0] + c * grid["cell_size"]
            y = cy - size[1] + r * grid["cell_size"]
            height = grid["base_z"] + data[r, c] * size[2]
            assert height == pytest.approx(phantom.surface_height(x, y), abs=1e-7)
    written = phantom.write_heightfield(tmp_path / "terrain.bin", 0.002)
    raw = (tmp_path / "terrain.bin").read_bytes()
    assert np.frombuffer(raw[:8], dtype=np.int32).tolist() == [written["nrow"], written["ncol"]]
    np.testing.assert_array_equal(
        np.frombuffer(raw[8:], dtype=np.float32).reshape(written["nrow"], written["ncol"]), data
    )
    with pytest.raises(ValueError):
        phantom.heightfield(0.0)


def test_tissue_law_is_fitted_to_the_stated_stiffness_at_6_n(phantom: _core.Phantom) -> None:
    law = phantom.tissue_law
    assert law["reference_force"] == 6.0
    assert law["base_stiffness"] == pytest.approx(1500.0 - 60.0 * 6.0)
    assert phantom.tangent_stiffness(phantom.indentation_at_force(6.0)) == pytest.approx(1500.0)
    forces = np.array([0.5, 3.0, 6.0, 12.0])
    depths = phantom.indentation_at_force(forces)
    np.testing.assert_allclose(phantom.elastic_force(depths), forces, rtol=1e-12)
    assert np.all(np.diff(forces) / np.diff(depths) > 1500.0 * 0.75)  # secants grow with force
    assert np.all(np.diff(np.diff(forces) / np.diff(depths)) > 0.0)
    x, y = np.meshgrid(np.linspace(0.47, 0.53, 5), np.linspace(-0.15, 0.13, 9))
    scale = phantom.stiffness_scale(x, y)
    assert scale.shape == (9, 5) and scale.min() >= 0.75 and scale.max() <= 1.25
    assert np.ptp(scale) > 0.05


def test_ideal_plant_is_a_linear_uniform_spring() -> None:
    ideal = _core.Phantom.from_yaml("plant: {ideal: true}\n", "ideal.yaml")
    assert ideal.spec["plant"]["ideal"] is True
    assert ideal.tissue_law["growth"] == 0.0 and ideal.tissue_law["relaxation_fraction"] == 0.0
    assert ideal.elastic_force(0.004) == pytest.approx(6.0)
    np.testing.assert_array_equal(ideal.stiffness_scale(np.linspace(0.45, 0.55, 4), 0.0), 1.0)
    assert _core.Phantom.from_yaml(ideal.to_yaml(), "again.yaml").spec == ideal.spec


def test_plant_and_sensor_fields_are_validated_by_name() -> None:
    with pytest.raises(ValueError, match=r"^p\.yaml: field 'plant\.friction\.coulomb\[2\]': must be in \[0, 4\.35\]"):
        _core.parse_phantom_spec("plant: {friction: {coulomb: [0.3, 0.4, -1, 0.6, 0.4, 0.2, 0.3]}}", "p.yaml")
    with pytest.raises(ValueError, match=r"field 'sensors\.ft\.bandwidth': must be in \[1, 500\] Hz"):
        _core.parse_phantom_spec("sensors: {ft: {bandwidth: -5}}")
    with pytest.raises(ValueError, match=r"field 'tissue\.growth': leaves no stiffness at zero indentation"):
        _core.parse_phantom_spec("arm: {stiffness: 500}\ntissue: {growth: 100}")


# Issue 20.16: each of these passed validation (the first destabilised MuJoCo: "NaN, Inf or huge
# value in QACC"); each is now refused naming its field and its plausible range.
@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("plant: {friction: {coulomb: [0.273075, 0.43612, 0.32034, 0.6397, 0.41952, 151505, 0.282445]}}",
         r"field 'plant\.friction\.coulomb\[5\]': must be in \[0, 0\.6\] N·m"),
        ("arm: {length: 34}", r"field 'arm\.length': must be in \[0\.1, 0\.6\] m"),
        ("plant: {friction: {viscous: [0, 0, 0, 0, -0.2, 0, 0]}}",
         r"field 'plant\.friction\.viscous\[4\]': must be in \[0, 0\.6\] N·m·s/rad"),
        ("arm: {stiffness: 0.0012}\ntissue: {growth: 0}", r"field 'arm\.stiffness': must be in \[100, 20000\] N/m"),
        ("arm: {origin: [0.5, -0.18, -1.0]}", r"field 'arm\.origin\[2\]': must be in \[-0\.2, 0\.5\] m"),
    ],
)
def test_physical_fields_have_plausible_ranges(text: str, message: str) -> None:
    with pytest.raises(_core.PhantomSpecError, match=message):
        _core.parse_phantom_spec(text, "mutant.yaml")
