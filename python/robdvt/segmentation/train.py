"""`robdvt seg train`: the UNet trained on simulated, randomised B-mode frames (CPU).

Training set: `train_n` frames of `robdvt sim us-dataset --randomize --seed data_seed`
(robdvt.sim.dataset: random phantoms with every variant drawn, scan, compression-ramp and
out-of-view placements, the artery at a random phase of its pulse, frames of every depth preset
resampled to the model's geometry); validation set: `val_n` frames from `val_seed` (other
phantoms: the report counts phantom seeds the two share). Both streams are disjoint from the
benchmarks' (robdvt.sim.randomize.BENCH_STREAM). All are generated into `cache` at first use.
Every vessel must lie in the ROI (`roi_rows`): training stops with an error naming the set
otherwise.

Loss (loss_function), on the ROI's logits at the frame's own pixels, per class of
SEGMENT_CLASSES: binary cross-entropy, plus for the vessel classes (vein, coapted walls, artery)
a per-frame soft Dice over the frames that show that class: a 1-row sliver weighs as much as a
round lumen (the cross-entropy alone would let it vanish). AdamW, linear warm-up then
cosine decay of the learning rate, `epochs` passes over the training set in a seeded order with
seeded augmentation, starting from the weights of `init` (the v2 model: the same body; its vein
head becomes the vein class's) or, without one, from a seeded random initialisation. After each
epoch the model is scored on the validation set
(evaluate.summarise); the checkpoint keeps the epoch with the best validation score (vein dice +
detection rate − false positive rate − artery/vein confusion). Then the detection settings
(minimum component area and confidence) that maximise the same score on the validation set are
chosen. Data, initialisation, batch order and augmentation are all seeded. The defaults are the
settings of the shipped models/segmentation/unet.pt.

Writes OUT (checkpoint) and OUT with suffix .json (metadata: exact command, seeds, data sizes,
per-epoch history, validation metrics, wall time).
"""

from __future__ import annotations

import copy
import json
import math
import platform
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
from tqdm import tqdm

from robdvt.runtime.controller_process import REPO_ROOT
from robdvt.segmentation.data import Augmenter, FrameSet, as_tensors, generated_frame_set
from robdvt.segmentation.evaluate import score_frame, summarise, truth_of_record
from robdvt.segmentation.model import (
    SEGMENT_CLASSES,
    Checkpoint,
    Detection,
    UNet,
    load_checkpoint,
    parameter_count,
    save_checkpoint,
)
from robdvt.segmentation.segmenter import segmentation_of
from robdvt.segmentation.settings import DEFAULT_CACHE, TrainSettings
from robdvt.sim.dataset import MODEL_GEOMETRY

WARMUP_STEPS = 100  # at most; a tenth of all steps on short runs
DICE_CLASSES = ("vein", "collapsed", "artery")
MIN_AREA_CHOICES = (6, 10, 16, 24, 36)                  # pixels
MIN_CONFIDENCE_CHOICES = (0.4, 0.5, 0.6, 0.7, 0.8)


def loss_function(logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """Mean BCE over classes + for each vessel class the mean over the frames that show it of
    (1 − soft Dice, smoothed by 1 pixel) (module docstring)."""
    loss = F.binary_cross_entropy_with_logits(logits, target[:, :logits.shape[1]])
    probability = torch.sigmoid(logits)
    dims = (1, 2)  # rows, columns of one class's N×rows×W map
    for name in DICE_CLASSES:
        k = SEGMENT_CLASSES.index(name)
        if k >= logits.shape[1]:
            continue
        t = target[:, k]
        shown = t.sum(dims) > 0
        if not bool(shown.any()):
            continue
        p, t = probability[shown, k], t[shown]
        dice = (2.0 * (p * t).sum(dims) + 1.0) / (p.sum(dims) + t.sum(dims) + 1.0)
        loss = loss + (1.0 - dice).mean() / len(DICE_CLASSES)
    return loss


def validation_probabilities(model: UNet, frames: FrameSet, batch: int = 32) -> np.ndarray:
    """N×len(SEGMENT_CLASSES)×roi×W probabilities of every validation frame."""
    model.eval()
    out = []
    with torch.inference_mode():
        for start in range(0, len(frames), batch):
            x, _ = as_tensors(frames.images[start:start + batch])
            logits, _ = model.roi_outputs(model.roi_of(x))
            probability = torch.sigmoid(logits).numpy()
            full = np.zeros((len(probability), len(SEGMENT_CLASSES), *probability.shape[2:]),
                            dtype=np.float32)
            full[:, :probability.shape[1]] = probability
            out.append(full)
    return np.concatenate(out)


def score_probabilities(detection: Detection, probabilities: np.ndarray, frames: FrameSet) -> dict:
    frame_shape = (MODEL_GEOMETRY.height, MODEL_GEOMETRY.width)
    scores = []
    for i, record in enumerate(frames.records):
        result = segmentation_of(probabilities[i], detection, frame_shape)
        result.choose_target((frame_shape[1] - 1) / 2.0)
        scores.append(score_frame(result, truth_of_record(frames, i), MODEL_GEOMETRY))
    return summarise(scores)


def validation_score(summary: dict) -> float:
    veins = summary["veins"]
    return ((veins["dice"] or 0.0) + (veins["detection_rate"] or 0.0)
            - (summary["false_veins_per_frame"] or 0.0) - summary["confusion"]["confusion_rate"])


def tune_detection(probabilities: np.ndarray, frames: FrameSet) -> tuple[Detection, dict]:
    """The detection settings with the best validation_score, and their validation summary."""
    best: tuple[float, Detection, dict] | None = None
    for min_area in MIN_AREA_CHOICES:
        for min_confidence in MIN_CONFIDENCE_CHOICES:
            detection = Detection(min_area_px=min_area, min_confidence=min_confidence)
            summary = score_probabilities(detection, probabilities, frames)
            value = validation_score(summary)
            if best is None or value > best[0] + 1e-9:
                best = (value, detection, summary)
    assert best is not None
    return best[1], best[2]


def initialise_from(model: UNet, path: Path) -> list[str]:
    """Copies into `model` every weight of the checkpoint at `path` with the same name and shape
    (a model of the same body: its encoders and decoders do not depend on the ROI's size), and
    its one-class head into the vein class's sub-pixels of a multi-class head (depth_to_space
    puts class k's sub-pixels at channels k·folding … (k + 1)·folding − 1). Returns the names
    copied; ValueError if none match."""
    source = load_checkpoint(path).model.state_dict()
    target = model.state_dict()
    copied = []
    for name, tensor in source.items():
        if name in target and target[name].shape == tensor.shape:
            target[name] = tensor.clone()
            copied.append(name)
        elif (name.startswith("head.") and name in target and tensor.shape[0] < target[name].shape[0]
              and tensor.shape[1:] == target[name].shape[1:]):
            target[name][:tensor.shape[0]] = tensor  # the vein class: SEGMENT_CLASSES[0]
            copied.append(name)
    if not copied:
        raise ValueError(f"--init {path}: no weight matches this architecture")
    model.load_state_dict(target)
    return copied


def check_roi(frames: FrameSet, roi_rows: int, name: str) -> None:
    """ValueError if a vessel of `frames` reaches below the ROI's `roi_rows` rows."""
    if not roi_rows:
        return
    beyond = np.flatnonzero(frames.labels[:, roi_rows:].any(axis=(1, 2)))
    if beyond.size:
        raise ValueError(f"{name}: {beyond.size} frames (first: index {int(beyond[0])}) have "
                         f"vessel pixels below row {roi_rows}; raise --roi-rows")


def train(settings: TrainSettings, out: Path, cache: Path = DEFAULT_CACHE,
          progress: bool = True) -> dict:
    """Trains, writes the checkpoint and its metadata JSON; returns the metadata."""
    settings.check()
    started = time.monotonic()
    torch.set_num_threads(settings.threads)
    torch.manual_seed(settings.seed)
    phantom = REPO_ROOT / settings.phantom
    train_set = generated_frame_set(phantom, settings.train_n, settings.data_seed,
                                    cache / f"train-v3-seed{settings.data_seed}-n{settings.train_n}",
                                    progress)
    val_set = generated_frame_set(phantom, settings.val_n, settings.val_seed,
                                  cache / f"val-v3-seed{settings.val_seed}-n{settings.val_n}", progress)
    data_seconds = time.monotonic() - started
    config = settings.unet_config()
    check_roi(train_set, config.roi_rows, "training set")
    check_roi(val_set, config.roi_rows, "validation set")
    geometry_dict = MODEL_GEOMETRY.to_dict()

    model = UNet(config)
    initialised = initialise_from(model, REPO_ROOT / settings.init) if settings.init else []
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
            x, y = augment(train_set.images[index], train_set.targets(index))
            logits, _ = model.roi_outputs(model.roi_of(x))
            loss = loss_function(logits, model.roi_of(y))
            optimiser.zero_grad(set_to_none=True)
            loss.backward()
            optimiser.step()
            schedule.step()
            losses.append(float(loss.detach()))
            bar.update()
            bar.set_postfix(epoch=epoch + 1, loss=f"{np.mean(losses[-50:]):.4f}")
        summary = score_probabilities(Detection(), validation_probabilities(model, val_set), val_set)
        value = validation_score(summary)
        veins = summary["veins"]
        history.append({"epoch": epoch + 1, "train_loss": float(np.mean(losses)),
                        "val_vein_dice": veins["dice"], "val_detection_rate": veins["detection_rate"],
                        "val_false_veins_per_frame": summary["false_veins_per_frame"],
                        "val_confusion_rate": summary["confusion"]["confusion_rate"],
                        "val_coupling_error": summary["coupling"]["mean_abs_error"],
                        "val_score": value})
        bar.write(f"epoch {epoch + 1}: train loss {np.mean(losses):.4f}, val vein dice "
                  f"{veins['dice']:.4f}, detection {veins['detection_rate']:.3f}, false veins "
                  f"{summary['false_veins_per_frame']:.3f}/frame, artery/vein confusion "
                  f"{summary['confusion']['confusion_rate']:.3f}")
        if best is None or value > best[0]:
            best = (value, copy.deepcopy(model.state_dict()), epoch + 1)
    bar.close()
    train_seconds = time.monotonic() - train_started
    assert best is not None
    model.load_state_dict(best[1])
    detection, val_summary = tune_detection(validation_probabilities(model, val_set), val_set)
    checkpoint = Checkpoint(model, geometry_dict, detection)
    shared = train_set.phantom_seeds & val_set.phantom_seeds
    metadata = {
        "command": settings.command(out),
        "settings": asdict(settings),
        "model": {**asdict(model.config), "parameters": parameter_count(model)},
        "geometry": geometry_dict,
        "detection": asdict(detection),
        "initialised_from": settings.init or None,
        "initialised_weights": len(initialised),
        "best_epoch": best[2],
        "history": history,
        "validation": val_summary,
        "training_frames": len(train_set),
        "training_phantoms": len(train_set.phantom_seeds),
        "training_variants": train_set.summary.get("variants"),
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
