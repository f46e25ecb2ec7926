"""Training data for the vein UNet: `robdvt sim us-dataset --randomize` sets, made from seeds.

Sets are generated at training time by robdvt.sim.dataset.write_dataset (a new random phantom
and ultrasound appearance every SAMPLES_PER_PHANTOM frames, random s, force and lateral offset)
into a cache directory and read back; nothing is downloaded and no dataset is committed. A cache
directory is reused only if its dataset.json records the same count, seed and phantom.

Augmentation (training only, per sample, on the frame's own pixels): mirror across the image
centre line (a mirrored probe sees a mirrored arm: vein and artery sides are random anyway), a
lateral shift of up to MAX_SHIFT_PX columns with black fill (the vein off-centre), brightness,
contrast and gamma changes, a Gaussian blur and additive noise. The mask follows the geometric
changes only.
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

from robdvt.sim.dataset import write_dataset

MAX_SHIFT_PX = 24
GAIN_RANGE = (0.75, 1.3)
CONTRAST_RANGE = (0.8, 1.25)
GAMMA_RANGE = (0.75, 1.35)
NOISE_SIGMA_MAX = 0.04        # of full scale
BLUR_PROBABILITY = 0.3
BLUR_SIGMA_RANGE = (0.4, 1.2)  # pixels


@dataclass
class FrameSet:
    images: np.ndarray    # N×H×W uint8
    masks: np.ndarray     # N×H×W uint8, 1 inside the vein
    records: list[dict]   # samples.jsonl rows
    summary: dict         # dataset.json

    def __len__(self) -> int:
        return len(self.images)

    @property
    def phantom_seeds(self) -> set[int]:
        return {int(record["phantom_seed"]) for record in self.records}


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
    masks = np.empty((len(records), height, width), dtype=np.uint8)
    for i, record in enumerate(tqdm(records, desc=f"load {directory.name}", unit="frame",
                                    disable=not progress)):
        images[i] = np.asarray(Image.open(directory / record["image"]))
        masks[i] = np.asarray(Image.open(directory / record["mask"])) > 0
    return FrameSet(images, masks, records, summary)


def generated_frame_set(phantom: Path, n: int, seed: int, cache: Path,
                        progress: bool = True) -> FrameSet:
    """A randomised us-dataset of n frames from `seed`, generated into `cache` unless it is
    already there."""
    summary_path = cache / "dataset.json"
    if summary_path.is_file():
        summary = json.loads(summary_path.read_text())
        if (summary.get("count"), summary.get("seed"), summary.get("randomize"),
                summary.get("phantom")) == (n, seed, True, str(phantom)):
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

    def __call__(self, images: np.ndarray, masks: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
        """N×H×W uint8 images and masks → N×1×H×W float tensors (images in [0, 1])."""
        rng = self.rng
        images = images.copy()
        masks = masks.copy()
        for i in range(len(images)):
            if rng.random() < 0.5:
                images[i] = images[i, :, ::-1]
                masks[i] = masks[i, :, ::-1]
            shift = int(rng.integers(-MAX_SHIFT_PX, MAX_SHIFT_PX + 1))
            if shift:
                images[i] = np.roll(images[i], shift, axis=1)
                masks[i] = np.roll(masks[i], shift, axis=1)
                edge = slice(0, shift) if shift > 0 else slice(shift, None)
                images[i][:, edge] = 0
                masks[i][:, edge] = 0
        x = torch.from_numpy(images).float().div_(255.0)[:, None]
        y = torch.from_numpy(masks).float()[:, None]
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


def as_tensors(images: np.ndarray, masks: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
    """Un-augmented N×1×H×W float tensors (images in [0, 1])."""
    return (torch.from_numpy(np.ascontiguousarray(images)).float().div_(255.0)[:, None],
            torch.from_numpy(np.ascontiguousarray(masks)).float()[:, None])
