"""The Panda model generator, its committed outputs and the KdlModel binding."""

from __future__ import annotations

import functools
import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from robdvt import _core

REPO_ROOT = Path(__file__).resolve().parents[2]
GENERATOR = REPO_ROOT / "models/panda/generate_panda_models.py"
URDF = REPO_ROOT / "models/panda/panda.urdf"

# Franka's published modified-DH table, typed in independently of the generator:
# (a_{i-1} m, d_i m, alpha_{i-1} rad), then the flange d = 0.107 m.
PUBLISHED_DH = [
    (0.0, 0.333, 0.0),
    (0.0, 0.0, -np.pi / 2),
    (0.0, 0.316, np.pi / 2),
    (0.0825, 0.0, np.pi / 2),
    (-0.0825, 0.384, -np.pi / 2),
    (0.0, 0.0, np.pi / 2),
    (0.088, 0.0, np.pi / 2),
]
FLANGE_D = 0.107
TCP_BEYOND_FLANGE = 0.170  # m along z_F; P's axes are the flange's


@functools.cache
def load_generator():
    spec = importlib.util.spec_from_file_location("generate_panda_models", GENERATOR)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses resolve annotations through sys.modules
    spec.loader.exec_module(module)
    return module


def mdh(a: float, d: float, alpha: float, theta: float) -> np.ndarray:
    """Craig's modified DH: Rx(alpha) Tx(a) Rz(theta) Tz(d)."""
    ca, sa, ct, st = np.cos(alpha), np.sin(alpha), np.cos(theta), np.sin(theta)
    return np.array([
        [ct, -st, 0.0, a],
        [st * ca, ct * ca, -sa, -sa * d],
        [st * sa, ct * sa, ca, ca * d],
        [0.0, 0.0, 0.0, 1.0],
    ])


def dh_probe_pose(q: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    for (a, d, alpha), theta in zip(PUBLISHED_DH, q):
        T = T @ mdh(a, d, alpha, theta)
    return T @ mdh(0.0, FLANGE_D + TCP_BEYOND_FLANGE, 0.0, 0.0)


def quaternion_to_matrix(w: float, x: float, y: float, z: float) -> np.ndarray:
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def test_committed_models_are_what_the_generator_writes():
    result = subprocess.run([sys.executable, str(GENERATOR), "--check"], check=False,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr


def test_check_reports_a_stale_file(tmp_path, monkeypatch):
    generator = load_generator()
    stale = tmp_path / "panda.urdf"
    stale.write_text("<robot/>\n")
    monkeypatch.setattr(generator, "URDF_PATH", stale)
    assert generator.main(["--check"]) == 1
    assert stale.read_text() == "<robot/>\n"  # --check never writes


def test_every_body_inertia_is_physically_valid():
    generator = load_generator()
    bodies = generator.all_inertials()
    assert len(bodies) == 11  # 7 links + F/T sensor, probe, camera, handle
    for name, inertial in bodies.items():
        generator.check_inertial(name, inertial)
    assert bodies["probe"].mass + bodies["camera_link"].mass == pytest.approx(0.32)


def test_inertia_check_rejects_an_impossible_body():
    generator = load_generator()
    rod = generator.Inertial(1.0, (0.0, 0.0, 0.0), np.diag([0.1, 0.1, 0.3]))  # 0.1 + 0.1 < 0.3
    with pytest.raises(ValueError, match="triangle"):
        generator.check_inertial("rod", rod)
    with pytest.raises(ValueError, match="positive definite"):
        generator.check_inertial("flat", generator.Inertial(1.0, (0, 0, 0), np.diag([0.1, 0.1, 0])))


def test_binding_pose_matches_hand_computed_dh():
    model = _core.KdlModel(str(URDF))
    limits = _core.panda_limits()
    rng = np.random.default_rng(7)
    configurations = [np.zeros(7), limits["ready_pose"]]
    configurations += [rng.uniform(limits["q_min"], limits["q_max"]) for _ in range(5)]
    for q in configurations:
        position, quaternion = model.pose(q)
        expected = dh_probe_pose(q)
        np.testing.assert_allclose(position, expected[:3, 3], rtol=0, atol=1e-12)
        assert np.linalg.norm(quaternion) == pytest.approx(1.0)
        np.testing.assert_allclose(quaternion_to_matrix(*quaternion), expected[:3, :3],
                                   rtol=0, atol=1e-12)


def test_binding_dynamics_shapes_and_symmetry():
    model = _core.KdlModel(str(URDF))
    q = _core.panda_limits()["ready_pose"]
    assert model.jacobian(q).shape == (6, 7)
    mass = model.mass_matrix(q)
    np.testing.assert_allclose(mass, mass.T, rtol=0, atol=1e-12)
    assert np.linalg.eigvalsh(mass).min() > 0
    np.testing.assert_allclose(model.coriolis(q, np.zeros(7)), np.zeros(7), atol=1e-12)
    np.testing.assert_allclose(model.flange_to_frame("probe_tcp")[:3, 3], [0, 0, 0.17], atol=1e-12)
    with pytest.raises(TypeError):  # q must have 7 elements
        model.gravity(np.zeros(6))


def test_missing_urdf_names_the_path():
    with pytest.raises(RuntimeError, match="no_such.urdf"):
        _core.KdlModel("models/panda/no_such.urdf")


def test_limits_equal_the_generator_table():
    generator = load_generator()
    limits = _core.panda_limits()
    expected = {
        "q_min": generator.Q_MIN,
        "q_max": generator.Q_MAX,
        "dq_max": generator.DQ_MAX,
        "tau_max": generator.TAU_MAX,
        "tau_rate_max": generator.TAU_RATE_MAX,
        "ready_pose": generator.READY_POSE,
    }
    assert set(limits) == set(expected)
    for key, values in expected.items():
        np.testing.assert_array_equal(limits[key], np.array(values), err_msg=key)
    np.testing.assert_allclose(limits["ready_pose"],
                               [0, -np.pi / 4, 0, -3 * np.pi / 4, 0, np.pi / 2, np.pi / 4])
    np.testing.assert_array_equal(limits["tau_max"], [87, 87, 87, 87, 12, 12, 12])
