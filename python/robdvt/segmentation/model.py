"""The UNet that finds the veins, the artery and the acoustic shadow in a B-mode frame.

A UNet (Ronneberger et al. 2015, as in the paper's Alg. 2 line 5): `levels` encoder stages of
two 3×3 conv–BN–ReLU layers with 2×2 max pooling between them, a bottleneck, and a decoder of
2×2 transposed convolutions with skip connections; `classes` output channels of independent
logits: SEGMENT_CLASSES[:classes] (v3: the lumen of any vein, the coapted walls of a closed or
nearly closed vein, the artery's lumen, uncoupled columns; v1 and v2 have the vein only). Widths
are `channels` per level, or double per level from `base_channels`.

Input handling (UNetConfig): the network sees the frame's first `roi_rows` rows only (row 0 is
the probe face; for the anatomy the model is trained on (robdvt.sim.randomize: vein ≤ 20 mm
deep, radius ≤ 4 mm) no lumen lies deeper, which training checks), resampled to input_rows ×
input_size by area averaging and scaled to [0, 1]. Two ways keep full resolution cheaply where compressed lumens are thin (in
depth) and wide (across):
  * unshuffle (r, c): the input is folded into r·c channels at 1/r × 1/c of its size (space to
    depth, no pixel lost) and the head predicts r·c logits per body pixel, unfolded back (depth to
    space: sub-pixel convolution, Shi et al. 2016): full-resolution output from a body at a
    fraction of the cost;
  * a full-resolution stem (stem_channels, the shipped v1 model; see UNet).
The logits are resampled bilinearly back to the ROI's frame pixels when the input was resampled.

With state_head, a frame-level head (mean and max of the bottleneck features → linear) predicts
logits of the lumen states LUMEN_STATES: open, sliver (open, under SLIVER_OPEN_FRACTION of its
rest area), closed (the vein in view, fully compressed: no lumen), absent (no vein in view).

Checkpoints are plain dicts (torch.save; loaded with weights_only=True): FORMAT, the UNetConfig,
the state dict, the frame geometry the model was trained for, the detection settings and the
training metadata. robdvt-unet-1 checkpoints (no ROI, no unshuffle, no state head) and
robdvt-unet-2 ones (the vein only, with a state head) still load.
"""

from __future__ import annotations

import copy
import hashlib
import io
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from robdvt.runtime.files import write_atomically

FORMAT = "robdvt-unet-3"
READABLE_FORMATS = ("robdvt-unet-1", "robdvt-unet-2", FORMAT)
SEGMENT_CLASSES = ("vein", "collapsed", "artery", "shadow")  # output channels, in this order
HEAD_BIAS = -4.0  # initial logit: the vein covers well under 1 % of a frame
LUMEN_STATES = ("open", "sliver", "closed", "absent")  # state head outputs, in this order
SLIVER_OPEN_FRACTION = 0.25  # a lumen open under this fraction of its rest area is a sliver


@dataclass(frozen=True)
class UNetConfig:
    base_channels: int = 8
    levels: int = 4            # pooling steps of the UNet body
    input_size: int = 128      # network input columns
    stem_channels: int = 0     # > 0: a full-resolution stem (see UNet), the body at half resolution
    input_rows: int = 0        # network input rows; 0: input_size (square)
    roi_rows: int = 0          # frame rows from the probe face the network sees; 0: all
    channels: tuple[int, ...] = ()  # width per level (levels + 1); (): base_channels · 2^level
    unshuffle_rows: int = 1    # space-to-depth factor along rows (see the module docstring)
    unshuffle_cols: int = 1    # same along columns
    state_head: bool = False   # frame-level lumen state logits (LUMEN_STATES)
    classes: int = 1           # output channels: SEGMENT_CLASSES[:classes]

    def __post_init__(self) -> None:
        object.__setattr__(self, "channels", tuple(int(c) for c in self.channels))
        for key in ("base_channels", "levels", "input_size", "unshuffle_rows", "unshuffle_cols",
                    "classes"):
            if getattr(self, key) < 1:
                raise ValueError(f"{key} must be ≥ 1, got {getattr(self, key)}")
        for key in ("stem_channels", "input_rows", "roi_rows"):
            if getattr(self, key) < 0:
                raise ValueError(f"{key} must be ≥ 0, got {getattr(self, key)}")
        if self.classes > len(SEGMENT_CLASSES):
            raise ValueError(f"classes {self.classes}: at most {len(SEGMENT_CLASSES)} "
                             f"({', '.join(SEGMENT_CLASSES)})")
        if self.channels and (len(self.channels) != self.levels + 1 or min(self.channels) < 1):
            raise ValueError(f"channels {list(self.channels)} must be {self.levels + 1} widths ≥ 1 "
                             f"(levels + 1)")
        unshuffled = self.unshuffle_rows * self.unshuffle_cols > 1
        if unshuffled and self.stem_channels:
            raise ValueError("stem_channels and unshuffle_rows/unshuffle_cols exclude each other")
        pooling = 2 ** (self.levels + (1 if self.stem_channels else 0))
        for key, factor in (("input_size", self.unshuffle_cols), ("input_rows", self.unshuffle_rows)):
            if getattr(self, key) % (pooling * factor):
                raise ValueError(f"{key} {getattr(self, key)} must be divisible by "
                                 f"{pooling * factor} (2**levels, stem and unshuffle)")

    @property
    def input_shape(self) -> tuple[int, int]:
        """(rows, columns) of the network input."""
        return (self.input_rows or self.input_size, self.input_size)

    @property
    def widths(self) -> list[int]:
        return list(self.channels) or [self.base_channels * 2 ** level
                                       for level in range(self.levels + 1)]


@dataclass(frozen=True)
class Detection:
    """How the network outputs become an observation (tuned on the validation set)."""

    threshold: float = 0.5       # pixel probability of "vein"
    min_area_px: int = 12        # smallest component (frame pixels) reported as the vein
    min_confidence: float = 0.6  # smallest mean probability of that component
    # With a state head, P(lumen) = P(open) + P(sliver): a component of at least min_area_px
    # is reported when P(lumen) ≥ head_accept even below min_confidence, and is not reported
    # when P(lumen) < head_reject. head_accept > 1 and head_reject 0 leave the pixels alone.
    head_accept: float = 2.0
    head_reject: float = 0.0
    state_temperature: float = 1.0  # softmax temperature of the state logits (calibration)


def _double_conv(inputs: int, outputs: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(inputs, outputs, 3, padding=1, bias=False), nn.BatchNorm2d(outputs),
        nn.ReLU(inplace=True),
        nn.Conv2d(outputs, outputs, 3, padding=1, bias=False), nn.BatchNorm2d(outputs),
        nn.ReLU(inplace=True),
    )


def _conv(inputs: int, outputs: int, stride: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(inputs, outputs, 3, stride=stride, padding=1, bias=False),
                         nn.BatchNorm2d(outputs), nn.ReLU(inplace=True))


def space_to_depth(x: torch.Tensor, rows: int, cols: int) -> torch.Tensor:
    """N×C×H×W → N×(C·rows·cols)×(H/rows)×(W/cols), each block of pixels in channels."""
    n, c, h, w = x.shape
    x = x.reshape(n, c, h // rows, rows, w // cols, cols).permute(0, 1, 3, 5, 2, 4)
    return x.reshape(n, c * rows * cols, h // rows, w // cols)


def depth_to_space(x: torch.Tensor, rows: int, cols: int) -> torch.Tensor:
    """The inverse of space_to_depth."""
    n, c, h, w = x.shape
    x = x.reshape(n, c // (rows * cols), rows, cols, h, w).permute(0, 1, 4, 2, 5, 3)
    return x.reshape(n, c // (rows * cols), h * rows, w * cols)


class UNet(nn.Module):
    """With stem_channels > 0 the input is first convolved at full resolution (one 3×3 layer
    of stem_channels) and brought to half resolution by a strided 3×3 convolution; the body
    runs there, and its output is brought back by a transposed convolution, joined with the
    stem's features and convolved once more before the head. With unshuffle the body runs on
    the folded input and the head predicts every sub-pixel (module docstring)."""

    def __init__(self, config: UNetConfig) -> None:
        super().__init__()
        self.config = config
        widths = config.widths
        stem = config.stem_channels
        self.folding = config.unshuffle_rows * config.unshuffle_cols
        if stem:
            self.stem = _conv(1, stem)
            self.stem_down = _conv(stem, widths[0], stride=2)
            self.stem_up = nn.ConvTranspose2d(widths[0], stem, 2, stride=2)
            self.stem_merge = _conv(2 * stem, stem)
        first = widths[0] if stem else self.folding
        self.encoders = nn.ModuleList(
            _double_conv(first if level == 0 else widths[level - 1], widths[level])
            for level in range(config.levels + 1))
        self.ups = nn.ModuleList(
            nn.ConvTranspose2d(widths[level + 1], widths[level], 2, stride=2)
            for level in range(config.levels))
        self.decoders = nn.ModuleList(
            _double_conv(2 * widths[level], widths[level]) for level in range(config.levels))
        self.head = nn.Conv2d(stem or widths[0], self.folding * config.classes, 1)
        nn.init.constant_(self.head.bias, HEAD_BIAS)
        self.state = nn.Linear(2 * widths[-1], len(LUMEN_STATES)) if config.state_head else None

    def outputs(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """N×1×R×C input in [0, 1] (R × C = input_shape) → (N×classes×R×C logits, N×4 lumen
        state logits or None without a state head)."""
        config = self.config
        if config.stem_channels:
            full = self.stem(x)
            x = self.stem_down(full)
        elif self.folding > 1:
            x = space_to_depth(x, config.unshuffle_rows, config.unshuffle_cols)
        skips = []
        for encoder in self.encoders[:-1]:
            x = encoder(x)
            skips.append(x)
            x = F.max_pool2d(x, 2)
        x = self.encoders[-1](x)
        state = None
        if self.state is not None:
            state = self.state(torch.cat([x.mean(dim=(2, 3)), x.amax(dim=(2, 3))], dim=1))
        for level in range(config.levels - 1, -1, -1):
            x = self.decoders[level](torch.cat([self.ups[level](x), skips[level]], dim=1))
        if config.stem_channels:
            x = self.stem_merge(torch.cat([self.stem_up(x), full], dim=1))
        logits = self.head(x)
        if self.folding > 1:
            logits = depth_to_space(logits, config.unshuffle_rows, config.unshuffle_cols)
        return logits, state

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """N×1×R×C input in [0, 1] → N×classes×R×C logits."""
        return self.outputs(x)[0]

    def roi_outputs(self, roi: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor | None]:
        """N×1×roi_rows×W frame pixels scaled to [0, 1] (the frame's ROI, see roi_of) → (N×classes×
        roi_rows×W logits, resampled in and out; state logits or None)."""
        shape = self.config.input_shape
        height, width = roi.shape[-2:]
        x = roi if (height, width) == shape else F.interpolate(roi, size=shape, mode="area")
        logits, state = self.outputs(x)
        if (height, width) != shape:
            logits = F.interpolate(logits, size=(height, width), mode="bilinear",
                                   align_corners=False)
        return logits, state

    def roi_of(self, frames: torch.Tensor) -> torch.Tensor:
        """The rows of N×1×H×W frames the network sees."""
        return frames[..., :self.config.roi_rows, :] if self.config.roi_rows else frames

    def frame_logits(self, frames: torch.Tensor) -> torch.Tensor:
        """N×1×H×W frames scaled to [0, 1] → N×classes×H×W logits (FRAME_OUTSIDE_ROI_LOGIT
        below the ROI)."""
        logits = self.roi_outputs(self.roi_of(frames))[0]
        height = frames.shape[-2]
        if logits.shape[-2] == height:
            return logits
        return F.pad(logits, (0, 0, 0, height - logits.shape[-2]), value=OUTSIDE_ROI_LOGIT)


OUTSIDE_ROI_LOGIT = -30.0  # "certainly not vein" for the frame rows below the ROI


def fold_batch_norm(model: UNet) -> UNet:
    """A copy in eval mode with every BatchNorm folded into the convolution before it (same
    outputs to float rounding)."""
    folded = copy.deepcopy(model).eval()
    for module in folded.modules():
        if not isinstance(module, nn.Sequential):
            continue
        for i in range(len(module) - 1):
            conv, norm = module[i], module[i + 1]
            if not (isinstance(conv, nn.Conv2d) and isinstance(norm, nn.BatchNorm2d)):
                continue
            scale = norm.weight / torch.sqrt(norm.running_var + norm.eps)
            bias = conv.bias if conv.bias is not None else torch.zeros_like(norm.running_mean)
            fused = nn.Conv2d(conv.in_channels, conv.out_channels, conv.kernel_size, conv.stride,
                              conv.padding, bias=True)
            with torch.no_grad():
                fused.weight.copy_(conv.weight * scale.view(-1, 1, 1, 1))
                fused.bias.copy_((bias - norm.running_mean) * scale + norm.bias)
            module[i] = fused
            module[i + 1] = nn.Identity()
    return folded


def inference_copy(model: UNet) -> UNet:
    """fold_batch_norm in channels-last layout (measured ~2× faster in eager torch on one core
    with the full-resolution stem, ~1.3× without)."""
    return fold_batch_norm(model).to(memory_format=torch.channels_last)


class RoiGraph(nn.Module):
    """roi_outputs as a module with only tensor outputs (what the ONNX exporter traces)."""

    def __init__(self, model: UNet) -> None:
        super().__init__()
        self.model = model

    def forward(self, roi: torch.Tensor) -> tuple[torch.Tensor, ...]:
        logits, state = self.model.roi_outputs(roi)
        return (logits,) if state is None else (logits, state)


def onnx_graph(model: UNet, roi_shape: tuple[int, int]) -> bytes:
    """The BN-folded model's roi_outputs for one 1×1×rows×cols ROI as an ONNX graph (opset 17)."""
    graph = RoiGraph(fold_batch_norm(model))
    buffer = io.BytesIO()
    with warnings.catch_warnings():
        # torch 2.13 calls its TorchScript-based exporter legacy; it needs no onnxscript and
        # exports this convolution-only graph exactly (checked against torch by the tests).
        # The graph is for this one ROI shape, so shape tests fixed at tracing are intended.
        warnings.simplefilter("ignore", DeprecationWarning)
        warnings.simplefilter("ignore", torch.jit.TracerWarning)
        torch.onnx.export(graph, torch.zeros(1, 1, *roi_shape), buffer, dynamo=False,
                          opset_version=ONNX_OPSET, input_names=["roi"],
                          output_names=["logits", "state"][:2 if model.state is not None else 1])
    return buffer.getvalue()


ONNX_OPSET = 17
ONNX_CACHE_FORMAT = "robdvt onnx cache 1"


def onnx_cache_path(checkpoint: Path) -> Path:
    """Where the ONNX graph exported from the checkpoint file `checkpoint` is kept: beside it."""
    return checkpoint.with_name(f"{checkpoint.name}.onnx-cache")


def _onnx_cache_key(checkpoint: Path, roi_shape: tuple[int, int]) -> str:
    """What the exported graph depends on: the checkpoint's bytes, the exporter (torch's
    version, the opset) and the ROI shape it is traced for."""
    digest = hashlib.sha256(checkpoint.read_bytes())
    digest.update(f"|torch {torch.__version__}|opset {ONNX_OPSET}|roi {roi_shape[0]}x"
                  f"{roi_shape[1]}".encode())
    return digest.hexdigest()


def cached_onnx_graph(checkpoint: Path, model: UNet, roi_shape: tuple[int, int]) -> bytes:
    """onnx_graph(model, roi_shape) of `model`, the model loaded from the checkpoint file
    `checkpoint`, exported once and then read from onnx_cache_path(checkpoint). The cache is one
    header line (ONNX_CACHE_FORMAT, the key of _onnx_cache_key and the SHA-256 of the graph) and
    the graph; a cache of another key (the checkpoint retrained, another torch) or whose graph
    does not match its hash (damaged) is exported again and replaced, written atomically. A cache
    that cannot be written (a read-only directory) costs only the export: a warning says so."""
    checkpoint = Path(checkpoint)
    cache = onnx_cache_path(checkpoint)
    key = _onnx_cache_key(checkpoint, roi_shape)
    try:
        header, _, graph = cache.read_bytes().partition(b"\n")
        if header.decode("ascii", "replace").split() == [
                *ONNX_CACHE_FORMAT.split(), key, hashlib.sha256(graph).hexdigest()]:
            return graph
    except OSError:
        pass  # no cache yet (or unreadable): export
    graph = onnx_graph(model, roi_shape)
    header = f"{ONNX_CACHE_FORMAT} {key} {hashlib.sha256(graph).hexdigest()}\n".encode()
    try:
        write_atomically(cache, header + graph)
    except OSError as error:
        warnings.warn(f"{cache}: cannot keep the exported ONNX graph ({error.strerror or error}); "
                      "it is exported again at every start", stacklevel=2)
    return graph


class OnnxRuntimeModel:
    """roi_outputs through ONNX Runtime's CPU provider on `threads` threads (measured ~2× faster
    than eager torch here for these small convolutions, batch 1)."""

    def __init__(self, model: UNet, roi_shape: tuple[int, int], threads: int = 1,
                 graph: bytes | None = None) -> None:
        """`graph`: onnx_graph(model, roi_shape) if already exported (cached_onnx_graph)."""
        import onnxruntime

        options = onnxruntime.SessionOptions()
        options.intra_op_num_threads = threads
        options.inter_op_num_threads = 1
        options.execution_mode = onnxruntime.ExecutionMode.ORT_SEQUENTIAL
        options.graph_optimization_level = onnxruntime.GraphOptimizationLevel.ORT_ENABLE_ALL
        self.roi_shape = roi_shape
        self.session = onnxruntime.InferenceSession(graph or onnx_graph(model, roi_shape),
                                                    options, providers=["CPUExecutionProvider"])

    def __call__(self, roi: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """1×1×rows×cols float32 in [0, 1] → (1×classes×rows×cols logits, 1×4 state logits or
        None)."""
        outputs = self.session.run(None, {"roi": roi})
        return outputs[0], (outputs[1] if len(outputs) > 1 else None)


def parameter_count(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


@dataclass
class Checkpoint:
    model: UNet
    geometry: dict            # width, height, footprint, depth of the frames it was trained on
    detection: Detection
    metadata: dict = field(default_factory=dict)


def save_checkpoint(path: Path, checkpoint: Checkpoint) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    config = asdict(checkpoint.model.config)
    config["channels"] = list(config["channels"])
    torch.save({
        "format": FORMAT,
        "config": config,
        "state_dict": checkpoint.model.state_dict(),
        "geometry": checkpoint.geometry,
        "detection": asdict(checkpoint.detection),
        "metadata": checkpoint.metadata,
    }, path)


def load_checkpoint(path: Path) -> Checkpoint:
    """Reads a checkpoint written by save_checkpoint; the model is in eval mode."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: segmentation checkpoint not found")
    try:
        data = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as error:  # torch raises several types for a corrupt or foreign file
        raise ValueError(f"{path}: not a readable torch checkpoint ({error})") from error
    if not isinstance(data, dict) or data.get("format") not in READABLE_FORMATS:
        raise ValueError(f"{path}: not a {' or '.join(READABLE_FORMATS)} checkpoint (field "
                         f"'format' is "
                         f"{data.get('format') if isinstance(data, dict) else type(data).__name__!r})")
    for key in ("config", "state_dict", "geometry", "detection"):
        if key not in data:
            raise ValueError(f"{path}: checkpoint lacks field '{key}'")
    try:
        config = UNetConfig(**data["config"])
        detection = Detection(**data["detection"])
    except TypeError as error:
        raise ValueError(f"{path}: field 'config' or 'detection' has an unknown key ({error})") \
            from error
    model = UNet(config)
    model.load_state_dict(data["state_dict"])
    model.eval()
    return Checkpoint(model, dict(data["geometry"]), detection, dict(data.get("metadata", {})))
