"""Golden path model: tests/data/golden_path_model.json and its expected evaluations.

The expected values are computed by `reference_evaluate` below, a direct numpy transcription of the
equations in cpp/include/robdvt/path/path_model.h that shares no code with the C++ evaluator or
the fitter. The C++ model must reproduce them to 1e-12 here (through the binding) and in
tests/cpp/test_path_model.cpp (directly), so C++ and Python see the same numbers.

Regenerate both files (only when the model's equations change on purpose):
    python tests/python/test_path_golden.py
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from robdvt.path import fit_path, load_model, load_model_data, save_model
from robdvt.path.io import model_to_json
from robdvt.path.reference import REFERENCE_PATHS

DATA = Path(__file__).resolve().parents[1] / "data"
GOLDEN_MODEL = DATA / "golden_path_model.json"
GOLDEN_EXPECTED = DATA / "golden_path_model_expected.json"
TOLERANCE = 1e-12  # absolute; values are O(1) (m, rad, per unit s), so this is ~1e4 ulp
OUTPUTS = ("position", "position_ds", "orientation", "orientation_ds", "angular_rate_ds")


def _group(
    model: dict, layout_key: str, weights_key: str, s: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """u(s) and du/ds (N, 3) of one kernel group, straight from the JSON fields."""
    layout = model[layout_key]
    n, h, theta, a = layout["count"], layout["h"], layout["theta"], model["modulation_a"]
    weights = np.asarray(model[weights_key]).T  # (n, 3)
    spacing = 1.0 / (n - 1)
    width = h / (spacing * spacing)
    d = s[:, None] - np.arange(n)[None, :] * spacing
    inside = np.abs(d) <= theta / np.sqrt(width)
    psi = np.where(inside, np.exp(-0.5 * width * d * d), 0.0)
    dpsi = -width * d * psi
    num, dnum = psi @ weights, dpsi @ weights
    den, dden = psi.sum(axis=1)[:, None], dpsi.sum(axis=1)[:, None]
    decay = np.exp(-a * (1.0 - s))[:, None]
    m = s[:, None] * (1.0 - decay)
    dm = (1.0 - decay) - a * s[:, None] * decay
    return m * num / den, dm * num / den + m * (dnum * den - num * dden) / den**2


def _hamilton(p: np.ndarray, q: np.ndarray) -> np.ndarray:
    pw, px, py, pz = p.T
    qw, qx, qy, qz = q.T
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=1,
    )


def reference_evaluate(model: dict, s: np.ndarray) -> dict[str, np.ndarray]:
    """F_p, dF_p/ds, F_Q, dF_Q/ds and ω_s at s (in [0, 1]) of a model given as its JSON dict."""
    x0, xg = np.asarray(model["x0"]), np.asarray(model["xg"])
    eq0, eqg, qg = np.asarray(model["eq0"]), np.asarray(model["eqg"]), np.asarray(model["qg"])
    u, du = _group(model, "position_kernels", "weights_position", s)
    position = (1.0 - s)[:, None] * x0 + s[:, None] * xg + u
    position_ds = xg - x0 + du
    v, dv = _group(model, "orientation_kernels", "weights_orientation", s)
    r = 0.5 * ((1.0 - s)[:, None] * eq0 + s[:, None] * eqg + v)
    dr = 0.5 * (eqg - eq0 + dv)
    theta = np.linalg.norm(r, axis=1)
    safe = np.where(theta > 0.0, theta, 1.0)
    sinc = np.where(theta > 0.0, np.sin(theta) / safe, 1.0)
    # d(sinc)/dθ / θ = (θ cos θ − sin θ)/θ³, by its series below θ = 0.1
    t2 = theta * theta
    series = -1 / 3 + t2 * (1 / 30 + t2 * (-1 / 840 + t2 * (1 / 45360 - t2 / 3991680)))
    c = np.where(theta < 0.1, series, (theta * np.cos(theta) - np.sin(theta)) / safe**3)
    r_dr = np.sum(r * dr, axis=1)
    e = np.column_stack([np.cos(theta), sinc[:, None] * r])
    de = np.column_stack([-sinc * r_dr, sinc[:, None] * dr + (c * r_dr)[:, None] * r])
    conjugate = np.array([1.0, -1.0, -1.0, -1.0])
    goal = np.tile(qg, (len(s), 1))
    orientation = _hamilton(e * conjugate, goal)
    orientation_ds = _hamilton(de * conjugate, goal)
    angular = 2.0 * _hamilton(orientation_ds, orientation * conjugate)[:, 1:]
    return {
        "position": position,
        "position_ds": position_ds,
        "orientation": orientation,
        "orientation_ds": orientation_ds,
        "angular_rate_ds": angular,
    }


def golden_s() -> np.ndarray:
    """Both ends, every position- and orientation-kernel centre, and 60 random s."""
    rng = np.random.default_rng(20240101)
    centres = np.concatenate([np.arange(41) / 40, np.arange(81) / 80])
    return np.unique(np.concatenate([[0.0, 1.0], centres, rng.uniform(0.0, 1.0, 60)]))


def regenerate() -> None:
    points, axes = REFERENCE_PATHS["s_curve"].waypoints(300)
    save_model(fit_path(points, axes, source="golden", model_id=7), GOLDEN_MODEL)
    model = json.loads(GOLDEN_MODEL.read_text())
    s = golden_s()
    expected = reference_evaluate(model, s)
    payload = {
        "model": GOLDEN_MODEL.name,
        "s": s.tolist(),
        **{k: v.tolist() for k, v in expected.items()},
    }
    GOLDEN_EXPECTED.write_text(json.dumps(payload, indent=1) + "\n")


@pytest.fixture(scope="module")
def expected() -> dict[str, np.ndarray]:
    return {
        k: np.asarray(v) for k, v in json.loads(GOLDEN_EXPECTED.read_text()).items() if k != "model"
    }


def test_cpp_model_reproduces_golden_evaluations(expected):
    model = load_model(GOLDEN_MODEL)
    s = expected["s"]
    got = {
        "position": model.position(s),
        "position_ds": model.position_ds(s),
        "orientation": model.orientation(s),
        "orientation_ds": model.orientation_ds(s),
        "angular_rate_ds": model.angular_rate_ds(s),
    }
    for key in OUTPUTS:
        np.testing.assert_allclose(got[key], expected[key], rtol=0, atol=TOLERANCE, err_msg=key)


def test_reference_evaluator_reproduces_golden_evaluations(expected):
    """Guards the expected file against edits that no longer follow from the equations."""
    got = reference_evaluate(json.loads(GOLDEN_MODEL.read_text()), expected["s"])
    for key in OUTPUTS:
        np.testing.assert_allclose(got[key], expected[key], rtol=0, atol=TOLERANCE, err_msg=key)


def test_golden_file_round_trips_bit_for_bit():
    data = load_model_data(GOLDEN_MODEL)
    assert model_to_json(data) == GOLDEN_MODEL.read_text()
    assert model_to_json(load_model(GOLDEN_MODEL)) == GOLDEN_MODEL.read_text()


if __name__ == "__main__":
    regenerate()
