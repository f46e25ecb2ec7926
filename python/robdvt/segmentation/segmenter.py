"""Segmenting one B-mode frame: every vein, the artery, the acoustic shadow.

The network's logits over the frame's ROI (SEGMENT_CLASSES) become per-pixel probabilities;
pixels where the vessel probability (vein + collapsed walls + artery, each a sigmoid) exceeds
Detection.threshold form connected components, and each component of at least
Detection.min_area_px pixels whose mean vessel probability (its confidence) is at least
Detection.min_confidence is a vessel. Its artery share is the mean of p_artery / (p_vein +
p_collapsed + p_artery) over it: above ARTERY_SHARE it is the artery (the most artery-like one if
several), below it a vein; VesselTracker (segmentation/tracking.py) revisits the ambiguous ones
with their pulsation over frames.

A vein's lumen is its pixels with p_vein above the threshold, its area their count; its state:
    open     a lumen that is not flat
    sliver   a flat lumen (height over width below SLIVER_ASPECT) or one beside coapted walls
    closed   coapted walls, no lumen (fewer than Detection.min_area_px lumen pixels)
The shadow: a column is uncoupled when the mean p_shadow over the ROI's rows exceeds one half;
the frame's coupling quality is the share of coupled columns, a vessel's coupling the share over
the columns it spans. The target vein is the vein nearest the image's centre column (the probe is
centred over the vein it follows; the service keeps following it from frame to frame).

Frames of another imaging depth (a depth preset) are resampled along their rows to the model's
row spacing (to_model_rows) and the results mapped back: centroids and masks are in the frame's
own pixels. Pixel (row, col) → B is the paper's ^B_I T = T_B_P · ^P_I T with the frame's own
T_B_P: x_P = 0, y_P = footprint/width · col − footprint/2, z_P = depth/height · row.

Models with one class (v1, v2) give veins only (no artery, no shadow, no coapted walls).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import torch
from scipy import ndimage

from robdvt import _core
from robdvt.segmentation.model import (
    LUMEN_STATES,
    SEGMENT_CLASSES,
    Checkpoint,
    Detection,
    OnnxRuntimeModel,
    UNet,
    cached_onnx_graph,
    inference_copy,
    load_checkpoint,
)
from robdvt.sim.images import row_scale, to_model_rows

BACKENDS = ("onnxruntime", "torch")
ARTERY_SHARE = 0.5       # artery share above which a component is the artery
SLIVER_ASPECT = 0.15     # lumen height / width (mm / mm) below which it is flat (≈ c > 0.8, under
                         # a quarter of its rest area open)
SLIVER_WALLS = 0.2       # coapted-wall share of a component above which its lumen is a sliver
VEIN_STATES = ("open", "sliver", "closed")
# ROI float32 pixels in [0, 1], 1×1×rows×W → (1×classes×rows×W logits, 1×4 state logits or None)
Engine = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray | None]]


@dataclass
class VesselSegment:
    mask: np.ndarray          # H×W bool, frame pixels: the lumen (a closed vein: its walls)
    centroid_px: np.ndarray   # (row, col), frame pixels
    area_px: int              # lumen pixels, frame pixels (0 for a closed vein)
    confidence: float         # mean vessel probability over the component
    state: str                # VEIN_STATES entry, or "artery"
    artery_share: float       # mean p_artery / (p_vein + p_collapsed + p_artery) over it
    coupling: float           # share of coupled columns over the columns it spans
    columns: tuple[int, int]  # first and last column it spans


@dataclass
class Segmentation:
    veins: list[VesselSegment]            # left to right
    artery: VesselSegment | None
    coupling_quality: float               # share of the frame's columns that are coupled
    shadow_columns: np.ndarray            # W bool, uncoupled columns
    target: int = -1                      # index into veins of the target vein, −1: none
    infer_ms: float = 0.0                 # wall time of segment(), ms
    frame_shape: tuple[int, int] = (0, 0)
    vessels: list[VesselSegment] = field(default_factory=list)  # every component, veins and arteries
    state_head_closed: bool = False       # no vein, and the model's state head says "closed"

    @property
    def found(self) -> bool:
        return self.target >= 0 and self.veins[self.target].state != "closed"

    @property
    def target_vein(self) -> VesselSegment | None:
        return self.veins[self.target] if self.target >= 0 else None

    @property
    def mask(self) -> np.ndarray:
        """The target vein's lumen (empty when none was found)."""
        vein = self.target_vein
        return vein.mask if vein is not None and self.found else np.zeros(self.frame_shape, bool)

    @property
    def centroid_px(self) -> np.ndarray | None:
        return self.veins[self.target].centroid_px if self.found else None

    @property
    def area_px(self) -> int:
        return self.veins[self.target].area_px if self.found else 0

    @property
    def confidence(self) -> float:
        return self.veins[self.target].confidence if self.target >= 0 else 0.0

    @property
    def state(self) -> str:
        if self.target >= 0:
            return self.veins[self.target].state
        return "closed" if self.state_head_closed else "absent"

    def choose_target(self, near_col: float) -> None:
        """Makes the vein nearest to column `near_col` the target (−1 without veins)."""
        if not self.veins:
            self.target = -1
            return
        distances = [abs(v.centroid_px[1] - near_col) for v in self.veins]
        self.target = int(np.argmin(distances))


class TorchModel:
    """An Engine on eager torch: the BN-folded model in channels-last layout."""

    def __init__(self, model: UNet) -> None:
        self.model = inference_copy(model)

    def __call__(self, roi: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        with torch.inference_mode():
            x = torch.from_numpy(roi).contiguous(memory_format=torch.channels_last)
            logits, state = self.model.roi_outputs(x)
            return logits.numpy(), (None if state is None else state.numpy())


def check_geometry(frame: _core.UltrasoundGeometry, trained: _core.UltrasoundGeometry,
                   where: str) -> None:
    """ValueError naming the field if a frame cannot be segmented by a model trained for
    `trained`: its width or footprint differ (its depth and rows may: they are resampled)."""
    for key in ("width", "footprint"):
        if not np.isclose(float(getattr(frame, key)), float(getattr(trained, key)), rtol=1e-6, atol=0.0):
            raise ValueError(f"{where}: field '{key}' is {getattr(frame, key)}, the segmentation "
                             f"model was trained for {getattr(trained, key)}")


class Segmenter:
    """A loaded checkpoint ready to segment frames one at a time on the CPU, through ONNX
    Runtime (default) or eager torch, or through a given `engine`. A checkpoint given as a file
    has its ONNX graph exported once and kept beside it (model.cached_onnx_graph)."""

    def __init__(self, checkpoint: Path | Checkpoint, threads: int = 1,
                 backend: str = "onnxruntime", engine: Engine | None = None) -> None:
        if threads < 1:
            raise ValueError(f"threads must be ≥ 1, got {threads}")
        if backend not in BACKENDS:
            raise ValueError(f"backend: expected one of {BACKENDS}, got {backend!r}")
        torch.set_num_threads(threads)
        self.checkpoint = checkpoint if isinstance(checkpoint, Checkpoint) else load_checkpoint(checkpoint)
        self.detection = self.checkpoint.detection
        self.geometry = _core.UltrasoundGeometry.from_dict(self.checkpoint.geometry)
        model = self.checkpoint.model
        self.classes = model.config.classes
        self.roi_rows = model.config.roi_rows or self.geometry.height
        roi_shape = (self.roi_rows, self.geometry.width)
        if engine is not None:
            self.engine = engine
        elif backend == "onnxruntime":
            graph = (None if isinstance(checkpoint, Checkpoint)
                     else cached_onnx_graph(Path(checkpoint), model, roi_shape))
            self.engine = OnnxRuntimeModel(model, roi_shape, threads, graph)
        else:
            self.engine = TorchModel(model)
        self.backend = "custom" if engine is not None else backend

    def probabilities(self, image: np.ndarray) -> np.ndarray:
        """One model-geometry H×W uint8 frame → len(SEGMENT_CLASSES)×roi_rows×W probabilities
        (classes the model lacks are 0)."""
        return self.outputs(image)[0]

    def outputs(self, image: np.ndarray) -> tuple[np.ndarray, str | None]:
        """probabilities, and the state head's LUMEN_STATES entry (None without a state head:
        the one-class v2 model has one, telling a closed vein it no longer segments)."""
        roi = np.multiply(image[:self.roi_rows], np.float32(1.0 / 255.0), dtype=np.float32)
        logits, state = self.engine(roi[None, None])
        out = np.zeros((len(SEGMENT_CLASSES), *logits.shape[2:]), dtype=np.float32)
        out[:logits.shape[1]] = 1.0 / (1.0 + np.exp(-logits[0]))
        return out, (None if state is None else LUMEN_STATES[int(np.argmax(state[0]))])

    def segment(self, image: np.ndarray, geometry: _core.UltrasoundGeometry | None = None
                ) -> Segmentation:
        """One H×W uint8 frame of `geometry` (default: the model's) → Segmentation, the target
        vein nearest the image's centre column."""
        start = time.perf_counter()
        if image.ndim != 2:
            raise ValueError(f"segment: expected an H×W image, got shape {image.shape}")
        geometry = geometry or self.geometry
        model_image = to_model_rows(image, geometry, self.geometry)
        probability, head_state = self.outputs(model_image)
        result = segmentation_of(probability, self.detection, image.shape,
                                 row_scale(geometry, self.geometry))
        result.choose_target((image.shape[1] - 1) / 2.0)
        result.state_head_closed = result.target < 0 and head_state == "closed"
        result.infer_ms = (time.perf_counter() - start) * 1e3
        return result


def _columns_span(mask: np.ndarray) -> tuple[int, int]:
    columns = np.flatnonzero(mask.any(axis=0))
    return int(columns[0]), int(columns[-1])


def _to_frame(mask: np.ndarray, frame_shape: tuple[int, int], scale: float) -> np.ndarray:
    """A mask over the model's ROI rows mapped to frame pixels (nearest row)."""
    rows = np.minimum((np.arange(frame_shape[0]) * scale).round().astype(int), 10**9)
    out = np.zeros(frame_shape, dtype=bool)
    inside = rows < mask.shape[0]
    out[inside] = mask[rows[inside]]
    return out


MODEL_PIXEL_ASPECT = _core.UltrasoundGeometry().row_spacing / _core.UltrasoundGeometry().col_spacing


def segmentation_of(probability: np.ndarray, detection: Detection,
                    frame_shape: tuple[int, int], scale: float = 1.0,
                    pixel_aspect: float = MODEL_PIXEL_ASPECT) -> Segmentation:
    """The Segmentation of one frame from its class probabilities over the model's ROI rows
    (module docstring). `scale`: model rows per frame row; `pixel_aspect`: the model's row
    spacing over its column spacing. infer_ms 0, target −1: the caller times the network and
    picks the target."""
    vein, collapsed, artery, shadow = probability
    vessel = vein + collapsed + artery
    binary = vessel > detection.threshold
    labels, count = ndimage.label(binary)
    width = probability.shape[-1]
    shadow_columns = shadow.mean(axis=0) > 0.5
    coupled = ~shadow_columns
    segments: list[VesselSegment] = []
    if count:
        inside = labels[binary]  # the component of every vessel pixel
        area = np.bincount(inside, minlength=count + 1)[1:].astype(np.float64)

        def component_mean(values: np.ndarray) -> np.ndarray:  # per component 1 … count
            return np.bincount(inside, weights=values[binary], minlength=count + 1)[1:] / area

        confidence = component_mean(np.minimum(vessel, 1.0))
        share = component_mean(artery / np.maximum(vessel, 1e-6))
        walls_share = component_mean(collapsed / np.maximum(vessel, 1e-6))
        for k in range(count):
            if area[k] < detection.min_area_px or confidence[k] < detection.min_confidence:
                continue
            component = labels == k + 1
            lumen = component & (vein > detection.threshold)
            is_artery = share[k] > ARTERY_SHARE
            if is_artery:
                lumen = component & (artery > detection.threshold)
            lumen_px = int(np.count_nonzero(lumen))
            if is_artery:
                state = "artery"
            elif lumen_px < detection.min_area_px:
                state = "closed"
            else:
                rows, cols = np.nonzero(lumen)
                aspect = (np.ptp(rows) + 1) * pixel_aspect / (np.ptp(cols) + 1)  # in mm / mm
                flat = aspect < SLIVER_ASPECT or walls_share[k] > SLIVER_WALLS
                state = "sliver" if flat else "open"
            shown = lumen if state != "closed" else component
            first, last = _columns_span(component)
            frame_mask = _to_frame(shown, frame_shape, scale)
            centroid = np.argwhere(shown).mean(axis=0)
            centroid[0] /= scale
            segments.append(VesselSegment(
                frame_mask, centroid, round(lumen_px / scale) if state != "closed" else 0,
                float(confidence[k]), state, float(share[k]),
                float(coupled[first:last + 1].mean()), (first, last)))
    segments.sort(key=lambda v: v.centroid_px[1])
    arteries = [v for v in segments if v.state == "artery"]
    main_artery = max(arteries, key=lambda v: v.artery_share) if arteries else None
    veins = [v for v in segments if v.state != "artery"]
    return Segmentation(veins, main_artery, float(coupled.mean()) if width else 0.0, shadow_columns,
                        frame_shape=frame_shape, vessels=segments)
