"""Known answers of the quaternion helpers every orientation error is measured with."""

import numpy as np
import pytest

from robdvt.geometry import HALF_TURN_ABOUT_Z, quaternion_angle

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def about_z(angle: float) -> np.ndarray:
    return np.array([np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)])


def test_the_angle_between_two_rotations_is_the_angle_of_the_rotation_from_one_to_the_other():
    assert quaternion_angle(IDENTITY, about_z(np.pi / 2)) == pytest.approx(np.pi / 2)
    assert quaternion_angle(about_z(0.3), about_z(1.0)) == pytest.approx(0.7)
    assert quaternion_angle(IDENTITY, HALF_TURN_ABOUT_Z) == pytest.approx(np.pi)
    # q and −q are one rotation; rows broadcast against one quaternion.
    angles = quaternion_angle(np.stack([about_z(0.2), -about_z(0.2), IDENTITY]), about_z(0.2))
    assert angles == pytest.approx([0.0, 0.0, 0.2], abs=1e-7)
