"""Arc-length 6D path fitting (paper Sec. IV-A, Alg. 1) with its smoothing chosen from the data,
producing a `robdvt._core.PathModel`.

The model is the paper's (Eq. 6 and 8, cpp/include/robdvt/path/path_model.h): per group,
    F(s) = (1 − s)·v_0 + s·v_g + M(s)·Σ_i ψ_i(s)·w_i / Σ_i ψ_i(s),
linear in (v_0, v_g, w). The fit is penalised least squares on the waypoints themselves,

    min Σ_k |y_k − F(s_k)|² + λ·∫₀¹ |F⁽ᵐ⁾(s)|² ds,   m = 2 or 3,

the smoothing spline's criterion on the model's own basis, with the kernel count n, the penalty
order m and λ chosen by generalised cross-validation (GCV). The ends v_0, v_g are fitted like every other coefficient,
so a noisy first or last waypoint is smoothed too, and nothing joins the waypoints by straight
lines (where they are far apart the penalty bridges them with the least-curvature curve).

Why GCV is cheap: for coefficients β = (v_0, v_g, w) and the design matrix X (K waypoints × n + 2),
the fit is the linear smoother ŷ = H(λ)·y, H = X·(G + λP)⁻¹·Xᵀ, G = XᵀX, P = ∫X⁽ᵐ⁾ᵀX⁽ᵐ⁾ ds. One
generalised symmetric eigendecomposition per kernel count, G·v_j = μ_j·(G + P)·v_j with
Vᵀ(G + P)V = I and μ_j ∈ [0, 1], diagonalises every λ at once:
    G + ρP = V⁻ᵀ·diag(d_j)·V⁻¹,  d_j = (1 − ρ)·μ_j + ρ,
so trace H = Σ_j μ_j/d_j, β = V·(z/d) with z = Vᵀ·Xᵀy, and the residual sum of squares is
|y|² − Σ_j z_j²·(2d_j − μ_j)/d_j², each O(n) per λ. GCV(ρ) = (RSS/3K)/(1 − γ·trace H/K)², γ =
GCV_INFLATION, with one ρ for all three axes (the fit does not depend on how B's axes are
turned). ρ is searched on a log grid and refined by golden section; of the kernel counts and the
penalty orders (the second or the third derivative) the candidate of least GCV wins.

Steps:
1. s: the waypoints' normalised chord length (Eq. 3 with distances, not squared distances);
   each waypoint weighted by 1 / the waypoints within a millimetre of it (density_weights).
   The criterion above is then Σ_k ω_k·|y_k − F(s_k)|² and GCV counts K = Σ_k ω_k.
2. Position F_p by the GCV fit. Then the waypoints are re-parameterised (ours): each gets the
   normalised arc length of its foot point on the fitted curve, and F_p is fitted again. Noise along
   the path then no longer jitters s, the polyline's zigzag no longer inflates s_N, and
   |dF_p/ds| = s_N (the controller's scan speed is v_s = s_N·ds/dt).
3. Frames at the waypoints: z = the given probe axis, x = dF_p/ds made perpendicular to z,
   y = z × x. (The authors' code took the direction to the end point instead.)
4. Sign continuity, e_Q = 2·log(Q_g ⊗ conj(Q)) about the goal Q_g (the last waypoint's frame),
   and F_Q(s) (Eq. 8) by the same GCV fit of e_Q.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg
from scipy.spatial import cKDTree

from robdvt import _core
from robdvt.geometry import (
    matrix_to_quaternion,
    probe_frames,
    quaternion_conjugate,
    quaternion_log,
    quaternion_multiply,
    sign_continuous,
)

DUPLICATE_DISTANCE = 1e-7  # m: consecutive waypoints closer than this are one waypoint
MAX_WAYPOINTS = 100_000
# Kernel counts the fit chooses from (≤ PATH_MAX_KERNELS, what the controller accepts).
KERNEL_COUNTS = (11, 21, 41, 81, 161, 256)
SMOOTHING_GRID = np.logspace(-14.0, 4.0, 73)  # ρ, dimensionless (λ relative to trace G/trace P)
GOLDEN_SECTION_STEPS = 24
QUADRATURE_PER_SPACING = 8  # midpoint-rule points per kernel spacing for ∫F''² ds
ARC_LENGTH_SAMPLES_PER_SPACING = 16  # samples of the fitted curve per kernel spacing (foot points)
MIN_ARC_LENGTH_SAMPLES = 4001
# GCV with each degree of freedom counted 1.4 times (Kim & Gu 2004, the default of R's gss
# package): plain GCV undersmooths in a fair share of realisations, which the worst-case error
# this fit is judged by punishes most.
GCV_INFLATION = 1.4
# A higher penalty order is taken only if its GCV is lower by more than this many standard errors.
PARSIMONY_STANDARD_ERRORS = 2.0
MIN_GCV_WAYPOINTS = 8  # fewer waypoints say nothing of their noise: they are interpolated
OVERHANG = 0.01  # s beyond [0, 1] that a waypoint past an end of the path may take


@dataclass(frozen=True)
class FitSettings:
    """Parameters of the fit; the kernel count, penalty order and smoothing are chosen from the
    data unless fixed here. a = 2 is the paper's; h = 1, θ = 5 (the paper: 3, 3.5) make each
    kernel three times wider relative to its spacing, so Σψw/Σψ carries none of the ripple narrow
    normalised kernels leave between their centres (it tilted the probe by up to ~1° on curved
    paths) and the penalty, not the kernel count, sets the smoothness. Every s then sees up to 11
    kernels of a group (path_model.h evaluates them by a recurrence, in < 0.5 µs a pose)."""

    h: float = 1.0
    theta: float = 5.0
    modulation_a: float = 2.0
    kernel_counts: tuple[int, ...] = KERNEL_COUNTS  # candidates for both groups
    smoothing: float | None = None  # ρ for both groups; None: chosen by GCV
    penalty_orders: tuple[int, ...] = (2, 3)  # candidates k of the penalty ∫|d^k F/ds^k|² ds
    parameterisation_passes: int = 2  # foot-point re-parameterisations of the waypoints
    # m of polyline over which waypoints share one waypoint's weight (density_weights); 0: none.
    correlation_length: float = 1e-3


@dataclass(frozen=True)
class Smoothing:
    """What GCV chose for one kernel group."""

    kernels: int
    penalty_order: int
    smoothing: float  # ρ
    degrees_of_freedom: float  # trace of the hat matrix (of K waypoints)
    gcv: float  # GCV score, squared units per axis
    rms_residual: float  # RMS residual (3D norm) at the waypoints, m or rad


@dataclass
class PathFit:
    """A fitted model with the waypoints it was fitted to (for plots and diagnostics)."""

    model: _core.PathModel
    s: np.ndarray  # (N,) normalised arc length of the waypoints (foot points on F_p)
    points: np.ndarray  # (N, 3) waypoints kept (consecutive duplicates dropped), m
    quaternions: np.ndarray  # (N, 4) target frames at the waypoints, w x y z
    position_smoothing: Smoothing
    orientation_smoothing: Smoothing
    polyline_length: float  # m, length of the waypoint polyline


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
    """As fit_path, also returning the waypoints, their s and target frames, and the smoothing."""
    cfg = settings or FitSettings()
    _check_settings(cfg)
    waypoints, probe_axes = checked_waypoints(points, axes, workspace)
    polyline_length = float(np.linalg.norm(np.diff(waypoints, axis=0), axis=1).sum())
    if polyline_length < _core.PATH_MIN_LENGTH:
        raise ValueError(
            f"waypoints span {polyline_length * 1e3:.2f} mm, less than the minimum path length"
        )
    weights = density_weights(waypoints, cfg.correlation_length)
    s = chord_parameter(waypoints)
    position = GroupFit.choose(s, waypoints, cfg, weights, counts=(min(cfg.kernel_counts),))
    for step in range(cfg.parameterisation_passes):
        s = position.foot_parameter(waypoints, cfg)
        # The first re-parameterised fit chooses among every candidate; later passes move s by
        # far less than a kernel spacing and keep its kernel count and penalty order.
        chosen = position.smoothing
        position = GroupFit.choose(
            s, waypoints, cfg, weights,
            counts=(chosen.kernels,) if step else (),
            orders=(chosen.penalty_order,) if step else (),
        )
    path_length = position.length()

    tangents = position.derivative(s)
    frames = probe_frames(tangents, probe_axes)
    waypoint_q = sign_continuous(matrix_to_quaternion(frames))
    goal = waypoint_q[-1]
    e_q = 2.0 * quaternion_log(quaternion_multiply(goal, quaternion_conjugate(waypoint_q)))
    orientation = GroupFit.choose(s, e_q, cfg, weights)

    data = _core.PathModelData()
    data.id = model_id
    data.source = source
    data.modulation_a = cfg.modulation_a
    data.path_length = path_length
    data.position_kernels = position.layout
    data.orientation_kernels = orientation.layout
    data.weights_position = position.weights.T.copy()
    data.weights_orientation = orientation.weights.T.copy()
    data.x0, data.xg = position.start, position.goal
    data.eq0, data.eqg = orientation.start, orientation.goal
    data.qg = goal
    return PathFit(
        model=_core.PathModel(data),
        s=s,
        points=waypoints,
        quaternions=waypoint_q,
        position_smoothing=position.smoothing,
        orientation_smoothing=orientation.smoothing,
        polyline_length=polyline_length,
    )


def _check_settings(cfg: FitSettings) -> None:
    if not cfg.kernel_counts or any(
        not 2 <= n <= _core.PATH_MAX_KERNELS for n in cfg.kernel_counts
    ):
        raise ValueError(
            f"kernel_counts: each must be in [2, {_core.PATH_MAX_KERNELS}], got {cfg.kernel_counts}"
        )
    if not cfg.penalty_orders or any(order not in (2, 3) for order in cfg.penalty_orders):
        raise ValueError(f"penalty_orders: each must be 2 or 3, got {cfg.penalty_orders}")
    if cfg.smoothing is not None and not cfg.smoothing > 0.0:
        raise ValueError(f"smoothing: must be > 0 (or None: GCV), got {cfg.smoothing}")
    if not cfg.correlation_length >= 0.0:
        raise ValueError(f"correlation_length: must be ≥ 0 m, got {cfg.correlation_length}")
    if cfg.parameterisation_passes < 0:
        raise ValueError(
            f"parameterisation_passes: must be ≥ 0, got {cfg.parameterisation_passes}"
        )


def checked_waypoints(
    points: np.ndarray, axes: np.ndarray, workspace: _core.WorkspaceBox | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Waypoints (N, 3) with consecutive duplicates dropped and unit probe axes; ValueError naming
    the first bad waypoint (its index in the input)."""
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


def density_weights(points: np.ndarray, length: float) -> np.ndarray:
    """Each waypoint's weight in the fit (N,): 1 / the number of waypoints within ±length/2 of it
    along their polyline (0: all 1). GCV assumes independent errors; the vein centres of
    consecutive US frames (0.3 mm apart at 10 mm/s, denser where a sweep slowed) share their
    segmentation error, and on 861 such centres unweighted GCV spent 255 of 258 degrees of freedom
    on the orientation (weights beyond 100 rad, the frame swinging 10° within a millimetre).
    Weighted, a millimetre of path counts as about one observation, the paper's resampling
    distance and about the frames' error correlation length; waypoints ≥ `length` apart keep
    weight 1, and unlike averaging them, weighting moves no end of the path."""
    if length <= 0.0:
        return np.ones(len(points))
    chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    within = np.searchsorted(chord, chord + 0.5 * length, side="right") - np.searchsorted(
        chord, chord - 0.5 * length, side="left"
    )
    return 1.0 / within


def chord_parameter(points: np.ndarray) -> np.ndarray:
    """Normalised cumulative chord length of points (N, 3): 0 … 1."""
    cumulative = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    s = cumulative / cumulative[-1]
    s[-1] = 1.0
    return s


# ----------------------------------------------------------------------------------- the basis
def modulation(s: np.ndarray, a: float) -> list[np.ndarray]:
    """M(s) = s·(1 − exp(−a·(1 − s))) and its first three s-derivatives."""
    decay = np.exp(-a * (1.0 - s))
    return [
        s * (1.0 - decay),
        (1.0 - decay) - a * s * decay,
        -a * decay * (2.0 + a * s),
        -a * a * decay * (3.0 + a * s),
    ]


@dataclass(frozen=True)
class Design:
    """One s-derivative of F(s) = (1 − s)·v_0 + s·v_g + u(s) at K values of s, as a design matrix
    in local form: row k is Σ_j values[k, j]·β[columns[k, j]] for the coefficients
    β = (v_0, v_g, w_0, …, w_{n−1}) (each row touches the two end columns and the few kernels
    whose support holds s_k)."""

    columns: np.ndarray  # (K, m) indices into β
    values: np.ndarray  # (K, m)
    size: int  # n + 2

    def __matmul__(self, coefficients: np.ndarray) -> np.ndarray:
        """X·β for β (size, c): (K, c)."""
        return np.einsum("km,kmc->kc", self.values, coefficients[self.columns])

    def gram(self, weights: np.ndarray | None = None) -> np.ndarray:
        """XᵀWX, (size, size), W = diag(weights) (K,) or the identity."""
        pairs = self.columns[:, :, None] * self.size + self.columns[:, None, :]
        products = self.values[:, :, None] * self.values[:, None, :]
        if weights is not None:
            products = products * weights[:, None, None]
        return np.bincount(
            pairs.ravel(), products.ravel(), minlength=self.size * self.size
        ).reshape(self.size, self.size)

    def transposed_times(self, values: np.ndarray) -> np.ndarray:
        """Xᵀ·y for y (K, c): (size, c)."""
        return np.column_stack(
            [
                np.bincount(
                    self.columns.ravel(),
                    (self.values * values[:, j, None]).ravel(),
                    minlength=self.size,
                )
                for j in range(values.shape[1])
            ]
        )


def design(s: np.ndarray, layout: _core.PathKernelLayout, a: float, order: int = 0) -> Design:
    """The `order`-th s-derivative (0 … 3) of the model's design matrix at s (K,): the columns
    of v_0 and v_g, then B_i = M·φ_i, φ_i = ψ_i/Σψ, as path_model.h evaluates them (its smooth
    pieces: the truncation steps have no derivative)."""
    n = layout.count
    spacing = 1.0 / (n - 1)
    width = layout.h / (spacing * spacing)
    radius = layout.theta / np.sqrt(width)
    reach = int(np.ceil(radius / spacing))
    columns = np.floor(s / spacing).astype(np.int64)[:, None] + np.arange(-reach, reach + 2)
    d = s[:, None] - columns * spacing
    inside = (columns >= 0) & (columns < n) & (np.abs(d) <= radius)
    psi = np.where(inside, np.exp(-0.5 * width * d * d), 0.0)
    wd = width * d
    psi_derivatives = [psi, -wd * psi, (wd * wd - width) * psi, (3.0 * width - wd * wd) * wd * psi]
    total = [v.sum(axis=1, keepdims=True) for v in psi_derivatives[: order + 1]]
    # Leibniz on ψ = φ·Σψ, solved for φ^(k).
    phi = [psi / total[0]]
    for k in range(1, order + 1):
        known = sum(math.comb(k, j) * phi[j] * total[k - j] for j in range(k))
        phi.append((psi_derivatives[k] - known) / total[0])
    m = [v[:, None] for v in modulation(s, a)]
    kernels = sum(math.comb(order, j) * m[order - j] * phi[j] for j in range(order + 1))
    ends = [
        np.column_stack([1.0 - s, s]),
        np.tile([-1.0, 1.0], (len(s), 1)),
        np.zeros((len(s), 2)),
        np.zeros((len(s), 2)),
    ][order]
    return Design(
        columns=np.column_stack(
            [np.tile([0, 1], (len(s), 1)), np.where(inside, columns + 2, 2)]
        ),
        values=np.column_stack([ends, np.where(inside, kernels, 0.0)]),
        size=n + 2,
    )


@functools.lru_cache(maxsize=64)
def _penalty(count: int, h: float, theta: float, a: float, order: int) -> np.ndarray:
    """P = ∫₀¹ X^(order)ᵀ·X^(order) ds by the midpoint rule, QUADRATURE_PER_SPACING points per
    kernel spacing (it depends on the layout only, so it is computed once)."""
    points = QUADRATURE_PER_SPACING * (count - 1)
    s = (np.arange(points) + 0.5) / points
    penalty = design(s, _core.PathKernelLayout(count, h, theta), a, order).gram() / points
    penalty.flags.writeable = False
    return penalty


# ------------------------------------------------------------------------------- the GCV fit
@dataclass
class GroupFit:
    """One kernel group fitted to values (K, 3) at s (K,)."""

    layout: _core.PathKernelLayout
    modulation_a: float
    coefficients: np.ndarray  # (n + 2, 3): v_0, v_g, then the kernel weights
    smoothing: Smoothing
    gcv_terms: np.ndarray  # (K,) each waypoint's share of the GCV score (their mean is it)

    @property
    def start(self) -> np.ndarray:
        return self.coefficients[0]

    @property
    def goal(self) -> np.ndarray:
        return self.coefficients[1]

    @property
    def weights(self) -> np.ndarray:
        """(n, 3): row i is w_i."""
        return self.coefficients[2:]

    @classmethod
    def choose(
        cls,
        s: np.ndarray,
        values: np.ndarray,
        cfg: FitSettings,
        weights: np.ndarray | None = None,
        counts: tuple[int, ...] = (),
        orders: tuple[int, ...] = (),
    ) -> GroupFit:
        """The fit of least GCV over the kernel counts and penalty orders (cfg's unless given)
        and ρ (unless cfg.smoothing fixes it)."""
        candidates = sorted(set(counts or cfg.kernel_counts))
        # More kernel spacings than twice the waypoint gaps only give the penalty more to bridge.
        useful = [n for n in candidates if n - 1 <= 2 * (len(s) - 1)] or candidates[:1]
        fits = [
            _fit_group(s, values, _core.PathKernelLayout(n, cfg.h, cfg.theta), order, cfg, weights)
            for n in useful
            for order in orders or cfg.penalty_orders
        ]
        best = min(fits, key=lambda fit: fit.smoothing.gcv)
        # The lowest penalty order whose best fit is not significantly worse than the best of all
        # (a paired comparison of the waypoints' GCV terms). Near the ends a higher order has the
        # larger variance, which the mean GCV hardly sees but the worst error does.
        for order in sorted({fit.smoothing.penalty_order for fit in fits}):
            fit = min((f for f in fits if f.smoothing.penalty_order == order),
                      key=lambda f: f.smoothing.gcv)
            difference = fit.gcv_terms - best.gcv_terms
            spread = difference.std(ddof=1) / np.sqrt(len(difference)) if len(difference) > 1 else 0.0
            if difference.mean() <= PARSIMONY_STANDARD_ERRORS * spread:
                return fit
        return best

    def value(self, s: np.ndarray) -> np.ndarray:
        return design(s, self.layout, self.modulation_a) @ self.coefficients

    def derivative(self, s: np.ndarray) -> np.ndarray:
        return design(s, self.layout, self.modulation_a, 1) @ self.coefficients

    def _curve(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Dense samples of the curve: (s, points, cumulative arc length)."""
        count = max(
            MIN_ARC_LENGTH_SAMPLES, ARC_LENGTH_SAMPLES_PER_SPACING * (self.layout.count - 1) + 1
        )
        s = np.linspace(0.0, 1.0, count)
        points = self.value(s)
        chords = np.linalg.norm(np.diff(points, axis=0), axis=1)
        return s, points, np.concatenate([[0.0], np.cumsum(chords)])

    def length(self) -> float:
        """Arc length of the fitted curve, m."""
        return float(self._curve()[2][-1])

    def foot_parameter(self, points: np.ndarray, cfg: FitSettings) -> np.ndarray:
        """Each point's normalised arc length along the fitted curve: that of its foot point,
        measured from the path's start. The path starts and ends at the smoothed arc length of
        the first and last point (of a GCV fit of arc length against point index), not at the
        foot of one noisy point; points beyond an end get s < 0 or > 1 (the distance beyond it
        along the end tangent), at most OVERHANG."""
        s, samples, arc = self._curve()
        foot, _ = foot_points(samples, s, points)
        along = np.interp(foot, s, arc)
        tangents = self.derivative(np.array([0.0, 1.0]))
        tangents /= np.linalg.norm(tangents, axis=1)[:, None]
        before, after = foot <= 0.0, foot >= 1.0
        along[before] = np.minimum((points[before] - samples[0]) @ tangents[0], 0.0)
        along[after] = arc[-1] + np.maximum((points[after] - samples[-1]) @ tangents[1], 0.0)
        ends = along[[0, -1]]
        if len(points) >= MIN_GCV_WAYPOINTS:
            index = np.linspace(0.0, 1.0, len(points))
            smooth = GroupFit.choose(index, along[:, None], cfg, counts=(min(cfg.kernel_counts),))
            ends = smooth.value(np.array([0.0, 1.0]))[:, 0]
        return np.clip((along - ends[0]) / (ends[1] - ends[0]), -OVERHANG, 1.0 + OVERHANG)


def foot_points(
    vertices: np.ndarray, vertex_s: np.ndarray, points: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(parameter, distance) of each point's closest point on the polyline `vertices` (M, 3) with
    parameters vertex_s (M,): the foot on the nearer of the two segments around the nearest vertex."""
    _, nearest = cKDTree(vertices).query(points)
    best_s = vertex_s[nearest].astype(float)
    best = np.linalg.norm(vertices[nearest] - points, axis=1)
    for offset in (-1, 0):
        lo = np.clip(nearest + offset, 0, len(vertices) - 2)
        a, b = vertices[lo], vertices[lo + 1]
        ab = b - a
        u = np.clip(np.sum((points - a) * ab, axis=1) / np.sum(ab * ab, axis=1), 0.0, 1.0)
        distance = np.linalg.norm(a + u[:, None] * ab - points, axis=1)
        closer = distance < best
        best = np.where(closer, distance, best)
        best_s = np.where(closer, vertex_s[lo] + u * (vertex_s[lo + 1] - vertex_s[lo]), best_s)
    return best_s, best


def _fit_group(
    s: np.ndarray,
    values: np.ndarray,
    layout: _core.PathKernelLayout,
    order: int,
    cfg: FitSettings,
    weights: np.ndarray | None = None,
) -> GroupFit:
    """Penalised least squares of values (K, c) at s on the basis of `layout` with the penalty
    ∫|d^order F/ds^order|² ds, ρ by GCV (module docstring)."""
    x = design(s, layout, cfg.modulation_a)
    w = np.ones(len(s)) if weights is None else weights
    gram = x.gram(w)
    penalty = _penalty(layout.count, layout.h, layout.theta, cfg.modulation_a, order)
    scale = np.trace(gram) / np.trace(penalty)
    # Values relative to the chord between the first and last waypoint: the fit is the same (that
    # line is in the model's span, unpenalised), the sums of squares smaller and exact.
    chord = (1.0 - s)[:, None] * values[0] + s[:, None] * values[-1]
    target = values - chord
    mu, v = scipy.linalg.eigh(gram, gram + scale * penalty, driver="gvd")
    mu = np.clip(mu, 0.0, 1.0)
    z = v.T @ x.transposed_times(w[:, None] * target)  # (n + 2, c)
    z2 = np.sum(z * z, axis=1)
    total = float(np.sum(w[:, None] * target * target))
    columns = values.shape[1]
    k = float(w.sum())  # the observations GCV counts

    def score(rho: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """GCV and trace H at each ρ (R,)."""
        d = (1.0 - rho)[:, None] * mu + rho[:, None]
        dof = np.sum(mu / d, axis=1)
        rss = np.maximum(total - np.sum(z2 * (2.0 * d - mu) / (d * d), axis=1), 0.0)
        effective = GCV_INFLATION * dof
        gcv = rss / (columns * k) / (1.0 - effective / k) ** 2
        return np.where(effective < k - 1.0, gcv, np.inf), dof

    if cfg.smoothing is not None:
        rho = cfg.smoothing
    elif k < MIN_GCV_WAYPOINTS:
        rho = float(SMOOTHING_GRID[0])
    else:
        rho = _minimise_log(lambda r: score(r)[0], SMOOTHING_GRID)
    gcv, dof = (float(v[0]) for v in score(np.array([rho])))
    d = (1.0 - rho) * mu + rho
    coefficients = v @ (z / d[:, None])
    coefficients[:2] += values[[0, -1]]  # the chord back on v_0, v_g
    residual = values - x @ coefficients
    return GroupFit(
        gcv_terms=len(w) * w * np.sum(residual * residual, axis=1)
        / (columns * k * (1.0 - GCV_INFLATION * dof / k) ** 2),
        layout=layout,
        modulation_a=cfg.modulation_a,
        coefficients=coefficients,
        smoothing=Smoothing(
            kernels=layout.count,
            penalty_order=order,
            smoothing=float(rho),
            degrees_of_freedom=dof,
            gcv=gcv,
            rms_residual=float(np.sqrt(np.mean(np.sum(residual * residual, axis=1)))),
        ),
    )


def _minimise_log(function, grid: np.ndarray) -> float:
    """Minimiser of function(ρ) (vectorised over ρ) on the grid, refined by golden section on
    log ρ between the grid neighbours of the best grid point."""
    values = function(grid)
    if not np.isfinite(values).any():
        return float(grid[-1])
    best = int(np.argmin(values))
    lo = np.log(grid[max(best - 1, 0)])
    hi = np.log(grid[min(best + 1, len(grid) - 1)])
    at = lambda x: float(function(np.array([np.exp(x)]))[0])
    ratio = (np.sqrt(5.0) - 1.0) / 2.0
    a, b = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
    fa, fb = at(a), at(b)
    for _ in range(GOLDEN_SECTION_STEPS):
        if fa < fb:
            hi, b, fb = b, a, fa
            a = hi - ratio * (hi - lo)
            fa = at(a)
        else:
            lo, a, fa = a, b, fb
            b = lo + ratio * (hi - lo)
            fb = at(b)
    refined = np.exp(a if fa < fb else b)
    return float(refined if min(fa, fb) <= values[best] else grid[best])
