"""The oracle path: skin points right above the phantom's true vein centre line, probe axis into
the skin, fitted with the path model. For benchmarks and tests only — the pipeline must find the
vein itself.

    robdvt phantom path --phantom models/phantoms/default.yaml --out oracle.json
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from robdvt import _core
from robdvt.path.fit import fit_path
from robdvt.path.io import save_model

ORACLE_WAYPOINTS = 300  # waypoints between the stickers before the fit's 1 mm resampling


def oracle_path_model(phantom: Path | _core.Phantom, waypoints: int = ORACLE_WAYPOINTS,
                      lateral: float = 0.0, model_id: int = 0) -> _core.PathModel:
    """Fits the path model to the oracle waypoints of the phantom (a spec file, or loaded),
    between the stickers, optionally shifted `lateral` m across the path (along y_P = z_P ×
    tangent, on the skin beside the vein: for images of an off-centre vein)."""
    if not isinstance(phantom, _core.Phantom):
        phantom = _core.Phantom.from_file(str(phantom))
    points, axes, _ = phantom.oracle_path(waypoints)
    if lateral:
        tangents = np.gradient(points, axis=0)
        across = np.cross(axes, tangents)
        points = points + lateral * across / np.linalg.norm(across, axis=1)[:, None]
    return fit_path(points, axes, source="oracle", model_id=model_id)


def run_command(args: argparse.Namespace) -> int:
    """The command line's entry (robdvt.*.commands registers the arguments)."""
    model = oracle_path_model(args.phantom)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    save_model(model, args.out)
    print(f"robdvt phantom path: {args.out}: oracle path of {args.phantom}, "
          f"{model.path_length * 1e3:.1f} mm")
    return 0
