"""Reference paths with known geometry, and the errors of a fitted model against them.

Each path is an analytic curve p(t), t in [0, 1], with its tangent and the probe axis (into the
surface), inside the default workspace box:

- straight: 0.31 m line, probe tilted 10° from vertical,
- arc: 90° circular arc of radius 0.2 m in a horizontal plane, probe vertical (the frame turns
  90° about z; the direction to the end point is 45° off the tangent at the ends),
- s_curve: one full period of ±15 mm lateral sine across the top of a 45 mm-radius cylinder (an
  arm), 0.3 m along it, probe along the inward surface normal (tilting ±19°),
- tapered_arm (TAPERED_ARM, kept apart): a vein winding ±0.35 rad over a cone along y (radius 40 →
  28 mm over 0.3 m), probe along the inward surface normal.

Errors are measured against the noise-free curve, sampled every ≈15 µm: the position error is the
larger of the two directed distances (model → curve, curve → model) and the orientation error is
the angle between F_Q(s) and the true frame (x = tangent ⊥ probe axis, z = probe axis) at the curve
point closest to F_p(s).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from robdvt import _core
from robdvt.geometry import matrix_to_quaternion, probe_frames, quaternion_angle

TRUTH_SAMPLES = 20001
MODEL_SAMPLES = 2001


@dataclass(frozen=True)
class ReferencePath:
    name: str
    position: Callable[[np.ndarray], np.ndarray]  # t (N,) -> (N, 3), m, B
    tangent: Callable[[np.ndarray], np.ndarray]  # t (N,) -> (N, 3), dp/dt
    axis: Callable[[np.ndarray], np.ndarray]  # t (N,) -> (N, 3), unit probe axis

    def waypoints(self, count: int) -> tuple[np.ndarray, np.ndarray]:
        """`count` noise-free waypoints at evenly spaced t, and their probe axes."""
        t = np.linspace(0.0, 1.0, count)
        return self.position(t), self.axis(t)

    def noisy_waypoints(
        self,
        count: int,
        sigma: float,
        rng: np.random.Generator,
        axis_sigma: float = 0.0,
        exact_ends: bool = True,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Waypoints with isotropic Gaussian noise (σ per axis, m), and probe axes tilted by
        Gaussian angles (axis_sigma per perpendicular direction, rad). With exact_ends the first
        and last waypoints are the operator's start and end marks and are noise-free."""
        points, axes = self.waypoints(count)
        noise = rng.normal(0.0, sigma, points.shape)
        helper = np.where(np.abs(axes[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        first = np.cross(axes, helper)
        first /= np.linalg.norm(first, axis=1)[:, None]
        second = np.cross(axes, first)
        tilt = rng.normal(0.0, axis_sigma, (count, 2))
        tilted = axes + tilt[:, :1] * first + tilt[:, 1:] * second
        tilted /= np.linalg.norm(tilted, axis=1)[:, None]
        if exact_ends:
            noise[[0, -1]] = 0.0
            tilted[[0, -1]] = axes[[0, -1]]
        return points + noise, tilted

    def length(self) -> float:
        """Length of the curve, m."""
        return float(np.linalg.norm(np.diff(self.position(np.linspace(0, 1, TRUTH_SAMPLES)), axis=0), axis=1).sum())

    def frames(self, t: np.ndarray) -> np.ndarray:
        """True probe orientations (N, 4), w x y z."""
        tangent = self.tangent(t)
        return matrix_to_quaternion(
            probe_frames(tangent / np.linalg.norm(tangent, axis=1)[:, None], self.axis(t))
        )


def _straight() -> ReferencePath:
    start = np.array([0.42, -0.15, 0.10])
    end = np.array([0.50, 0.15, 0.13])
    axis = np.array([np.sin(np.radians(10.0)), 0.0, -np.cos(np.radians(10.0))])
    return ReferencePath(
        "straight",
        lambda t: start + t[:, None] * (end - start),
        lambda t: np.tile(end - start, (len(t), 1)),
        lambda t: np.tile(axis, (len(t), 1)),
    )


def _arc() -> ReferencePath:
    centre = np.array([0.32, -0.10, 0.10])
    radius = 0.2
    sweep = np.pi / 2

    def position(t: np.ndarray) -> np.ndarray:
        phi = sweep * t
        return centre + radius * np.column_stack([np.cos(phi), np.sin(phi), np.zeros_like(phi)])

    def tangent(t: np.ndarray) -> np.ndarray:
        phi = sweep * t
        return radius * sweep * np.column_stack([-np.sin(phi), np.cos(phi), np.zeros_like(phi)])

    return ReferencePath("arc", position, tangent, lambda t: np.tile([0.0, 0.0, -1.0], (len(t), 1)))


def _s_curve() -> ReferencePath:
    axis_point = np.array([0.50, 0.0, 0.05])  # cylinder axis along y through this point
    radius, amplitude, y0, length = 0.045, 0.015, -0.15, 0.30

    def lateral(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return amplitude * np.sin(2 * np.pi * t), amplitude * 2 * np.pi * np.cos(2 * np.pi * t)

    def position(t: np.ndarray) -> np.ndarray:
        x, _ = lateral(t)
        return np.column_stack(
            [axis_point[0] + x, y0 + length * t, axis_point[2] + np.sqrt(radius**2 - x**2)]
        )

    def tangent(t: np.ndarray) -> np.ndarray:
        x, dx = lateral(t)
        return np.column_stack([dx, np.full_like(t, length), -x * dx / np.sqrt(radius**2 - x**2)])

    def axis(t: np.ndarray) -> np.ndarray:
        p = position(t)
        outward = np.column_stack(
            [p[:, 0] - axis_point[0], np.zeros_like(t), p[:, 2] - axis_point[2]]
        )
        return -outward / np.linalg.norm(outward, axis=1)[:, None]

    return ReferencePath("s_curve", position, tangent, axis)


def _tapered_arm() -> ReferencePath:
    """A vein winding over a forearm: a cone along y (radius 40 → 28 mm over 0.3 m), the path
    swinging ±0.35 rad around it and the probe along the inward surface normal."""
    axis_x, axis_z, y0, length = 0.50, 0.06, -0.15, 0.30
    r0, r1, swing = 0.040, 0.028, 0.35

    def angle(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return swing * np.sin(1.5 * np.pi * t), swing * 1.5 * np.pi * np.cos(1.5 * np.pi * t)

    def position(t: np.ndarray) -> np.ndarray:
        phi, _ = angle(t)
        r = r0 + (r1 - r0) * t
        return np.column_stack([axis_x + r * np.sin(phi), y0 + length * t, axis_z + r * np.cos(phi)])

    def tangent(t: np.ndarray) -> np.ndarray:
        phi, dphi = angle(t)
        r, dr = r0 + (r1 - r0) * t, r1 - r0
        return np.column_stack(
            [
                dr * np.sin(phi) + r * np.cos(phi) * dphi,
                np.full_like(t, length),
                dr * np.cos(phi) - r * np.sin(phi) * dphi,
            ]
        )

    def axis(t: np.ndarray) -> np.ndarray:
        phi, _ = angle(t)
        slope = (r1 - r0) / length  # dr/dy: the outward normal leans back against the taper
        outward = np.column_stack([np.sin(phi), np.full_like(t, -slope), np.cos(phi)])
        return -outward / np.linalg.norm(outward, axis=1)[:, None]

    return ReferencePath("tapered_arm", position, tangent, axis)


REFERENCE_PATHS = {path.name: path for path in (_straight(), _arc(), _s_curve())}
# The issue's unseen case (`robdvt bench path`'s spacing × noise table): not among the paths the
# fit's tests and settings were made on.
TAPERED_ARM = _tapered_arm()


@dataclass(frozen=True)
class PathErrors:
    max_pos_err_mm: float
    max_ori_err_deg: float
    endpoint_err_mm: float  # max over both ends of |F_p − given end waypoint|
    path_length_err_mm: float  # s_N − true curve length


def path_errors(
    model: _core.PathModel, reference: ReferencePath, start: np.ndarray, end: np.ndarray
) -> PathErrors:
    """Errors of `model` against the noise-free `reference`; start/end are the given end waypoints."""
    t = np.linspace(0.0, 1.0, TRUTH_SAMPLES)
    truth = reference.position(t)
    truth_frames = reference.frames(t)
    s = np.linspace(0.0, 1.0, MODEL_SAMPLES)
    fitted = model.position(s)
    fitted_frames = model.orientation(s)

    model_to_curve, nearest = distance_to_polyline(truth, fitted)
    curve_to_model = np.linalg.norm(model.position(model.closest_s(truth)) - truth, axis=1)
    angle = quaternion_angle(fitted_frames, truth_frames[nearest])
    true_length = float(np.linalg.norm(np.diff(truth, axis=0), axis=1).sum())
    endpoint = max(np.abs(fitted[0] - start).max(), np.abs(fitted[-1] - end).max())
    return PathErrors(
        max_pos_err_mm=1e3 * float(max(model_to_curve.max(), curve_to_model.max())),
        max_ori_err_deg=float(np.degrees(angle.max())),
        endpoint_err_mm=1e3 * float(endpoint),
        path_length_err_mm=1e3 * (model.path_length - true_length),
    )


def distance_to_polyline(vertices: np.ndarray, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance of each point to the polyline and the index of its nearest vertex."""
    _, nearest = cKDTree(vertices).query(points)
    best = np.full(len(points), np.inf)
    for offset in (-1, 0):  # the two segments around the nearest vertex
        a = vertices[np.clip(nearest + offset, 0, len(vertices) - 2)]
        b = vertices[np.clip(nearest + offset + 1, 1, len(vertices) - 1)]
        ab = b - a
        u = np.clip(np.sum((points - a) * ab, axis=1) / np.sum(ab * ab, axis=1), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(a + u[:, None] * ab - points, axis=1))
    return best, nearest
