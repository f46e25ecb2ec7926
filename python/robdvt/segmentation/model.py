"""The UNet that separates the target vein from everything else in a B-mode frame.

A plain UNet (Ronneberger et al. 2015, as in the paper's Alg. 2 line 5): `levels` encoder stages
of two 3×3 conv–BN–ReLU layers with 2×2 max pooling between them, a bottleneck, and a decoder of
2×2 transposed convolutions with skip connections; one output channel, the vein logit. Widths
double per level from `base_channels`.

Frames (H×W 8-bit, row 0 at the probe face) are resampled to input_rows × input_size (rows ×
columns; input_rows 0 means square) by area averaging, scaled to [0, 1], segmented, and the
logits resampled bilinearly back to H×W, so masks and centroids are in the frame's own pixels.
More rows than columns keep depth resolution for compressed lumens, which are thin in depth
and wide across.

Checkpoints are plain dicts (torch.save; loaded with weights_only=True): FORMAT, the UNetConfig,
the state dict, the frame geometry the model was trained for, the detection settings and the
training metadata.
"""

from __future__ import annotations

import copy
from dataclasses import asdict, dataclass, field
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

FORMAT = "robdvt-unet-1"
HEAD_BIAS = -4.0  # initial logit: the vein covers well under 1 % of a frame


@dataclass(frozen=True)
class UNetConfig:
    base_channels: int = 8
    levels: int = 4          # pooling steps of the UNet body
    input_size: int = 128    # network input columns
    stem_channels: int = 0   # > 0: a full-resolution stem (see UNet), the body at half resolution
    input_rows: int = 0      # network input rows; 0: input_size (square)

    def __post_init__(self) -> None:
        for key in ("base_channels", "levels", "input_size"):
            if getattr(self, key) < 1:
                raise ValueError(f"{key} must be ≥ 1, got {getattr(self, key)}")
        for key in ("stem_channels", "input_rows"):
            if getattr(self, key) < 0:
                raise ValueError(f"{key} must be ≥ 0, got {getattr(self, key)}")
        steps = self.levels + (1 if self.stem_channels else 0)
        for key in ("input_size", "input_rows"):
            if getattr(self, key) % (2 ** steps):
                raise ValueError(f"{key} {getattr(self, key)} must be divisible by 2**{steps} = "
                                 f"{2 ** steps}")

    @property
    def input_shape(self) -> tuple[int, int]:
        """(rows, columns) of the network input."""
        return (self.input_rows or self.input_size, self.input_size)


@dataclass(frozen=True)
class Detection:
    """How a probability map becomes an observation (tuned on the validation set)."""

    threshold: float = 0.5      # pixel probability of "vein"
    min_area_px: int = 12       # smallest component (frame pixels) reported as the vein
    min_confidence: float = 0.6  # smallest mean probability of that component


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


class UNet(nn.Module):
    """With stem_channels > 0 the input is first convolved at full resolution (one 3×3 layer
    of stem_channels) and brought to half resolution by a strided 3×3 convolution; the body
    runs there, and its output is brought back by a transposed convolution, joined with the
    stem's features and convolved once more before the head: full-resolution output for
    thin (compressed) lumens at a fraction of a full-resolution UNet's cost."""

    def __init__(self, config: UNetConfig) -> None:
        super().__init__()
        self.config = config
        widths = [config.base_channels * 2 ** level for level in range(config.levels + 1)]
        stem = config.stem_channels
        if stem:
            self.stem = _conv(1, stem)
            self.stem_down = _conv(stem, widths[0], stride=2)
            self.stem_up = nn.ConvTranspose2d(widths[0], stem, 2, stride=2)
            self.stem_merge = _conv(2 * stem, stem)
        self.encoders = nn.ModuleList(
            _double_conv((widths[0] if stem else 1) if level == 0 else widths[level - 1],
                         widths[level])
            for level in range(config.levels + 1))
        self.ups = nn.ModuleList(
            nn.ConvTranspose2d(widths[level + 1], widths[level], 2, stride=2)
            for level in range(config.levels))
        self.decoders = nn.ModuleList(
            _double_conv(2 * widths[level], widths[level]) for level in range(config.levels))
        self.head = nn.Conv2d(stem or widths[0], 1, 1)
        nn.init.constant_(self.head.bias, HEAD_BIAS)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """N×1×R×C input in [0, 1] (R × C = input_shape) → N×1×R×C vein logits."""
        if self.config.stem_channels:
            full = self.stem(x)
            x = self.stem_down(full)
        skips = []
        for encoder in self.encoders[:-1]:
            x = encoder(x)
            skips.append(x)
            x = F.max_pool2d(x, 2)
        x = self.encoders[-1](x)
        for level in range(self.config.levels - 1, -1, -1):
            x = self.decoders[level](torch.cat([self.ups[level](x), skips[level]], dim=1))
        if self.config.stem_channels:
            x = self.stem_merge(torch.cat([self.stem_up(x), full], dim=1))
        return self.head(x)

    def frame_logits(self, frames: torch.Tensor) -> torch.Tensor:
        """N×1×H×W frames scaled to [0, 1] → N×1×H×W logits (resampled in and out)."""
        shape = self.config.input_shape
        height, width = frames.shape[-2:]
        x = frames if (height, width) == shape else F.interpolate(frames, size=shape, mode="area")
        logits = self(x)
        if (height, width) == shape:
            return logits
        return F.interpolate(logits, size=(height, width), mode="bilinear", align_corners=False)


def inference_copy(model: UNet) -> UNet:
    """A copy for CPU inference: every BatchNorm folded into the convolution before it (same
    outputs to float rounding) and weights in channels-last layout (measured ~2× faster on
    one core with the full-resolution stem, ~1.3× without)."""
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
    return folded.to(memory_format=torch.channels_last)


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
    torch.save({
        "format": FORMAT,
        "config": asdict(checkpoint.model.config),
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
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError(f"{path}: not a {FORMAT} checkpoint (field 'format' is "
                         f"{data.get('format') if isinstance(data, dict) else type(data).__name__!r})")
    for key in ("config", "state_dict", "geometry", "detection"):
        if key not in data:
            raise ValueError(f"{path}: checkpoint lacks field '{key}'")
    model = UNet(UNetConfig(**data["config"]))
    model.load_state_dict(data["state_dict"])
    model.eval()
    return Checkpoint(model, dict(data["geometry"]), Detection(**data["detection"]),
                      dict(data.get("metadata", {})))
