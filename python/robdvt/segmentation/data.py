"""Training data for the UNet, made from seeds: randomised `robdvt sim us-dataset --randomize`
sets (robdvt.sim.dataset: a new random phantom, with each variant drawn with its probability,
and ultrasound appearance every SAMPLES_PER_PHANTOM frames; scan, compression-ramp and
out-of-view placements), generated into a cache directory at first use and read back; nothing is
downloaded and no dataset is committed. A cache directory is reused only if its dataset.json
records the same count, seed, stream and phantom.

Targets (SEGMENT_CLASSES, one channel each, over the frame's pixels): the lumen of any vein
(labels 1–254), the coapted walls of a (nearly) closed vein (walls), the artery's lumen (label
255) and the uncoupled columns (column_coupled 0, every row).

Augmentation (training only, per sample, on the frame's own pixels): mirror across the image
centre line (a mirrored probe sees a mirrored arm), a lateral shift of up to MAX_SHIFT_PX
columns with black fill (its target is shadow: no echo), brightness,
contrast and gamma changes, a Gaussian blur and additive noise. The targets follow the
geometric changes only.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from PIL import Image
from tqdm import tqdm

from robdvt.segmentation.model import SEGMENT_CLASSES
from robdvt.sim.dataset import DATASET_STREAM, write_dataset

MAX_SHIFT_PX = 24
GAIN_RANGE = (0.75, 1.3)
CONTRAST_RANGE = (0.8, 1.25)
GAMMA_RANGE = (0.75, 1.35)
NOISE_SIGMA_MAX = 0.04        # of full scale
BLUR_PROBABILITY = 0.3
BLUR_SIGMA_RANGE = (0.4, 1.2)  # pixels
ARTERY_LABEL = 255


@dataclass
class FrameSet:
    images: np.ndarray    # N×H×W uint8
    labels: np.ndarray    # N×H×W uint8: 0, vein k → k + 1, ARTERY_LABEL
    walls: np.ndarray     # N×H×W bool, coapted walls
    coupled: np.ndarray   # N×W bool, coupled columns
    records: list[dict]   # samples.jsonl rows
    summary: dict         # dataset.json

    def __len__(self) -> int:
        return len(self.images)

    @property
    def phantom_seeds(self) -> set[int]:
        return {int(record["phantom_seed"]) for record in self.records}

    def targets(self, index: np.ndarray) -> np.ndarray:
        """N×len(SEGMENT_CLASSES)×H×W float32 targets of the frames `index` (module docstring)."""
        labels = self.labels[index]
        out = np.zeros((len(index), len(SEGMENT_CLASSES), *labels.shape[1:]), dtype=np.float32)
        out[:, 0] = (labels > 0) & (labels < ARTERY_LABEL)
        out[:, 1] = self.walls[index]
        out[:, 2] = labels == ARTERY_LABEL
        out[:, 3] = ~self.coupled[index][:, None, :]
        return out


def load_frame_set(directory: Path, progress: bool = True) -> FrameSet:
    """Reads a dataset directory written by `robdvt sim us-dataset`."""
    directory = Path(directory)
    summary_path = directory / "dataset.json"
    if not summary_path.is_file():
        raise FileNotFoundError(f"{summary_path}: not a us-dataset directory")
    summary = json.loads(summary_path.read_text())
    with open(directory / "samples.jsonl") as lines:
        records = [json.loads(line) for line in lines if line.strip()]
    if len(records) != summary["count"]:
        raise ValueError(f"{directory}/samples.jsonl: {len(records)} samples, dataset.json says "
                         f"{summary['count']}")
    height, width = summary["geometry"]["height"], summary["geometry"]["width"]
    images = np.empty((len(records), height, width), dtype=np.uint8)
    labels = np.empty((len(records), height, width), dtype=np.uint8)
    walls = np.empty((len(records), height, width), dtype=bool)
    coupled = np.empty((len(records), width), dtype=bool)
    for i, record in enumerate(tqdm(records, desc=f"load {directory.name}", unit="frame",
                                    disable=not progress)):
        images[i] = np.asarray(Image.open(directory / record["image"]))
        labels[i] = np.asarray(Image.open(directory / record["labels"]))
        walls[i] = np.asarray(Image.open(directory / record["walls"])) > 0
        coupled[i] = np.frombuffer(record["column_coupled"].encode(), dtype=np.uint8) == ord("1")
    return FrameSet(images, labels, walls, coupled, records, summary)


def generated_frame_set(phantom: Path, n: int, seed: int, cache: Path,
                        progress: bool = True) -> FrameSet:
    """A randomised us-dataset of n frames from `seed`, generated into `cache` unless it is
    already there."""
    summary_path = cache / "dataset.json"
    if summary_path.is_file():
        summary = json.loads(summary_path.read_text())
        if (summary.get("count"), summary.get("seed"), summary.get("randomize"),
                summary.get("stream"), summary.get("phantom")) == (n, seed, True, DATASET_STREAM,
                                                                   str(phantom)):
            return load_frame_set(cache, progress)
    write_dataset(Path(phantom), n, cache, randomized=True, seed=seed, progress=progress)
    return load_frame_set(cache, progress)


def _gaussian_kernel(sigma: float) -> torch.Tensor:
    radius = max(1, int(np.ceil(2.5 * sigma)))
    x = torch.arange(-radius, radius + 1, dtype=torch.float32)
    kernel = torch.exp(-0.5 * (x / sigma) ** 2)
    return kernel / kernel.sum()


class Augmenter:
    """Random augmentation of training batches (see the module docstring)."""

    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)

    def __call__(self, images: np.ndarray, targets: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        """N×H×W uint8 images and N×C×H×W targets → N×1×H×W images in [0, 1], N×C×H×W targets."""
        rng = self.rng
        images = images.copy()
        targets = targets.copy()
        for i in range(len(images)):
            if rng.random() < 0.5:
                images[i] = images[i, :, ::-1]
                targets[i] = targets[i, :, :, ::-1]
            shift = int(rng.integers(-MAX_SHIFT_PX, MAX_SHIFT_PX + 1))
            if shift:
                images[i] = np.roll(images[i], shift, axis=1)
                targets[i] = np.roll(targets[i], shift, axis=2)
                edge = slice(0, shift) if shift > 0 else slice(shift, None)
                images[i][:, edge] = 0
                targets[i][:, :, edge] = 0
                targets[i][SEGMENT_CLASSES.index("shadow"), :, edge] = 1  # black: no echo
        x = torch.from_numpy(images).float().div_(255.0)[:, None]
        y = torch.from_numpy(np.ascontiguousarray(targets))
        n = len(x)
        for i in range(n):
            if rng.random() < BLUR_PROBABILITY:
                kernel = _gaussian_kernel(float(rng.uniform(*BLUR_SIGMA_RANGE)))
                pad = len(kernel) // 2
                xi = F.conv2d(F.pad(x[i:i + 1], (pad, pad, 0, 0), mode="replicate"),
                              kernel.view(1, 1, 1, -1))
                x[i:i + 1] = F.conv2d(F.pad(xi, (0, 0, pad, pad), mode="replicate"),
                                      kernel.view(1, 1, -1, 1))
        gain = torch.from_numpy(rng.uniform(*GAIN_RANGE, n)).float().view(n, 1, 1, 1)
        contrast = torch.from_numpy(rng.uniform(*CONTRAST_RANGE, n)).float().view(n, 1, 1, 1)
        gamma = torch.from_numpy(rng.uniform(*GAMMA_RANGE, n)).float().view(n, 1, 1, 1)
        sigma = torch.from_numpy(rng.uniform(0.0, NOISE_SIGMA_MAX, n)).float().view(n, 1, 1, 1)
        coupled = x > 0
        mean = (x.sum(dim=(2, 3), keepdim=True) /
                coupled.sum(dim=(2, 3), keepdim=True).clamp(min=1))
        x = ((x - mean) * contrast + mean) * gain
        x = x.clamp(0.0, 1.0) ** gamma
        noise = torch.from_numpy(rng.standard_normal(x.shape, dtype=np.float32)) * sigma
        x = torch.where(coupled, (x + noise).clamp(0.0, 1.0), x)
        return x, y


def as_tensors(images: np.ndarray, targets: np.ndarray | None = None
               ) -> tuple[torch.Tensor, torch.Tensor | None]:
    """Un-augmented N×1×H×W float images in [0, 1] (and targets as a tensor)."""
    x = torch.from_numpy(np.ascontiguousarray(images)).float().div_(255.0)[:, None]
    return x, None if targets is None else torch.from_numpy(np.ascontiguousarray(targets))
