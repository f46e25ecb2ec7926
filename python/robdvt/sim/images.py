"""PNG writing for sensor images (8-bit grey, RGB, colour-mapped depth), and ultrasound frames
resampled to another imaging depth."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

from robdvt import _core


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


def row_scale(frame: _core.UltrasoundGeometry, model: _core.UltrasoundGeometry) -> float:
    """Model rows per frame row: the frame's row spacing over the model's."""
    return float(frame.row_spacing / model.row_spacing)


def to_model_rows(image: np.ndarray, frame: _core.UltrasoundGeometry,
                  model: _core.UltrasoundGeometry, interpolation: int | None = None) -> np.ndarray:
    """An H×W ultrasound frame (image, or a label map with cv2.INTER_NEAREST) of geometry `frame`
    resampled along its rows to `model`'s row spacing (area averaging when shrinking, linear when
    enlarging) and cropped or padded with 0 to the model's height: what a model trained for one
    imaging depth sees of a frame of another depth preset. Unchanged when the spacings agree."""
    import cv2

    scale = row_scale(frame, model)
    if abs(scale - 1.0) < 1e-9 and image.shape[0] == model.height:
        return image
    rows = max(1, round(image.shape[0] * scale))
    if interpolation is None:
        interpolation = cv2.INTER_AREA if rows < image.shape[0] else cv2.INTER_LINEAR
    resized = cv2.resize(image, (image.shape[1], rows), interpolation=interpolation)
    out = np.zeros((model.height, image.shape[1]), dtype=image.dtype)
    keep = min(rows, model.height)
    out[:keep] = resized[:keep]
    return out
