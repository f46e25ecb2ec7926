"""fit_path on the reference paths: accuracy, frames, parameterisation, input errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from robdvt import _core
from robdvt.bench.path import SmoothingSplinePath
from robdvt.geometry import quaternion_to_matrix
from robdvt.path import FitSettings, fit_path, fit_path_samples
from robdvt.path.fit import GroupFit, _fit_group, _penalty, density_weights, design
from robdvt.path.reference import REFERENCE_PATHS, ReferencePath, distance_to_polyline, path_errors

WAYPOINTS = 300
NOISE_SIGMA = 0.5e-3  # m per axis
NOISE_SEEDS = (0, 1, 2)
DATA = Path(__file__).resolve().parents[1] / "data"


@pytest.mark.parametrize("name", REFERENCE_PATHS)
def test_clean_reference_paths_meet_the_targets(name):
    """Issue 25.4's clean target, 0.02 mm / 0.05° (measured: ≤ 0.004 mm / 0.011°, the ends within
    0.004 mm of the first and last waypoint)."""
    reference = REFERENCE_PATHS[name]
    points, axes = reference.waypoints(WAYPOINTS)
    errors = path_errors(fit_path(points, axes), reference, points[0], points[-1])
    assert errors.max_pos_err_mm <= 0.02
    assert errors.max_ori_err_deg <= 0.05
    assert errors.endpoint_err_mm <= 0.01
    assert abs(errors.path_length_err_mm) <= 0.01


@pytest.mark.parametrize("name", REFERENCE_PATHS)
@pytest.mark.parametrize("seed", NOISE_SEEDS)
def test_noisy_reference_paths_are_smoothed(name, seed):
    """σ = 0.5 mm per axis on every interior waypoint, 1 mm apart (start and end exact; the fit
    smooths them like any other waypoint). Measured on these seeds: 0.12-0.46 mm and 0.01-0.86°,
    the RMS error 4.4-10.8× below the waypoints', s_N within 0.47 mm; the bounds leave room for
    other seeds, and the RMS error must be at least 3× below the waypoints'."""
    reference = REFERENCE_PATHS[name]
    points, axes = reference.noisy_waypoints(WAYPOINTS, NOISE_SIGMA, np.random.default_rng(seed))
    model = fit_path(points, axes)
    errors = path_errors(model, reference, points[0], points[-1])
    waypoint_error = distance_to_polyline(reference.position(np.linspace(0, 1, 20001)), points)[0]
    fit_error = distance_to_polyline(
        reference.position(np.linspace(0, 1, 20001)), model.position(np.linspace(0, 1, 2001))
    )[0]
    assert np.sqrt(np.mean(fit_error**2)) <= np.sqrt(np.mean(waypoint_error**2)) / 3.0
    assert errors.max_pos_err_mm <= 0.7
    assert errors.max_ori_err_deg <= 2.0
    # Foot-point re-parameterisation: s_N is the true length, not the noisy polyline's (+50 %).
    assert abs(errors.path_length_err_mm) <= 0.7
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


def test_gcv_smooths_noisy_waypoints_more_than_clean_ones():
    """The smoothing follows the data: on the same S-curve the degrees of freedom GCV leaves drop
    from ~160 (clean: nearly interpolated) to ~10 (σ = 0.5 mm), and each choice beats the other's
    smoothing on its own data by at least 2× in the worst position error."""
    reference = REFERENCE_PATHS["s_curve"]
    clean_points, clean_axes = reference.waypoints(WAYPOINTS)
    noisy_points, noisy_axes = reference.noisy_waypoints(
        WAYPOINTS, NOISE_SIGMA, np.random.default_rng(0)
    )
    clean = fit_path_samples(clean_points, clean_axes)
    noisy = fit_path_samples(noisy_points, noisy_axes)
    assert clean.position_smoothing.degrees_of_freedom > 10 * noisy.position_smoothing.degrees_of_freedom

    truth = reference.position(np.linspace(0.0, 1.0, 20001))

    def error(points, fit, at):
        """Worst distance (mm) to the truth of a position fit to `points` at fit's s, with the
        kernel count, penalty order and ρ that GCV chose for `at`."""
        chosen = at.position_smoothing
        settings = FitSettings(
            kernel_counts=(chosen.kernels,), penalty_orders=(chosen.penalty_order,),
            smoothing=chosen.smoothing,
        )
        curve = GroupFit.choose(fit.s, points, settings).value(np.linspace(0.0, 1.0, 2001))
        return 1e3 * distance_to_polyline(truth, curve)[0].max()

    assert error(clean_points, clean, noisy) > 2 * error(clean_points, clean, clean)
    assert error(noisy_points, noisy, clean) > 2 * error(noisy_points, noisy, noisy)


def test_gcv_shortcut_matches_the_hat_matrix_built_explicitly():
    """The eigendecomposition's trace H, residual and coefficients (module docstring) against
    H = X (G + λP)⁻¹ Xᵀ formed densely, on a small noisy problem."""
    s = np.sort(np.random.default_rng(3).uniform(0.0, 1.0, 40))
    s[[0, -1]] = 0.0, 1.0
    values = np.column_stack([np.sin(3 * s), s**2, np.cos(s)])
    values += np.random.default_rng(4).normal(0.0, 0.01, values.shape)
    cfg = FitSettings(kernel_counts=(11,), penalty_orders=(2,), smoothing=1e-3)
    layout = _core.PathKernelLayout(11, cfg.h, cfg.theta)
    fit = _fit_group(s, values, layout, 2, cfg)
    x = design(s, layout, cfg.modulation_a) @ np.eye(13)
    penalty = _penalty(11, cfg.h, cfg.theta, cfg.modulation_a, 2)
    gram = x.T @ x
    scale = np.trace(gram) / np.trace(penalty)
    rho = cfg.smoothing
    system = gram + rho * scale * penalty  # λ = ρ·trace G/trace P
    hat = x @ np.linalg.solve(system, x.T)
    np.testing.assert_allclose(fit.smoothing.degrees_of_freedom, np.trace(hat), rtol=1e-9)
    np.testing.assert_allclose(x @ fit.coefficients, hat @ values, atol=1e-10)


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
    for quaternions in (fit.quaternions, fit.model.orientation(np.linspace(0, 1, 1001))):
        np.testing.assert_allclose(np.linalg.norm(quaternions, axis=1), 1.0, atol=1e-12)
        r = quaternion_to_matrix(quaternions)
        np.testing.assert_allclose(
            np.einsum("nji,njk->nik", r, r), np.broadcast_to(np.eye(3), r.shape), atol=1e-12
        )
        np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-12)
    np.testing.assert_allclose(
        quaternion_to_matrix(fit.quaternions)[:, :, 2], axes, atol=1e-12
    )
    # Sign continuity: consecutive waypoint frames lie in the same hemisphere.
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


def test_a_short_path_of_few_waypoints_is_interpolated():
    """5 waypoints on a 15.7 mm arc: too few for GCV to tell noise from shape, so the fit passes
    through them (measured 0.02 mm off the arc between them)."""
    reference = _circle(90.0, 0.01)
    points, axes = reference.waypoints(5)
    fit = fit_path_samples(points, axes)
    np.testing.assert_allclose(fit.model.position(fit.s), points, atol=1e-6)
    assert path_errors(fit.model, reference, points[0], points[-1]).max_pos_err_mm < 0.3


def test_sparse_waypoints_are_bridged_by_the_least_curved_curve():
    """Waypoints 100 mm apart on a line give the line; 30 mm apart on the arc, a curve within
    0.1 mm of it (measured 0.064 mm; straight chords sag by 0.62 mm)."""
    points, axes = REFERENCE_PATHS["straight"].waypoints(4)
    line = path_errors(fit_path(points, axes), REFERENCE_PATHS["straight"], points[0], points[-1])
    assert line.max_pos_err_mm <= 1e-6
    points, axes = REFERENCE_PATHS["arc"].waypoints(11)
    arc = path_errors(fit_path(points, axes), REFERENCE_PATHS["arc"], points[0], points[-1])
    assert arc.max_pos_err_mm <= 0.1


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


def test_waypoints_share_their_weight_within_a_millimetre_of_path():
    # Along x (mm): 0, 0.2, 0.4, 0.8 and 5.8; each counts the waypoints within ±0.5 mm of it.
    points = np.array([[0.0, 0, 0], [0.0002, 0, 0], [0.0004, 0, 0], [0.0008, 0, 0], [0.0058, 0, 0]])
    np.testing.assert_allclose(density_weights(points, 1e-3), [1 / 3, 1 / 3, 1 / 4, 1 / 2, 1.0])
    np.testing.assert_allclose(density_weights(points, 0.0), 1.0)


def test_a_planned_fine_path_of_dense_vein_centres_is_not_overfitted():
    """861 vein centres of a planning sweep of the default phantom (with their skin-normal probe
    axes), 0.3 mm apart and clustered where the sweep slowed: unbinned, GCV overfits their
    correlated errors (orientation weights beyond the controller's ±100 rad); weighted by their
    density (a millimetre of path counts as one waypoint), the weights stay within 10 rad (measured 8.4) and the frame turns by at most
    3° per mm of path (measured 1.6°)."""
    table = np.loadtxt(DATA / "fine_vein_centres.csv", delimiter=",", skiprows=1)
    points, axes = table[:, :3], table[:, 3:]
    with pytest.raises(ValueError, match="weights_orientation"):
        fit_path(points, axes, settings=FitSettings(correlation_length=0.0))
    model = fit_path(points, axes)
    assert np.abs(np.asarray(model.data().weights_orientation)).max() <= 10.0
    s = np.linspace(0.0, 1.0, 3001)
    q = model.orientation(s)
    turn = np.degrees(2.0 * np.arccos(np.clip(np.abs(np.sum(q[1:] * q[:-1], axis=1)), 0.0, 1.0)))
    assert (turn / (np.diff(s) * model.path_length * 1e3)).max() <= 3.0
