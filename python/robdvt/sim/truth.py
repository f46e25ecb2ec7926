"""Ground truth of a phantom at the exam's sites, for benchmarks and tests only (the exam never
reads it).

    site_is_thrombosed(phantom, position)   the vein crossing of the image plane at this probe
                                            position lies in a thrombus segment
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from robdvt import _core


def site_is_thrombosed(phantom: _core.Phantom, position_b: Sequence[float]) -> bool:
    """The vein crossing of the image plane of a probe at `position_b` (B, m) lies inside a
    thrombus segment. The image plane is transverse to the vein under a probe on the path, so
    the crossing is at the arm fraction of the probe's position."""
    t = float(phantom.t_of_point(np.asarray(position_b, dtype=float)))
    return bool(phantom.thrombus_residual_open(t) < 1.0)
