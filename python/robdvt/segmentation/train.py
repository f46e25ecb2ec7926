"""`robdvt seg train`: the vein UNet trained on simulated, randomised B-mode frames (CPU).

Training set: `train_n` frames of `robdvt sim us-dataset --randomize --seed data_seed`;
validation set: `val_n` frames of the same with `val_seed` (other phantoms: the report counts
phantom seeds the two share). Both are generated into `cache` at first use (robdvt.segmentation.data).

Loss (loss_function): binary cross-entropy plus a per-frame soft Dice over every frame, both on the
logits resampled to the frame's own 256×256 pixels (the evaluated output). AdamW, linear warm-up
then cosine decay of the learning rate, `epochs` passes over the training set in a seeded order with
seeded augmentation. After each epoch the model is scored on the validation set; the checkpoint
keeps the epoch with the best validation score (dice + detection_rate − false_positive_rate) and the
detection settings (minimum component area and confidence) that maximise the same score on the
validation set. Data, initialisation, batch order and augmentation are all seeded. The defaults are
the settings of the shipped models/segmentation/unet.pt.

Writes OUT (checkpoint) and OUT with suffix .json (metadata: exact command, seeds, data sizes,
per-epoch history, validation metrics, wall time).
"""

from __future__ import annotations

import copy
import json
import math
import platform
import time
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from robdvt.runtime.controller_process import DEFAULT_PHANTOM, REPO_ROOT
from robdvt.segmentation.data import Augmenter, FrameSet, as_tensors, generated_frame_set
from robdvt.segmentation.evaluate import FrameScore, Truth, open_fraction, score_frame, summarise
from robdvt.segmentation.model import (
    Checkpoint,
    Detection,
    UNet,
    UNetConfig,
    parameter_count,
    save_checkpoint,
)
from robdvt.segmentation.segmenter import segmentation_of

DEFAULT_CACHE = REPO_ROOT / "out" / "seg" / "data"
WARMUP_STEPS = 100  # at most; a tenth of all steps on short runs
MIN_AREA_CHOICES = (4, 8, 12, 20, 30, 50)                     # pixels
MIN_CONFIDENCE_CHOICES = (0.5, 0.55, 0.6, 0.65, 0.7, 0.75, 0.8, 0.85, 0.9)


@dataclass
class TrainSettings:
    train_n: int = 8000
    val_n: int = 600
    data_seed: int = 1
    val_seed: int = 2
    seed: int = 0
    epochs: int = 12
    batch_size: int = 16
    learning_rate: float = 3e-3
    weight_decay: float = 1e-4
    base_channels: int = 8
    levels: int = 4
    input_size: int = 128
    stem_channels: int = 8
    input_rows: int = 0
    threads: int = 2
    phantom: str = str(DEFAULT_PHANTOM.relative_to(REPO_ROOT))  # relative: to the repository

    def command(self, out: Path) -> str:
        """The `robdvt seg train` command line with every setting spelled out."""
        parts = ["robdvt seg train", f"--out {out}"]
        for key, value in asdict(self).items():
            parts.append(f"--{key.replace('_', '-')} {value}")
        return " ".join(parts)

    def check(self) -> None:
        for key in ("train_n", "val_n", "epochs", "batch_size", "threads"):
            if getattr(self, key) < 1:
                raise ValueError(f"--{key.replace('_', '-')}: must be ≥ 1, got {getattr(self, key)}")
        if self.learning_rate <= 0:
            raise ValueError(f"--learning-rate: must be > 0, got {self.learning_rate}")


def loss_function(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Binary cross-entropy + mean over frames of (1 − soft Dice), smoothed by 1 pixel. Every
    frame counts the same, however compressed its vein (a batch-pooled Dice would let thin
    lumens vanish), and a frame without a vein scores 1 / (1 + predicted mass): a false blob of
    a few dozen pixels costs nearly a whole frame, as it would in the exam."""
    bce = F.binary_cross_entropy_with_logits(logits, target)
    probability = torch.sigmoid(logits)
    dims = (1, 2, 3)
    overlap = (probability * target).sum(dims)
    dice = (2.0 * overlap + 1.0) / (probability.sum(dims) + target.sum(dims) + 1.0)
    return bce + (1.0 - dice).mean()


def _truths(frames: FrameSet) -> list[Truth]:
    return [Truth(frames.masks[i] > 0, float(record["force"]), bool(record["thrombosed"]), None, 0.0,
                  open_fraction(record["lumen_area_mm2"], record["rest_area_mm2"]))
            for i, record in enumerate(frames.records)]


def validation_probabilities(model: UNet, frames: FrameSet, batch: int = 32) -> np.ndarray:
    model.eval()
    out = np.empty(frames.images.shape, dtype=np.float32)
    with torch.inference_mode():
        for start in range(0, len(frames), batch):
            x, _ = as_tensors(frames.images[start:start + batch], frames.masks[start:start + batch])
            out[start:start + batch] = torch.sigmoid(model.frame_logits(x))[:, 0].numpy()
    return out


def score_probabilities(detection: Detection, probabilities: np.ndarray, truths: list[Truth],
                        geometry: dict) -> list[FrameScore]:
    return [score_frame(segmentation_of(probability, detection), truth, geometry)
            for probability, truth in zip(probabilities, truths)]


def validation_score(summary: dict) -> float:
    return ((summary["dice"] or 0.0) + (summary["detection_rate"] or 0.0)
            - (summary["false_positive_rate"] or 0.0))


def tune_detection(checkpoint: Checkpoint, probabilities: np.ndarray, truths: list[Truth]
                   ) -> tuple[Detection, dict]:
    """The detection settings with the best validation_score, and their validation summary."""
    best: tuple[float, Detection, dict] | None = None
    for min_area in MIN_AREA_CHOICES:
        for min_confidence in MIN_CONFIDENCE_CHOICES:
            detection = Detection(min_area_px=min_area, min_confidence=min_confidence)
            summary = summarise(score_probabilities(detection, probabilities, truths,
                                                    checkpoint.geometry))
            value = validation_score(summary)
            if best is None or value > best[0] + 1e-9:
                best = (value, detection, summary)
    assert best is not None
    checkpoint.detection = best[1]
    return best[1], best[2]


def train(settings: TrainSettings, out: Path, cache: Path = DEFAULT_CACHE,
          progress: bool = True) -> dict:
    """Trains, writes the checkpoint and its metadata JSON; returns the metadata."""
    settings.check()
    started = time.monotonic()
    torch.set_num_threads(settings.threads)
    torch.manual_seed(settings.seed)
    phantom = REPO_ROOT / settings.phantom
    train_set = generated_frame_set(phantom, settings.train_n, settings.data_seed,
                                    cache / f"train-seed{settings.data_seed}-n{settings.train_n}",
                                    progress)
    val_set = generated_frame_set(phantom, settings.val_n, settings.val_seed,
                                  cache / f"val-seed{settings.val_seed}-n{settings.val_n}", progress)
    data_seconds = time.monotonic() - started
    geometry = {key: train_set.summary["geometry"][key]
                for key in ("width", "height", "footprint", "depth")}
    val_truths = _truths(val_set)

    architecture = {key.name: getattr(settings, key.name) for key in fields(UNetConfig)}
    model = UNet(UNetConfig(**architecture))
    optimiser = torch.optim.AdamW(model.parameters(), lr=settings.learning_rate,
                                  weight_decay=settings.weight_decay)
    steps_per_epoch = math.ceil(len(train_set) / settings.batch_size)
    total_steps = steps_per_epoch * settings.epochs

    warmup = max(1, min(WARMUP_STEPS, total_steps // 10))

    def learning_rate_factor(step: int) -> float:
        if step < warmup:
            return (step + 1) / warmup
        progress_fraction = (step - warmup) / max(1, total_steps - warmup)
        return 0.5 * (1.0 + math.cos(math.pi * min(1.0, progress_fraction)))

    schedule = torch.optim.lr_scheduler.LambdaLR(optimiser, learning_rate_factor)
    order_rng = np.random.default_rng(settings.seed)
    augment = Augmenter(settings.seed + 1)
    history = []
    best: tuple[float, dict, int] | None = None
    bar = tqdm(total=total_steps, desc="seg train", unit="batch", disable=not progress)
    train_started = time.monotonic()
    for epoch in range(settings.epochs):
        model.train()
        order = order_rng.permutation(len(train_set))
        losses = []
        for start in range(0, len(order), settings.batch_size):
            index = np.sort(order[start:start + settings.batch_size])
            x, y = augment(train_set.images[index], train_set.masks[index])
            loss = loss_function(model.frame_logits(x), y)
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            optimiser.step()
            schedule.step()
            losses.append(float(loss.detach()))
            bar.update()
            bar.set_postfix(epoch=epoch + 1, loss=f"{np.mean(losses[-50:]):.4f}")
        probabilities = validation_probabilities(model, val_set)
        summary = summarise(score_probabilities(Detection(), probabilities, val_truths, geometry))
        value = validation_score(summary)
        history.append({"epoch": epoch + 1, "train_loss": float(np.mean(losses)),
                        "val_dice": summary["dice"], "val_detection_rate": summary["detection_rate"],
                        "val_false_positive_rate": summary["false_positive_rate"],
                        "val_centroid_err_mm": summary["centroid_err_mm"], "val_score": value})
        bar.write(f"epoch {epoch + 1}: train loss {np.mean(losses):.4f}, val dice "
                  f"{summary['dice']:.4f}, detection {summary['detection_rate']:.3f}, false "
                  f"positives {summary['false_positive_rate']:.3f}")
        if best is None or value > best[0]:
            best = (value, copy.deepcopy(model.state_dict()), epoch + 1)
    bar.close()
    train_seconds = time.monotonic() - train_started
    assert best is not None
    model.load_state_dict(best[1])
    checkpoint = Checkpoint(model, geometry, Detection())
    detection, val_summary = tune_detection(checkpoint, validation_probabilities(model, val_set),
                                            val_truths)
    shared = train_set.phantom_seeds & val_set.phantom_seeds
    metadata = {
        "command": settings.command(out),
        "settings": asdict(settings),
        "model": {**asdict(model.config), "parameters": parameter_count(model)},
        "geometry": geometry,
        "detection": asdict(detection),
        "best_epoch": best[2],
        "history": history,
        "validation": {key: val_summary[key] for key in (
            "frames", "present", "absent", "dice", "iou", "centroid_err_mm", "detection_rate",
            "false_positive_rate", "dice_thrombosed")},
        "training_frames": len(train_set),
        "training_phantoms": len(train_set.phantom_seeds),
        "validation_frames": len(val_set),
        "validation_phantoms": len(val_set.phantom_seeds),
        "phantom_seeds_shared_by_training_and_validation": len(shared),
        "training_phantom_seeds": sorted(train_set.phantom_seeds),
        "wall_time_s": {"data": data_seconds, "training": train_seconds,
                        "total": time.monotonic() - started},
        "torch": str(torch.__version__),
        "machine": {"processor": platform.processor() or platform.machine(),
                    "threads": settings.threads},
    }
    checkpoint.metadata = metadata
    save_checkpoint(out, checkpoint)
    metadata["checkpoint_bytes"] = out.stat().st_size
    out.with_suffix(".json").write_text(json.dumps(metadata, indent=2) + "\n")
    return metadata
