"""`robdvt seg eval`: segmentation accuracy on frames whose ground truth is known, per vein, the
artery and the shadow.

Frames (evaluation_frames): scan placements of one phantom, or the scan, compression-ramp and
out-of-view placements (robdvt.sim.dataset) of the segmentation benchmark's phantoms with their
variants (phantom_sources).

score_frame compares one Segmentation with its frame's truth (FrameTruth: the label map, the
coapted walls, per vessel its state and open fraction, the coupled columns), summarise pools
frames. A truth vein is *present* when it has lumen pixels in the image, *closed* when it is in
view with none (its walls coapted); a reported vein matches the truth vein its lumen overlaps
most (a closed report: the truth vein nearest its centre within CLOSED_MATCH_PX), each once.

    veins.dice               mean over present truth veins of 2|P∩T|/(|P|+|T|) (a missed vein: 0)
    veins.detection_rate     present truth veins matched by a reported vein
    veins.centroid_err_mm    mean in-plane distance of matched centroids (also p95, max)
    veins.by_open_fraction   dice and detection rate per bin of the vein's open fraction (its
                             section's area over its area at rest)
    closed.detection_rate    closed truth veins reported closed at their place
    false_veins_per_frame    reported veins matching no truth vein (nor the artery)
    confusion                artery reported as a vein / a vein reported as the artery / the
                             artery found, over frames with the artery in view; confusion_rate:
                             both confusions over the vessels that could be confused
    coupling.mean_abs_error  |reported coupling quality − the true coupled share of columns|;
                             poorly_coupled: frames under POOR_COUPLING, as detected
    infer_ms_p50/p99         wall time of Segmenter.segment (net + post-processing)
    by_variant               the same figures over the frames of each phantom variant
"""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from robdvt import _core
from robdvt.segmentation.segmenter import Segmentation, Segmenter
from robdvt.sim import dataset, randomize

OPEN_FRACTION_BINS = (0.0, 0.1, 0.25, 0.5, 1.01)
CLOSED_MATCH_PX = 14.0
ARTERY_LABEL = 255
POOR_COUPLING = 0.75   # coupled share of columns below which a frame is poorly coupled


@dataclass
class VeinTruth:
    label: int
    pixels: int
    open_fraction: float
    center_px: np.ndarray
    closed: bool               # in view, no lumen left
    thrombosed: bool


@dataclass
class FrameTruth:
    labels: np.ndarray         # H×W uint8 (0, vein k → k + 1, 255 artery)
    veins: list[VeinTruth]
    artery_pixels: int
    coupled_fraction: float
    variants: tuple[str, ...] = ()
    force: float = 0.0


@dataclass
class FrameScore:
    vein_dice: list[float] = field(default_factory=list)
    vein_detected: list[bool] = field(default_factory=list)
    vein_open_fraction: list[float] = field(default_factory=list)
    centroid_err_mm: list[float] = field(default_factory=list)
    closed_detected: list[bool] = field(default_factory=list)
    false_veins: int = 0
    artery_present: bool = False
    artery_found: bool = False
    artery_as_vein: bool = False
    vein_as_artery: int = 0
    coupling_error: float = 0.0
    poorly_coupled: bool = False
    reported_poorly_coupled: bool = False
    infer_ms: float = 0.0
    variants: tuple[str, ...] = ()


def truth_of_record(frames, index: int) -> FrameTruth:
    """The FrameTruth of sample `index` of a segmentation.data.FrameSet."""
    record = frames.records[index]
    veins = []
    for k, vein in enumerate(record["veins"]):
        if not vein["visible"] and vein["pixels"] == 0:
            continue
        veins.append(VeinTruth(k + 1, vein["pixels"], vein["open_fraction"],
                               np.asarray(vein["center_px"], dtype=float),
                               vein["pixels"] == 0 and vein["visible"], vein["thrombosed"]))
    return FrameTruth(frames.labels[index], veins, record["artery"]["pixels"],
                      record["coupled_fraction"], tuple(record.get("variants", ())),
                      record["force"])


def score_frame(result: Segmentation, truth: FrameTruth,
                geometry: _core.UltrasoundGeometry) -> FrameScore:
    """One frame's score (module docstring)."""
    score = FrameScore(infer_ms=result.infer_ms, variants=truth.variants)
    labels = truth.labels
    used: set[int] = set()
    matched_reports: set[int] = set()
    for vein in truth.veins:
        if vein.closed:
            continue
        target = labels == vein.label
        best, best_overlap = None, 0
        for i, reported in enumerate(result.veins):
            if i in used or reported.state == "closed":
                continue
            overlap = int(np.count_nonzero(reported.mask & target))
            if overlap > best_overlap:
                best, best_overlap = i, overlap
        score.vein_open_fraction.append(vein.open_fraction)
        if best is None:
            score.vein_dice.append(0.0)
            score.vein_detected.append(False)
            continue
        used.add(best)
        matched_reports.add(best)
        reported = result.veins[best]
        score.vein_dice.append(2.0 * best_overlap / (int(reported.mask.sum()) + vein.pixels))
        score.vein_detected.append(True)
        true_centroid = np.argwhere(target).mean(axis=0)
        delta = reported.centroid_px - true_centroid
        score.centroid_err_mm.append(float(np.hypot(delta[0] * geometry.row_spacing,
                                                    delta[1] * geometry.col_spacing)) * 1e3)
    for vein in truth.veins:
        if not vein.closed:
            continue
        near = [i for i, reported in enumerate(result.veins)
                if i not in used and reported.state == "closed"
                and np.linalg.norm(reported.centroid_px - vein.center_px) <= CLOSED_MATCH_PX]
        score.closed_detected.append(bool(near))
        if near:
            used.add(near[0])
            matched_reports.add(near[0])
    artery = labels == ARTERY_LABEL
    score.artery_present = truth.artery_pixels > 0
    for i, reported in enumerate(result.veins):
        if i in matched_reports:
            continue
        if score.artery_present and np.count_nonzero(reported.mask & artery) > 0:
            score.artery_as_vein = True
        else:
            score.false_veins += 1
    if result.artery is not None:
        if score.artery_present and np.count_nonzero(result.artery.mask & artery) > 0:
            score.artery_found = True
        else:
            vein_pixels = (labels > 0) & (labels < ARTERY_LABEL)
            score.vein_as_artery += int(np.count_nonzero(result.artery.mask & vein_pixels) > 0)
    score.coupling_error = abs(result.coupling_quality - truth.coupled_fraction)
    score.poorly_coupled = truth.coupled_fraction < POOR_COUPLING
    score.reported_poorly_coupled = result.coupling_quality < POOR_COUPLING
    return score


def _mean(values) -> float | None:
    values = list(values)
    return float(np.mean(values)) if values else None


def summarise(scores: list[FrameScore]) -> dict:
    """Pooled figures over frames (module docstring), and the same per variant."""
    summary = _summarise(scores)
    variants = sorted({name for score in scores for name in score.variants})
    summary["by_variant"] = {name: _summarise([s for s in scores if name in s.variants])
                             for name in variants}
    summary["by_variant"]["none"] = _summarise([s for s in scores if not s.variants])
    return summary


def _summarise(scores: list[FrameScore]) -> dict:
    dice = [d for s in scores for d in s.vein_dice]
    detected = [d for s in scores for d in s.vein_detected]
    fractions = [f for s in scores for f in s.vein_open_fraction]
    errors = [e for s in scores for e in s.centroid_err_mm]
    closed = [d for s in scores for d in s.closed_detected]
    by_fraction = []
    for lo, hi in itertools.pairwise(OPEN_FRACTION_BINS):
        inside = [i for i, f in enumerate(fractions) if lo <= f < hi]
        by_fraction.append({"open_fraction": [lo, hi], "veins": len(inside),
                            "dice": _mean(dice[i] for i in inside),
                            "detection_rate": _mean(detected[i] for i in inside)})
    with_artery = [s for s in scores if s.artery_present]
    artery_as_vein = sum(s.artery_as_vein for s in with_artery)
    vein_as_artery = sum(s.vein_as_artery for s in scores)
    confusable = len(with_artery) + len(detected)
    poor = [s for s in scores if s.poorly_coupled]
    infer = [s.infer_ms for s in scores if s.infer_ms > 0]
    return {
        "frames": len(scores),
        "veins": {"present": len(dice), "dice": _mean(dice), "detection_rate": _mean(detected),
                  "centroid_err_mm": _mean(errors),
                  "centroid_err_mm_p95": float(np.percentile(errors, 95)) if errors else None,
                  "centroid_err_mm_max": float(np.max(errors)) if errors else None,
                  "by_open_fraction": by_fraction},
        "closed": {"veins": len(closed), "detection_rate": _mean(closed)},
        "false_veins_per_frame": _mean(s.false_veins for s in scores),
        "confusion": {"frames_with_artery": len(with_artery), "artery_found": sum(
            s.artery_found for s in with_artery), "artery_as_vein": artery_as_vein,
            "vein_as_artery": vein_as_artery,
            "confusion_rate": (artery_as_vein + vein_as_artery) / confusable if confusable else 0.0},
        "coupling": {"mean_abs_error": _mean(s.coupling_error for s in scores),
                     "poorly_coupled_frames": len(poor),
                     "poorly_coupled_detected": _mean(s.reported_poorly_coupled for s in poor),
                     "false_poor_coupling": _mean(s.reported_poorly_coupled for s in scores
                                                  if not s.poorly_coupled)},
        "infer_ms_p50": float(np.percentile(infer, 50)) if infer else None,
        "infer_ms_p99": float(np.percentile(infer, 99)) if infer else None,
    }


# ------------------------------------------------------------------------------ frames and runs
@dataclass
class EvaluationFrames:
    images: np.ndarray             # N×H×W uint8, MODEL_GEOMETRY
    truths: list[FrameTruth]
    records: list[dict]
    phantoms: list[str]


Source = tuple[_core.Phantom, dict, "_core.UltrasoundParams | None", bool]  # (…, randomized)


def phantom_sources(phantom_path: Path, seed: int, random_phantoms: int = 0) -> list[Source]:
    """The phantom at phantom_path (scan placements only), or `random_phantoms` phantoms of the
    segmentation benchmark's stream (robdvt.sim.randomize.bench_phantom, numbers seed …
    seed + random_phantoms − 1, variants drawn as the benchmarks draw them; their scan,
    compression-ramp and out-of-view placements)."""
    if random_phantoms < 0:
        raise ValueError(f"--random-phantoms: must be ≥ 0, got {random_phantoms}")
    if random_phantoms:
        return [(*randomize.bench_phantom(seed + k, stream=randomize.SEGMENTATION_STREAM), True)
                for k in range(random_phantoms)]
    phantom = _core.Phantom.from_file(str(phantom_path))
    return [(phantom, phantom.spec, None, False)]


def evaluation_frames(sources: list[Source], n: int, seed: int,
                      progress: bool = True) -> EvaluationFrames:
    """n frames of each source phantom (robdvt.sim.dataset placements), from seed."""
    if n < 1:
        raise ValueError(f"--n: need at least one frame per phantom, got {n}")
    images, labels, records, names = [], [], [], []
    rng = np.random.default_rng([seed, 1])
    bar = tqdm(total=n * len(sources), desc="frames", unit="frame", disable=not progress)
    for phantom, spec, params, randomized in sources:
        simulator = (_core.UltrasoundSimulator(phantom) if params is None
                     else _core.UltrasoundSimulator(phantom, params=params))
        names.append(spec["name"])
        made = 0
        while made < n:
            for converted, record in dataset.phantom_samples(simulator, spec, rng, randomized):
                if made >= n:
                    break
                images.append(converted["image"])
                labels.append(converted["labels"])
                records.append(record)
                made += 1
                bar.update()
    bar.close()
    frames = _LabelledFrames(np.stack(labels), records)
    return EvaluationFrames(np.stack(images), [truth_of_record(frames, i) for i in range(len(records))],
                            records, names)


@dataclass
class _LabelledFrames:
    labels: np.ndarray
    records: list[dict]


def evaluate_segmenter(segmenter: Segmenter, frames: EvaluationFrames,
                       progress: bool = True) -> list[FrameScore]:
    """Scores of every frame through `segmenter` (its geometry: MODEL_GEOMETRY)."""
    scores = []
    for image, truth in tqdm(list(zip(frames.images, frames.truths)), desc="segment", unit="frame",
                             disable=not progress):
        scores.append(score_frame(segmenter.segment(image), truth, dataset.MODEL_GEOMETRY))
    return scores


def run_eval(model: Path, phantom: Path, n: int, seed: int, random_phantoms: int = 0,
             threads: int = 1, picture: Path | None = None, backend: str = "onnxruntime",
             progress: bool = True) -> dict:
    """`robdvt seg eval`: the summary over the frames (and the picture if asked)."""
    segmenter = Segmenter(model, threads, backend)
    frames = evaluation_frames(phantom_sources(phantom, seed, random_phantoms), n, seed, progress)
    summary = summarise(evaluate_segmenter(segmenter, frames, progress))
    summary.update({"model": str(model), "phantom": str(phantom), "n": n, "seed": seed,
                    "random_phantoms": random_phantoms, "phantoms": frames.phantoms,
                    "backend": segmenter.backend, "threads": threads})
    if picture is not None:
        write_picture(segmenter, frames, picture)
    return summary


def write_report(report: dict, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(report, indent=2) + "\n")


def overlay(image: np.ndarray, result: Segmentation) -> np.ndarray:
    """RGB of a frame with the veins in yellow (closed: orange), the artery in red, shadowed
    columns tinted blue."""
    rgb = np.repeat(image[:, :, None], 3, axis=2).astype(np.float32)
    rgb[:, result.shadow_columns] *= np.array([0.6, 0.6, 1.0])
    for vein in result.veins:
        colour = np.array([255, 140, 0] if vein.state == "closed" else [255, 230, 0], np.float32)
        rgb[vein.mask] = 0.5 * rgb[vein.mask] + 0.5 * colour
    if result.artery is not None:
        rgb[result.artery.mask] = 0.5 * rgb[result.artery.mask] + 0.5 * np.array([230, 40, 40])
    return rgb.clip(0, 255).astype(np.uint8)


def truth_overlay(image: np.ndarray, truth: FrameTruth) -> np.ndarray:
    rgb = np.repeat(image[:, :, None], 3, axis=2).astype(np.float32)
    veins = (truth.labels > 0) & (truth.labels < ARTERY_LABEL)
    rgb[veins] = 0.5 * rgb[veins] + 0.5 * np.array([255, 230, 0])
    artery = truth.labels == ARTERY_LABEL
    rgb[artery] = 0.5 * rgb[artery] + 0.5 * np.array([230, 40, 40])
    return rgb.clip(0, 255).astype(np.uint8)


def write_picture(segmenter: Segmenter, frames: EvaluationFrames, path: Path, count: int = 4) -> None:
    """A PNG of `count` frames spread over the set: image | truth | segmentation."""
    from PIL import Image

    rows = []
    for i in np.linspace(0, len(frames.images) - 1, count).astype(int):
        image = frames.images[i]
        result = segmenter.segment(image)
        gap = np.full((image.shape[0], 4, 3), 128, np.uint8)
        rows.append(np.hstack([np.repeat(image[:, :, None], 3, 2), gap,
                               truth_overlay(image, frames.truths[i]), gap, overlay(image, result)]))
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(np.vstack(rows)).save(path)
