"""Rotations and probe frames in Python, in one place (the C++ core has its own in core/).

Quaternions are w, x, y, z (docs/design.md) and unit; functions take and return numpy arrays and
broadcast over leading dimensions where stated.

    probe_axis(q)                 z axis of P (the probe axis, into the skin) in B
    HALF_TURN_ABOUT_Z             the quaternion of the probe turned 180° about z_P (the
                                  controller may follow a path so: probe_flipped)
    probe_frames(tangents, axes)  rotation matrices with z the probe axis and x along the tangent
    quaternion_to_matrix / matrix_to_quaternion / quaternion_multiply / quaternion_conjugate /
    quaternion_log / slerp / sign_continuous
"""

from __future__ import annotations

import numpy as np

HALF_TURN_ABOUT_Z = np.array([0.0, 0.0, 0.0, 1.0])
PARALLEL_SINE = 1e-3  # |sin| between probe axis and tangent below which no frame is defined


def probe_axis(q: np.ndarray) -> np.ndarray:
    """z axis of the frame with orientation q (w, x, y, z): (..., 4) → (..., 3)."""
    return quaternion_to_matrix(q)[..., :, 2]


def probe_frames(tangents: np.ndarray, probe_axes: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3), columns x, y, z: z the probe axis, x the tangent made
    perpendicular to z, y = z × x (right-handed)."""
    z = probe_axes / np.linalg.norm(probe_axes, axis=1)[:, None]
    y = np.cross(z, tangents)
    sine = np.linalg.norm(y, axis=1)
    if (bad := np.flatnonzero(sine < PARALLEL_SINE)).size:
        raise ValueError(f"axes: waypoint {bad[0]}: the probe axis is parallel to the path tangent")
    y /= sine[:, None]
    x = np.cross(y, z)
    return np.stack([x, y, z], axis=2)


def matrix_to_quaternion(rotations: np.ndarray) -> np.ndarray:
    """Unit quaternions (N, 4), w x y z, of rotation matrices (N, 3, 3) (Shepperd's method)."""
    r = rotations
    trace = np.trace(r, axis1=1, axis2=2)
    diagonal = np.stack([trace, r[:, 0, 0], r[:, 1, 1], r[:, 2, 2]], axis=1)
    pivot = np.argmax(diagonal, axis=1)
    q = np.empty((len(r), 4))
    rows = np.arange(len(r))
    q[:, 0] = np.select(
        [pivot == 0, pivot == 1, pivot == 2, pivot == 3],
        [1.0 + trace, r[:, 2, 1] - r[:, 1, 2], r[:, 0, 2] - r[:, 2, 0], r[:, 1, 0] - r[:, 0, 1]],
    )
    q[:, 1] = np.select(
        [pivot == 0, pivot == 1, pivot == 2, pivot == 3],
        [
            r[:, 2, 1] - r[:, 1, 2],
            1.0 + 2.0 * r[:, 0, 0] - trace,
            r[:, 0, 1] + r[:, 1, 0],
            r[:, 0, 2] + r[:, 2, 0],
        ],
    )
    q[:, 2] = np.select(
        [pivot == 0, pivot == 1, pivot == 2, pivot == 3],
        [
            r[:, 0, 2] - r[:, 2, 0],
            r[:, 0, 1] + r[:, 1, 0],
            1.0 + 2.0 * r[:, 1, 1] - trace,
            r[:, 1, 2] + r[:, 2, 1],
        ],
    )
    q[:, 3] = np.select(
        [pivot == 0, pivot == 1, pivot == 2, pivot == 3],
        [
            r[:, 1, 0] - r[:, 0, 1],
            r[:, 0, 2] + r[:, 2, 0],
            r[:, 1, 2] + r[:, 2, 1],
            1.0 + 2.0 * r[:, 2, 2] - trace,
        ],
    )
    q /= np.linalg.norm(q, axis=1)[:, None]
    return q * np.where(q[rows, 0] < 0.0, -1.0, 1.0)[:, None]


def sign_continuous(q: np.ndarray) -> np.ndarray:
    """Flips quaternions so that consecutive ones lie in the same hemisphere (q·q_prev ≥ 0)."""
    flips = np.concatenate([[1.0], np.where(np.sum(q[1:] * q[:-1], axis=1) < 0.0, -1.0, 1.0)])
    return q * np.cumprod(flips)[:, None]


def slerp(q0: np.ndarray, q1: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Row-wise spherical linear interpolation of unit quaternions (same hemisphere)."""
    cosine = np.clip(np.sum(q0 * q1, axis=1), -1.0, 1.0)
    angle = np.arccos(cosine)
    sine = np.sin(angle)
    near = sine < 1e-9
    safe = np.where(near, 1.0, sine)
    a = np.where(near, 1.0 - t, np.sin((1.0 - t) * angle) / safe)
    b = np.where(near, t, np.sin(t * angle) / safe)
    q = a[:, None] * q0 + b[:, None] * q1
    return q / np.linalg.norm(q, axis=1)[:, None]


def quaternion_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product, w x y z, broadcasting over leading dimensions."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b), -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def quaternion_angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """rad, the angle of the rotation from unit quaternion a to b (w x y z, broadcasting over
    leading dimensions; q and −q are one rotation): 2·arccos|a·b|."""
    cosine = np.abs(np.sum(np.asarray(a) * np.asarray(b), axis=-1))
    return 2.0 * np.arccos(np.clip(cosine, 0.0, 1.0))


def quaternion_conjugate(q: np.ndarray) -> np.ndarray:
    return np.asarray(q) * np.array([1.0, -1.0, -1.0, -1.0])


def quaternion_log(q: np.ndarray) -> np.ndarray:
    """log of unit quaternions (N, 4): atan2(|v|, w)·v/|v| (the paper's arccos(w)·v/|v|, robust
    near the identity), zero at the identity."""
    v = q[:, 1:]
    norm = np.linalg.norm(v, axis=1)
    angle = np.arctan2(norm, q[:, 0])
    scale = np.where(norm > 0.0, angle / np.where(norm > 0.0, norm, 1.0), 0.0)
    return v * scale[:, None]


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (N, 3, 3) of unit quaternions (N, 4), w x y z."""
    w, x, y, z = np.moveaxis(np.asarray(q), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], axis=-1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], axis=-1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=-1),
        ],
        axis=-2,
    )
