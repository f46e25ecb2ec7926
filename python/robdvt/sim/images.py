"""PNG writing for sensor images (8-bit grey, RGB, colour-mapped depth)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image


def write_grey(path: Path, image: np.ndarray) -> None:
    """An H×W uint8 image as an 8-bit grey PNG."""
    Image.fromarray(np.ascontiguousarray(image, dtype=np.uint8), mode="L").save(path)


def write_mask(path: Path, mask: np.ndarray) -> None:
    """A 0/1 mask as a black/white PNG (255 inside)."""
    write_grey(path, (np.asarray(mask) > 0).astype(np.uint8) * 255)


def write_rgb(path: Path, rgb: np.ndarray) -> None:
    Image.fromarray(np.ascontiguousarray(rgb, dtype=np.uint8), mode="RGB").save(path)


def depth_colour(depth: np.ndarray, near: float | None = None, far: float | None = None) -> np.ndarray:
    """Depth (m, 0 = no return) colour-mapped with matplotlib's turbo over [near, far] (default:
    the 1st and 99th percentiles of the valid depths); no-return pixels are black. H×W×3 uint8."""
    from matplotlib import colormaps

    valid = depth > 0
    if not valid.any():
        return np.zeros((*depth.shape, 3), dtype=np.uint8)
    lo = float(np.percentile(depth[valid], 1)) if near is None else near
    hi = float(np.percentile(depth[valid], 99)) if far is None else far
    scaled = np.clip((depth - lo) / max(hi - lo, 1e-6), 0.0, 1.0)
    rgb = (colormaps["turbo"](scaled)[..., :3] * 255).astype(np.uint8)
    rgb[~valid] = 0
    return rgb
