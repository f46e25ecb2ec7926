"""fit_path on the reference paths: accuracy, frames, parameterisation, input errors."""

from __future__ import annotations

import numpy as np
import pytest

from robdvt.bench.path import SmoothingSplinePath
from robdvt.geometry import quaternion_to_matrix
from robdvt.path import FitSettings, fit_path, fit_path_samples
from robdvt.path.reference import REFERENCE_PATHS, ReferencePath, distance_to_polyline, path_errors

WAYPOINTS = 300
NOISE_SIGMA = 0.5e-3  # m per axis
NOISE_SEEDS = (0, 1, 2)


@pytest.mark.parametrize("name", REFERENCE_PATHS)
def test_clean_reference_paths_meet_the_targets(name):
    reference = REFERENCE_PATHS[name]
    points, axes = reference.waypoints(WAYPOINTS)
    model = fit_path(points, axes)
    errors = path_errors(model, reference, points[0], points[-1])
    np.testing.assert_array_equal(model.position(0.0), points[0])
    np.testing.assert_array_equal(model.position(1.0), points[-1])
    assert errors.max_pos_err_mm <= 0.3
    assert errors.max_ori_err_deg <= 0.5
    assert abs(errors.path_length_err_mm) <= 0.01


@pytest.mark.parametrize("name", REFERENCE_PATHS)
@pytest.mark.parametrize("seed", NOISE_SEEDS)
def test_noisy_reference_paths_are_smoothed(name, seed):
    """σ = 0.5 mm per axis on every interior waypoint, 1 mm apart (start and end exact).

    Not the issue's 0.3 mm / 0.5°, which hold for clean waypoints only (above): a position kernel
    spans ~7.5 mm here (41 over 0.3 m), so a weight averages ~10 waypoints and the fit keeps
    ~0.25σ of noise across the path; its maximum over ~40 independent kernel spans is ≈0.3-0.45 mm.
    The frame's x axis is the tangent, which differentiates that noise over one and two kernel
    spacings: 0.6-1.7° here, most at the ends where the stencil is one-sided. Measured on these
    seeds: 0.28-0.42 mm and 0.64-1.99°; the bounds leave room for other seeds (10 seeds in
    `robdvt bench path`: up to 0.49 mm and 2.6°), and the RMS error must still be at least 3×
    below the waypoints' (measured 3.5-4.9×).
    """
    reference = REFERENCE_PATHS[name]
    points, axes = reference.noisy_waypoints(WAYPOINTS, NOISE_SIGMA, np.random.default_rng(seed))
    model = fit_path(points, axes)
    errors = path_errors(model, reference, points[0], points[-1])
    np.testing.assert_array_equal(model.position(0.0), points[0])
    np.testing.assert_array_equal(model.position(1.0), points[-1])
    waypoint_error = distance_to_polyline(reference.position(np.linspace(0, 1, 20001)), points)[0]
    fit_error = distance_to_polyline(
        reference.position(np.linspace(0, 1, 20001)), model.position(np.linspace(0, 1, 2001))
    )[0]
    # The fit is at least 3× closer to the true curve than the waypoints are (RMS).
    assert np.sqrt(np.mean(fit_error**2)) <= np.sqrt(np.mean(waypoint_error**2)) / 3.0
    assert errors.max_pos_err_mm <= 0.7
    assert errors.max_ori_err_deg <= 3.5
    # Arc-length re-parameterisation: s_N is the true length, not the noisy polyline's (+50 %).
    assert abs(errors.path_length_err_mm) <= 0.5
    assert np.linalg.norm(np.diff(points, axis=0), axis=1).sum() > 1.3 * model.path_length


@pytest.mark.parametrize("name", REFERENCE_PATHS)
def test_noisy_fit_is_no_worse_than_a_gcv_smoothing_spline(name):
    """Issue 12 item 4, on the seeds above: the worst position and orientation errors of the fit
    are at most those of scipy's GCV smoothing spline per axis on the same waypoints (measured:
    0.38-0.42 mm / 1.3-2.0° against 0.55-0.62 mm / 3.0-4.3°)."""
    reference = REFERENCE_PATHS[name]
    fit, spline = [], []
    for seed in NOISE_SEEDS:
        points, axes = reference.noisy_waypoints(
            WAYPOINTS, NOISE_SIGMA, np.random.default_rng(seed)
        )
        fit.append(path_errors(fit_path(points, axes), reference, points[0], points[-1]))
        spline.append(
            path_errors(SmoothingSplinePath(points, axes), reference, points[0], points[-1])
        )
    for key in ("max_pos_err_mm", "max_ori_err_deg"):
        assert max(getattr(e, key) for e in fit) <= max(getattr(e, key) for e in spline), key


@pytest.mark.parametrize("name", ["straight", "s_curve"])
def test_smoothing_spline_baseline_reproduces_a_clean_curve(name):
    """The baseline is scored fairly: on clean waypoints it reproduces the line exactly and the
    S-curve to 0.02 mm / 0.07° (on the arc its natural end conditions, zero curvature, tilt the
    end frames by 1.3°: that is the method, not the scoring)."""
    reference = REFERENCE_PATHS[name]
    points, axes = reference.waypoints(WAYPOINTS)
    errors = path_errors(SmoothingSplinePath(points, axes), reference, points[0], points[-1])
    assert errors.max_pos_err_mm <= 0.03
    assert errors.max_ori_err_deg <= 0.1
    assert abs(errors.path_length_err_mm) <= 0.01


def test_noise_adaptive_passes_fit_noisy_waypoints_better_than_fixed_passes():
    reference = REFERENCE_PATHS["s_curve"]
    adaptive, fixed = [], []
    for seed in range(4):
        points, axes = reference.noisy_waypoints(
            WAYPOINTS, NOISE_SIGMA, np.random.default_rng(seed)
        )
        for settings, out in (
            (FitSettings(), adaptive),
            (FitSettings(discrepancy_factor=0.0), fixed),
        ):
            out.append(
                path_errors(
                    fit_path(points, axes, settings=settings), reference, points[0], points[-1]
                )
            )
    assert np.mean([e.max_pos_err_mm for e in adaptive]) < 0.9 * np.mean(
        [e.max_pos_err_mm for e in fixed]
    )


def test_single_paper_pass_is_less_accurate_on_clean_curves():
    """Why lwr_passes > 1: the paper's single LWR pass smooths the arc by ~0.07 mm and tilts the
    frames by ~0.6°; three passes reproduce it to ~0.01 mm / 0.1°."""
    reference = REFERENCE_PATHS["arc"]
    points, axes = reference.waypoints(WAYPOINTS)
    single = path_errors(
        fit_path(points, axes, settings=FitSettings(lwr_passes=1)), reference, points[0], points[-1]
    )
    default = path_errors(fit_path(points, axes), reference, points[0], points[-1])
    assert single.max_ori_err_deg > 0.5 > 2 * default.max_ori_err_deg
    assert single.max_pos_err_mm > 3 * default.max_pos_err_mm


def _tangent_x_angle(model, s: np.ndarray) -> np.ndarray:
    """Angle between the frame's x axis and dF_p/ds made perpendicular to the frame's z axis."""
    frames = quaternion_to_matrix(model.orientation(s))
    x, z = frames[:, :, 0], frames[:, :, 2]
    tangent = model.position_ds(s)
    tangent -= np.sum(tangent * z, axis=1)[:, None] * z
    tangent /= np.linalg.norm(tangent, axis=1)[:, None]
    return np.degrees(np.arccos(np.clip(np.sum(x * tangent, axis=1), -1.0, 1.0)))


def test_x_axis_follows_the_local_tangent_not_the_direction_to_the_end():
    points, axes = REFERENCE_PATHS["arc"].waypoints(WAYPOINTS)
    model = fit_path(points, axes)
    s = np.linspace(0.0, 1.0, 501)
    assert _tangent_x_angle(model, s).max() <= 0.5
    # On the 90° arc the chord to the end point is 45° off the tangent at the start.
    frames = quaternion_to_matrix(model.orientation(s[:400]))
    to_end = model.position(1.0) - model.position(s[:400])
    to_end /= np.linalg.norm(to_end, axis=1)[:, None]
    off = np.degrees(np.arccos(np.clip(np.sum(frames[:, :, 0] * to_end, axis=1), -1.0, 1.0)))
    assert off[0] == pytest.approx(45.0, abs=0.5)
    assert off.min() > 9.0


@pytest.mark.parametrize("name", REFERENCE_PATHS)
def test_frames_are_orthonormal_right_handed_with_z_on_the_probe_axis(name):
    points, axes = REFERENCE_PATHS[name].waypoints(WAYPOINTS)
    fit = fit_path_samples(points, axes)
    for quaternions in (
        fit.waypoint_quaternions,
        fit.quaternions,
        fit.model.orientation(np.linspace(0, 1, 1001)),
    ):
        np.testing.assert_allclose(np.linalg.norm(quaternions, axis=1), 1.0, atol=1e-12)
        r = quaternion_to_matrix(quaternions)
        np.testing.assert_allclose(
            np.einsum("nji,njk->nik", r, r), np.broadcast_to(np.eye(3), r.shape), atol=1e-12
        )
        np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-12)
    np.testing.assert_allclose(
        quaternion_to_matrix(fit.waypoint_quaternions)[:, :, 2], axes, atol=1e-12
    )
    # Sign continuity: consecutive sample orientations lie in the same hemisphere.
    assert np.all(np.sum(fit.quaternions[1:] * fit.quaternions[:-1], axis=1) > 0.0)


def _circle(sweep_deg: float, radius: float) -> ReferencePath:
    centre = np.array([0.50, 0.0, 0.10])
    sweep = np.radians(sweep_deg)
    return ReferencePath(
        f"arc{sweep_deg:g}",
        lambda t: centre + radius * np.column_stack([np.cos(sweep * t), np.sin(sweep * t), 0 * t]),
        lambda t: radius * sweep * np.column_stack([-np.sin(sweep * t), np.cos(sweep * t), 0 * t]),
        lambda t: np.tile([0.0, 0.0, -1.0], (len(t), 1)),
    )


def test_frames_turning_past_180_degrees_stay_continuous():
    """A 270° turn: the w ≥ 0 quaternions of the waypoint frames flip sign at 180°; without sign
    continuity e_Q would jump by 2π there."""
    reference = _circle(270.0, 0.08)
    points, axes = reference.waypoints(400)
    model = fit_path(points, axes)
    errors = path_errors(model, reference, points[0], points[-1])
    assert errors.max_pos_err_mm <= 0.3
    assert errors.max_ori_err_deg <= 0.5
    s = np.linspace(0.0, 1.0, 2001)
    q = model.orientation(s)
    assert np.all(np.sum(q[1:] * q[:-1], axis=1) > 0.999)


def test_short_paths_get_enough_samples_per_kernel():
    reference = _circle(90.0, 0.01)  # 15.7 mm: 1 mm resampling would leave kernels without samples
    points, axes = reference.waypoints(5)
    fit = fit_path_samples(points, axes)
    assert len(fit.s) >= 3 * 80
    assert path_errors(fit.model, reference, points[0], points[-1]).max_pos_err_mm < 0.3


def test_sparse_waypoints_are_resampled_linearly():
    points, axes = REFERENCE_PATHS["straight"].waypoints(4)  # 0.1 m gaps
    fit = fit_path_samples(points, axes)
    gaps = np.linalg.norm(np.diff(fit.points, axis=0), axis=1)
    assert gaps.max() <= 1e-3 + 1e-12
    np.testing.assert_allclose(
        fit.points[np.searchsorted(fit.s, fit.waypoint_s)], points, atol=1e-15
    )


def test_duplicate_waypoints_are_dropped():
    points, axes = REFERENCE_PATHS["straight"].waypoints(50)
    doubled = fit_path_samples(np.repeat(points, 2, axis=0), np.repeat(axes, 2, axis=0))
    single = fit_path_samples(points, axes)
    np.testing.assert_allclose(
        doubled.model.position(np.linspace(0, 1, 11)),
        single.model.position(np.linspace(0, 1, 11)),
        atol=1e-15,
    )


def test_derivatives_agree_with_finite_differences_through_the_binding():
    points, axes = REFERENCE_PATHS["s_curve"].waypoints(WAYPOINTS)
    model = fit_path(points, axes)
    s = np.array([0.1234, 0.3711, 0.5555, 0.8080])
    h = 1e-6
    dp = (model.position(s + h) - model.position(s - h)) / (2 * h)
    dq = (model.orientation(s + h) - model.orientation(s - h)) / (2 * h)
    np.testing.assert_allclose(model.position_ds(s), dp, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(model.orientation_ds(s), dq, rtol=1e-6, atol=1e-7)


def test_closest_s_is_vectorised_and_finds_the_foot_point():
    points, axes = REFERENCE_PATHS["arc"].waypoints(WAYPOINTS)
    model = fit_path(points, axes)
    s = np.linspace(0.05, 0.95, 19)
    normal = np.cross(model.position_ds(s), [0.0, 0.0, 1.0])
    normal /= np.linalg.norm(normal, axis=1)[:, None]
    query = model.position(s) + 0.003 * normal
    np.testing.assert_allclose(model.closest_s(query), s, atol=1e-6)
    np.testing.assert_allclose(model.closest_s(query, hint=0.5, window=0.5), s, atol=1e-6)
    assert model.closest_s(query[3]) == pytest.approx(s[3], abs=1e-6)


@pytest.mark.parametrize(
    ("points", "axes", "message"),
    [
        (np.zeros((3, 2)), np.zeros((3, 2)), "points: expected shape (N, 3)"),
        (np.zeros((3, 3)), np.zeros((2, 3)), "axes: expected shape (3, 3)"),
        (
            [[0.5, 0, 0.1], [0.5, np.nan, 0.1], [0.5, 0.1, 0.1]],
            [[0, 0, -1]] * 3,
            "points: waypoint 1 is not finite",
        ),
        (
            [[0.5, 0, 0.1], [0.5, 0.05, 0.1], [0.5, 0.1, 0.1]],
            [[0, 0, -1], [0, 0, 0], [0, 0, -1]],
            "waypoint 1 has a zero probe-axis",
        ),
        (
            [[0.5, 0, 0.1], [0.5, 0.05, 0.1], [0.5, 0.1, 0.1]],
            [[0, 1, 0]] * 3,
            "probe axis is parallel to the path tangent",
        ),
        ([[0.5, 0, 0.1], [0.5, 0.001, 0.1]], [[0, 0, -1]] * 2, "less than the minimum path length"),
        ([[0.5, 0, 0.1], [0.5, 0, 0.1]], [[0, 0, -1]] * 2, "need at least two distinct waypoints"),
    ],
)
def test_bad_waypoints_are_rejected_with_a_reason(points, axes, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        fit_path(np.asarray(points, dtype=float), np.asarray(axes, dtype=float))


def test_noisy_waypoints_tilt_the_probe_axis_by_the_given_angle():
    """The bench's probe-axis noise: unit axes tilted by σ per perpendicular direction (the tilt
    angle's mean square is 2σ² for small σ), the ends exact only with exact_ends."""
    reference = REFERENCE_PATHS["s_curve"]
    clean_points, clean_axes = reference.waypoints(4000)
    sigma, axis_sigma = 0.5e-3, 5e-3
    for exact_ends in (True, False):
        points, axes = reference.noisy_waypoints(
            4000, sigma, np.random.default_rng(7), axis_sigma=axis_sigma, exact_ends=exact_ends
        )
        np.testing.assert_allclose(np.linalg.norm(axes, axis=1), 1.0, atol=1e-12)
        tilt = np.arccos(np.clip(np.sum(axes * clean_axes, axis=1), -1.0, 1.0))
        offset = np.linalg.norm(points - clean_points, axis=1)
        interior = slice(1, -1)
        # 4000 samples: the mean squares are within ±10 % of 2σ² (tilt) and 3σ² (position).
        assert np.mean(tilt[interior] ** 2) == pytest.approx(2 * axis_sigma**2, rel=0.1)
        assert np.mean(offset[interior] ** 2) == pytest.approx(3 * sigma**2, rel=0.1)
        ends_exact = tilt[[0, -1]].max() == 0.0 and offset[[0, -1]].max() == 0.0
        assert ends_exact == exact_ends
