"""How far the probe is from the path: the distance across the probe axis from the closest path
point and the angle from the path's orientation there (turned 180° about z_P when the controller
follows the path flipped), for the sweep and virtual-fixture metrics."""

from __future__ import annotations

import numpy as np

from robdvt import _core
from robdvt.geometry import HALF_TURN_ABOUT_Z, probe_axis, quaternion_angle, quaternion_multiply


def path_deviation(positions: np.ndarray, quaternions: np.ndarray, model: _core.PathModel,
                   flipped: bool) -> tuple[np.ndarray, np.ndarray]:
    """(distance across the probe axis in m, orientation error in degrees) of probe poses
    (N × 3 positions in B, N × 4 quaternions w x y z) from the path."""
    closest = model.closest_s(positions)
    on_path = np.asarray(model.position(closest))
    path_q = np.asarray(model.orientation(closest))
    if flipped:
        path_q = quaternion_multiply(path_q, HALF_TURN_ABOUT_Z)  # as the controller follows it
    axes = probe_axis(path_q)
    offset = positions - on_path
    lateral = offset - np.sum(offset * axes, axis=1, keepdims=True) * axes
    angle = np.degrees(quaternion_angle(quaternions, path_q))
    return np.linalg.norm(lateral, axis=1), angle
