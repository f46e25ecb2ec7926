"""Arc-length 6D path fitting (paper Sec. IV-A, Alg. 1), producing a `robdvt._core.PathModel`.

Steps, all vectorised over the samples:

1. Linear resampling: every gap between consecutive waypoints longer than the spacing gets evenly
   spaced points (spacing `delta_p`, 1 mm, or finer on short paths so that each orientation kernel
   sees `min_samples_per_kernel` samples).
2. Normalised arc length s (Eq. 3 with distances, not squared distances) and path length s_N.
3. Position: F_p(s) per Eq. 6 by locally weighted regression, axis by axis.
4. Arc-length re-parameterisation (ours): s and s_N are re-measured along the fitted curve and the
   position refitted, so that noisy waypoints, whose zigzag inflates the polyline length, still give
   s = normalised arc length and the true s_N (the controller's scan speed is v_s = s_N·ds/dt).
5. Frames at the waypoints: z = probe axis, x = the local tangent of F_p projected
   perpendicular to z, y = z × x. (The authors' code took the direction to the end point instead.)
   The tangent is the mean of the derivatives at s of two parabolas through F_p, at s − kΔc, s,
   s + kΔc for k = 1 and 2 (Δc the position-kernel spacing; shifted inwards at the ends):
   differences over whole kernel spacings cancel the small periodic ripple that normalised kernels
   put on dF_p/ds, which would otherwise wobble the probe about its axis by up to ~1° on curved
   paths, and the wider stencil halves the noise a noisy fit leaves on the tangent where it is
   largest, at the ends, whose stencil extrapolates (on 0.5 mm waypoint noise the worst frame
   error drops from 3.5° to 2.6°; clean curves stay within 0.35°).
6. Slerp of the waypoint orientations onto the resampled points, sign continuity, e_Q =
   2·log(Q_g ⊗ conj(Q)) about the goal Q_g (the last orientation), and F_Q(s) per Eq. 8 by locally
   weighted regression.

Locally weighted regression is the paper's: each weight is the ψ_i-weighted least-squares fit of
f ≈ w_i·M(s). One pass smooths curved paths by up to 0.15 mm and 1.5°, so further passes fit the
residual the same way, up to `lwr_passes` in all (1 reproduces the paper's single pass). Passes are
iterative regularisation: on noisy waypoints each one also fits more noise, so they stop as soon as
the residual at the waypoints is down to the noise level estimated from the waypoints themselves
(the discrepancy principle); clean waypoints get every pass, noisy ones the paper's smoothing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robdvt import _core
from robdvt.geometry import (
    matrix_to_quaternion,
    probe_frames,
    quaternion_conjugate,
    quaternion_log,
    quaternion_multiply,
    sign_continuous,
    slerp,
)

DUPLICATE_DISTANCE = 1e-7  # m: consecutive waypoints closer than this are one waypoint
MAX_WAYPOINTS = 100_000
# The waypoint polyline may zigzag (noise), but not by more than this over the longest path: the
# resampling holds one sample per delta_p of it.
MAX_POLYLINE_RATIO = 10.0
TANGENT_STENCILS = np.array([1.0, 2.0])  # half-widths of the tangent parabolas, kernel spacings


@dataclass(frozen=True)
class FitSettings:
    """Parameters of Alg. 1 (defaults: the paper's, h = 3, theta = 3.5, 41/81 kernels)."""

    delta_p: float = 1e-3  # m, resampling distance threshold
    position_kernels: int = 41
    orientation_kernels: int = 81
    h: float = 3.0
    theta: float = 3.5
    modulation_a: float = 2.0
    lwr_passes: int = 3  # at most; fewer on noisy waypoints (see the module docstring)
    # Residual/noise ratio at which LWR passes stop (0: never stop early). noise_level() sees only
    # the noise across the path (noise along it moves s with the point), √(2/3) of it, so a fit
    # down to pure noise has a ratio ≈ 1.2.
    discrepancy_factor: float = 1.25
    arc_length_passes: int = 1
    min_samples_per_kernel: float = 3.0


@dataclass
class PathFit:
    """A fitted model with the samples it was fitted to (for plots and diagnostics)."""

    model: _core.PathModel
    s: np.ndarray  # (K,) normalised arc length of the resampled samples
    points: np.ndarray  # (K, 3) resampled positions, m
    quaternions: np.ndarray  # (K, 4) target orientations of the samples, w x y z
    waypoint_s: np.ndarray  # (N,) s of the waypoints kept (consecutive duplicates dropped)
    waypoint_quaternions: np.ndarray  # (N, 4) frames built at the waypoints, w x y z
    polyline_length: float  # m, length of the waypoint polyline (Eq. 3 before re-parameterisation)


def fit_path(
    points: np.ndarray,
    axes: np.ndarray,
    *,
    source: str = "coarse",
    model_id: int = 0,
    settings: FitSettings | None = None,
    workspace: _core.WorkspaceBox | None = None,
) -> _core.PathModel:
    """Fits the 6D path model to waypoints (N, 3) in B (m) and probe-axis vectors (N, 3); with a
    `workspace`, every waypoint must lie inside it."""
    return fit_path_samples(
        points, axes, source=source, model_id=model_id, settings=settings, workspace=workspace
    ).model


def fit_path_samples(
    points: np.ndarray,
    axes: np.ndarray,
    *,
    source: str = "coarse",
    model_id: int = 0,
    settings: FitSettings | None = None,
    workspace: _core.WorkspaceBox | None = None,
) -> PathFit:
    """As fit_path, also returning the resampled samples and their target orientations."""
    cfg = settings or FitSettings()
    _check_settings(cfg)
    waypoints, probe_axes = checked_waypoints(points, axes, workspace)
    gaps = np.linalg.norm(np.diff(waypoints, axis=0), axis=1)
    polyline_length = float(gaps.sum())
    if polyline_length > MAX_POLYLINE_RATIO * _core.PATH_MAX_LENGTH:
        raise ValueError(
            f"waypoints span a polyline of {polyline_length:.4g} m, more than "
            f"{MAX_POLYLINE_RATIO:g} × the longest path ({_core.PATH_MAX_LENGTH:g} m)"
        )
    if polyline_length < _core.PATH_MIN_LENGTH:
        raise ValueError(
            f"waypoints span {polyline_length * 1e3:.2f} mm, less than the minimum path length"
        )
    spacing = min(
        cfg.delta_p, polyline_length / ((cfg.orientation_kernels - 1) * cfg.min_samples_per_kernel)
    )
    pieces = np.maximum(np.ceil(gaps / spacing).astype(np.int64), 1)
    segment, fraction, first = _resampling(pieces)
    samples = waypoints[segment] + fraction[:, None] * (waypoints[segment + 1] - waypoints[segment])
    samples = np.vstack([samples, waypoints[-1]])

    chords = np.linalg.norm(np.diff(samples, axis=0), axis=1)
    s, path_length = _normalised_cumulative(chords)
    position_layout = _core.PathKernelLayout(cfg.position_kernels, cfg.h, cfg.theta)
    orientation_layout = _core.PathKernelLayout(cfg.orientation_kernels, cfg.h, cfg.theta)
    position_noise = cfg.discrepancy_factor * noise_level(s[first], waypoints)
    position_weights = lwr_fit(
        s, samples, position_layout, cfg.modulation_a, cfg.lwr_passes, first, position_noise
    )
    data = _core.PathModelData()
    data.id = model_id
    data.source = source
    data.modulation_a = cfg.modulation_a
    data.position_kernels = position_layout
    data.orientation_kernels = orientation_layout
    data.weights_orientation = np.zeros((3, cfg.orientation_kernels))
    data.x0 = samples[0]
    data.xg = samples[-1]
    data.path_length = path_length
    data.weights_position = position_weights
    model = _core.PathModel(data)
    for _ in range(cfg.arc_length_passes):
        fitted = model.position(s)
        s, data.path_length = _normalised_cumulative(
            np.linalg.norm(np.diff(fitted, axis=0), axis=1)
        )
        data.weights_position = lwr_fit(
            s, samples, position_layout, cfg.modulation_a, cfg.lwr_passes, first, position_noise
        )
        model = _core.PathModel(data)

    waypoint_s = s[first]
    tangents = kernel_scale_tangent(model, waypoint_s)
    frames = probe_frames(tangents, probe_axes)
    waypoint_q = sign_continuous(matrix_to_quaternion(frames))
    quaternions = np.vstack(
        [slerp(waypoint_q[segment], waypoint_q[segment + 1], fraction), waypoint_q[-1]]
    )
    goal = quaternions[-1]
    e_q = 2.0 * quaternion_log(quaternion_multiply(goal, quaternion_conjugate(quaternions)))
    orientation_noise = cfg.discrepancy_factor * noise_level(s[first], e_q[first])
    data.weights_orientation = lwr_fit(
        s, e_q, orientation_layout, cfg.modulation_a, cfg.lwr_passes, first, orientation_noise
    )
    data.eq0 = e_q[0]
    data.eqg = e_q[-1]
    data.qg = goal
    return PathFit(
        model=_core.PathModel(data),
        s=s,
        points=samples,
        quaternions=quaternions,
        waypoint_s=waypoint_s,
        waypoint_quaternions=waypoint_q,
        polyline_length=polyline_length,
    )


def _check_settings(cfg: FitSettings) -> None:
    if not cfg.delta_p > 0.0:
        raise ValueError(f"delta_p: must be > 0, got {cfg.delta_p}")
    if not cfg.min_samples_per_kernel > 0.0:
        raise ValueError(f"min_samples_per_kernel: must be > 0, got {cfg.min_samples_per_kernel}")
    if cfg.lwr_passes < 1 or cfg.arc_length_passes < 0:
        raise ValueError(
            f"lwr_passes ≥ 1 and arc_length_passes ≥ 0, got {cfg.lwr_passes}, {cfg.arc_length_passes}"
        )
    if not cfg.discrepancy_factor >= 0.0:
        raise ValueError(f"discrepancy_factor: must be ≥ 0, got {cfg.discrepancy_factor}")


def checked_waypoints(
    points: np.ndarray, axes: np.ndarray, workspace: _core.WorkspaceBox | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Waypoints (N, 3) with consecutive duplicates dropped and unit probe axes; ValueError naming
    the first bad waypoint (its index in the input). Every waypoint must lie inside `workspace`
    (when given) and within the longest path of the first."""
    p = np.asarray(points, dtype=float)
    a = np.asarray(axes, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points: expected shape (N, 3), got {p.shape}")
    if a.shape != p.shape:
        raise ValueError(f"axes: expected shape {p.shape} like the points, got {a.shape}")
    if len(p) > MAX_WAYPOINTS:
        raise ValueError(f"points: {len(p)} waypoints, more than {MAX_WAYPOINTS}")
    for name, values in (("points", p), ("axes", a)):
        bad = np.flatnonzero(~np.isfinite(values).all(axis=1))
        if bad.size:
            raise ValueError(f"{name}: waypoint {bad[0]} is not finite")
    if workspace is not None and (outside := outside_workspace(p, workspace)).size:
        k = outside[0]
        raise ValueError(f"points: waypoint {k} {workspace_problem(p[k], workspace)}")
    reach = np.linalg.norm(p - p[0], axis=1)
    if (far := np.flatnonzero(reach > _core.PATH_MAX_LENGTH)).size:
        raise ValueError(
            f"points: waypoint {far[0]} is {reach[far[0]]:.4g} m from the first, farther than the "
            f"longest path ({_core.PATH_MAX_LENGTH:g} m)"
        )
    norms = np.linalg.norm(a, axis=1)
    if (bad := np.flatnonzero(norms < 1e-9)).size:
        raise ValueError(f"axes: waypoint {bad[0]} has a zero probe-axis vector")
    keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > DUPLICATE_DISTANCE])
    p, a, norms = p[keep], a[keep], norms[keep]
    if len(p) < 2:
        raise ValueError("points: need at least two distinct waypoints")
    return p, a / norms[:, None]


def outside_workspace(points: np.ndarray, workspace: _core.WorkspaceBox) -> np.ndarray:
    """Indices of the points (N, 3) outside the box."""
    inside = (points >= np.asarray(workspace.min)) & (points <= np.asarray(workspace.max))
    return np.flatnonzero(~inside.all(axis=1))


def workspace_problem(point: np.ndarray, workspace: _core.WorkspaceBox) -> str:
    """'at (x, y, z) m is outside the workspace box [..] × [..] × [..] m'."""
    box = " × ".join(f"[{lo:g}, {hi:g}]" for lo, hi in zip(workspace.min, workspace.max))
    return (
        f"at ({point[0]:.4g}, {point[1]:.4g}, {point[2]:.4g}) m is outside the workspace box "
        f"{box} m"
    )


def _resampling(pieces: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Segment index and fraction of every resampled point (the last waypoint excluded), and the
    index of each waypoint among the resampled points."""
    starts = np.concatenate([[0], np.cumsum(pieces)])
    segment = np.repeat(np.arange(len(pieces)), pieces)
    fraction = (np.arange(starts[-1]) - starts[segment]) / pieces[segment]
    return segment, fraction, starts


def _normalised_cumulative(lengths: np.ndarray) -> tuple[np.ndarray, float]:
    cumulative = np.concatenate([[0.0], np.cumsum(lengths)])
    total = float(cumulative[-1])
    s = cumulative / total
    s[-1] = 1.0
    return s, total


def kernel_activations(s: np.ndarray, layout: _core.PathKernelLayout) -> np.ndarray:
    """ψ_i(s) of path_model.h, shape (len(s), count)."""
    spacing = 1.0 / (layout.count - 1)
    width = layout.h / (spacing * spacing)
    radius = layout.theta / np.sqrt(width)
    d = s[:, None] - np.arange(layout.count)[None, :] * spacing
    psi = np.exp(-0.5 * width * d * d)
    psi[np.abs(d) > radius] = 0.0
    return psi


def modulation(s: np.ndarray, a: float) -> np.ndarray:
    """M(s) = s·(1 − exp(−a·(1 − s)))."""
    return s * (1.0 - np.exp(-a * (1.0 - s)))


def noise_level(s: np.ndarray, values: np.ndarray) -> float:
    """Robust RMS noise (3D norm) of values (N, 3) sampled at increasing s, from each interior
    sample's deviation from the chord of its two neighbours (a smooth curve deviates by ~κ·δ²/2,
    micrometres at 1 mm spacing). The deviation's variance is σ²·(1 + α² + β²) per axis, α + β = 1
    the chord weights; the median of a χ²(3) variable is 2.366."""
    if len(values) < 3:
        return 0.0
    before, after = s[1:-1] - s[:-2], s[2:] - s[1:-1]
    span = np.where(before + after > 0.0, before + after, 1.0)
    alpha, beta = after / span, before / span
    chord = alpha[:, None] * values[:-2] + beta[:, None] * values[2:]
    deviation = np.sum((values[1:-1] - chord) ** 2, axis=1) / (1.0 + alpha**2 + beta**2)
    return float(np.sqrt(3.0 * np.median(deviation) / 2.366))


def lwr_fit(
    s: np.ndarray,
    values: np.ndarray,
    layout: _core.PathKernelLayout,
    a: float,
    passes: int,
    checkpoints: np.ndarray | None = None,
    noise: float = 0.0,
) -> np.ndarray:
    """Weights (3, count) of u(s) = M(s)·Σψw/Σψ for values (K, 3) ≈ (1 − s)·v_0 + s·v_g + u(s).

    Each pass is the paper's LWR on the current residual: w_i += Σ ψ_i ξ r / Σ ψ_i ξ², ξ = M(s).
    After a pass, the fit stops once the RMS residual (3D norm) at the samples `checkpoints` (the
    waypoints) is within `noise`.
    """
    if passes < 1:
        raise ValueError(f"lwr_passes: must be ≥ 1, got {passes}")
    target = values - (1.0 - s)[:, None] * values[0] - s[:, None] * values[-1]
    psi = kernel_activations(s, layout)
    xi = modulation(s, a)
    basis = psi * (xi / psi.sum(axis=1))[:, None]
    denominator = psi.T @ (xi * xi)
    if (empty := np.flatnonzero(denominator <= 0.0)).size:
        raise ValueError(f"kernel {empty[0]} of {layout.count} has no samples: too few waypoints")
    weights = np.zeros((layout.count, 3))
    at = slice(None) if checkpoints is None else checkpoints
    residual = target
    for _ in range(passes):
        weights += (psi.T @ (xi[:, None] * residual)) / denominator[:, None]
        residual = target - basis @ weights
        if np.sqrt(np.mean(np.sum(residual[at] ** 2, axis=1))) <= noise:
            break
    return weights.T.copy()


def kernel_scale_tangent(model: _core.PathModel, s: np.ndarray) -> np.ndarray:
    """Unit tangent of F_p at s: the mean of the derivatives at s of the parabolas through
    F_p(c − kΔc), F_p(c), F_p(c + kΔc) for k = 1, 2, with c = s clamped to [kΔc, 1 − kΔc] and Δc
    the position-kernel spacing (module docstring, step 5)."""
    spacing = 1.0 / (model.position_kernel_count - 1)
    tangent = np.zeros((len(s), 3))
    for step in TANGENT_STENCILS * spacing:
        centre = np.clip(s, step, 1.0 - step)
        before, middle, after = (model.position(centre + k * step) for k in (-1.0, 0.0, 1.0))
        offset = (s - centre)[:, None]
        tangent += (after - before) / (2.0 * step) + offset * (after - 2.0 * middle + before) / step**2
    return tangent / np.linalg.norm(tangent, axis=1)[:, None]
