"""`robdvt seg eval`: segmentation accuracy and speed on frames along a phantom's oracle path.

Frames: n probe placements along the oracle path (s evenly spaced over [0, 1], on the path,
lateral offset 0), contact force log-uniform in EVAL_FORCE_RANGE from `seed`. With
random_phantoms = K, the phantom is replaced by K phantoms (and ultrasound appearances) drawn
by robdvt.sim.randomize around it from `seed`, n frames each; the report says how many of their
phantom seeds the checkpoint's training set contained.

Ground truth per frame: the vein is *present* when its mask is non-empty (it is visible, in a
coupled column), *absent* when the mask is empty (out of view, or fully collapsed under the
probe). Metrics:
    dice, iou            mean over present frames (a missed vein scores 0)
    centroid_err_mm      mean in-plane distance of the reported centroid to the mask's, present
                         frames where the vein was found (also p95 and max)
    detection_rate       found / present
    false_positive_rate  found / absent
    artery_as_vein       frames whose reported centroid lies inside the artery's section
    infer_ms_p50/p99     wall time of Segmenter.segment on one frame (net + post-processing)
    by_force             dice, detection and false positive rates per contact-force bin
    by_open_fraction     dice and detection rate per bin of the lumen's open fraction (its
                         section's area over its area at rest): where the misses are
"""

from __future__ import annotations

import itertools
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from robdvt import _core
from robdvt.segmentation.segmenter import Segmentation, Segmenter, check_geometry
from robdvt.sim import randomize

EVAL_FORCE_RANGE = (0.3, 12.0)  # N, log-uniform
FORCE_BINS = (0.0, 1.0, 2.0, 4.0, 8.0, 15.0)  # N, for the per-force breakdown
OPEN_FRACTION_BINS = (0.0, 0.1, 0.25, 0.5, 1.01)  # lumen area / rest area, present frames


@dataclass
class Truth:
    mask: np.ndarray           # H×W bool
    force: float               # N
    thrombosed: bool
    artery_px: np.ndarray | None  # (row, col) of the artery's centre when visible
    artery_radius: float       # m
    open_fraction: float       # vein section area / its area at rest (0 when not in view)


@dataclass
class FrameScore:
    present: bool
    found: bool
    dice: float
    iou: float
    centroid_err_mm: float | None
    artery_as_vein: bool
    force: float
    thrombosed: bool
    infer_ms: float
    open_fraction: float


def simulate_truth(frame: dict, force: float) -> Truth:
    artery, vein = frame["artery"], frame["vein"]
    return Truth(frame["mask"] > 0, force, bool(vein["thrombosed"]),
                 np.asarray(artery["center_px"]) if artery["visible"] else None,
                 float(artery["rest_radius"]), open_fraction(frame["mask_area"], vein["rest_area"]))


def open_fraction(area: float, rest_area: float) -> float:
    """Section area in the image over the vein's area at rest (any one unit)."""
    return area / rest_area if rest_area > 0 else 0.0


def oracle_frames(simulator: _core.UltrasoundSimulator, n: int,
                  rng: np.random.Generator) -> tuple[np.ndarray, list[Truth]]:
    """n frames along the oracle path at log-uniform forces (module docstring)."""
    geometry = simulator.geometry
    images = np.empty((n, geometry["height"], geometry["width"]), dtype=np.uint8)
    truths = []
    for i, s in enumerate(np.linspace(0.0, 1.0, n)):
        force = float(np.exp(rng.uniform(*np.log(EVAL_FORCE_RANGE))))
        position, quaternion = simulator.place_on_oracle_path(float(s), force)
        frame = simulator.simulate(position, quaternion)
        images[i] = frame["image"]
        truths.append(simulate_truth(frame, force))
    return images, truths


def score_frame(result: Segmentation, truth: Truth, geometry: dict) -> FrameScore:
    spacing = np.array([geometry["depth"] / geometry["height"],
                        geometry["footprint"] / geometry["width"]]) * 1e3  # mm per row, col
    truth_pixels = int(truth.mask.sum())
    present = truth_pixels > 0
    overlap = int(np.logical_and(result.mask, truth.mask).sum())
    union = truth_pixels + result.area_px - overlap
    dice = 2.0 * overlap / (truth_pixels + result.area_px) if present else 0.0
    iou = overlap / union if present else 0.0
    error = None
    if present and result.found:
        truth_centroid = np.argwhere(truth.mask).mean(axis=0)
        error = float(np.linalg.norm((result.centroid_px - truth_centroid) * spacing))
    artery = False
    if result.found and truth.artery_px is not None:
        artery = bool(np.linalg.norm((result.centroid_px - truth.artery_px) * spacing)
                      < truth.artery_radius * 1e3)
    return FrameScore(present, result.found, dice, iou, error, artery, truth.force,
                      truth.thrombosed, result.infer_ms, truth.open_fraction)


def summarise(scores: list[FrameScore]) -> dict:
    """The metrics of the module docstring over `scores`."""
    present = [s for s in scores if s.present]
    absent = [s for s in scores if not s.present]
    errors = np.array([s.centroid_err_mm for s in present if s.centroid_err_mm is not None])
    times = np.array([s.infer_ms for s in scores])
    out = {
        "frames": len(scores),
        "present": len(present),
        "absent": len(absent),
        "dice": float(np.mean([s.dice for s in present])) if present else None,
        "iou": float(np.mean([s.iou for s in present])) if present else None,
        "centroid_err_mm": float(errors.mean()) if errors.size else None,
        "centroid_err_mm_p95": float(np.percentile(errors, 95)) if errors.size else None,
        "centroid_err_mm_max": float(errors.max()) if errors.size else None,
        "detection_rate": sum(s.found for s in present) / len(present) if present else None,
        "false_positive_rate": sum(s.found for s in absent) / len(absent) if absent else None,
        "artery_as_vein": sum(s.artery_as_vein for s in scores),
        "infer_ms_p50": float(np.percentile(times, 50)) if times.size else None,
        "infer_ms_p99": float(np.percentile(times, 99)) if times.size else None,
    }
    thrombosed = [s for s in present if s.thrombosed]
    out["dice_thrombosed"] = float(np.mean([s.dice for s in thrombosed])) if thrombosed else None
    by_force = []
    for lo, hi in itertools.pairwise(FORCE_BINS):
        chunk = [s for s in scores if lo <= s.force < hi]
        chunk_present = [s for s in chunk if s.present]
        chunk_absent = [s for s in chunk if not s.present]
        by_force.append({
            "force_n": [lo, hi], "frames": len(chunk), "present": len(chunk_present),
            "dice": float(np.mean([s.dice for s in chunk_present])) if chunk_present else None,
            "detection_rate": (sum(s.found for s in chunk_present) / len(chunk_present)
                               if chunk_present else None),
            "false_positive_rate": (sum(s.found for s in chunk_absent) / len(chunk_absent)
                                    if chunk_absent else None),
        })
    out["by_force"] = by_force
    by_open = []
    for lo, hi in itertools.pairwise(OPEN_FRACTION_BINS):
        chunk = [s for s in present if lo <= s.open_fraction < hi]
        by_open.append({
            "open_fraction": [lo, hi], "present": len(chunk),
            "dice": float(np.mean([s.dice for s in chunk])) if chunk else None,
            "detection_rate": sum(s.found for s in chunk) / len(chunk) if chunk else None,
        })
    out["by_open_fraction"] = by_open
    return out


def write_picture(path: Path, frames: list[tuple[np.ndarray, np.ndarray, np.ndarray, str]]) -> None:
    """Rows of image | ground truth | prediction (masks drawn in colour over the image)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(len(frames), 3, figsize=(7.5, 2.6 * len(frames)), squeeze=False)
    for row, (image, truth, prediction, title) in enumerate(frames):
        for col, (overlay, label) in enumerate(((None, "B-mode"), (truth, "ground truth"),
                                                (prediction, "UNet"))):
            ax = axes[row, col]
            ax.imshow(image, cmap="gray", vmin=0, vmax=255)
            if overlay is not None:
                ax.imshow(np.ma.masked_where(~overlay, overlay), cmap="autumn", alpha=0.55,
                          vmin=0, vmax=1)
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"{label}: {title}" if col == 0 else label, fontsize=8)
    figure.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=110)
    plt.close(figure)


def _picture_rows(images: np.ndarray, truths: list[Truth], results: list[Segmentation]
                  ) -> list[tuple[np.ndarray, np.ndarray, np.ndarray, str]]:
    """Up to four telling frames: lowest and highest force with the vein present, a thrombosed
    one, and one with the vein absent."""
    present = [i for i, t in enumerate(truths) if t.mask.any()]
    picks = []
    if present:
        picks += [min(present, key=lambda i: truths[i].force),
                  max(present, key=lambda i: truths[i].force)]
    picks += [i for i in present if truths[i].thrombosed][:1]
    picks += [i for i, t in enumerate(truths) if not t.mask.any()][:1]
    rows = []
    for i in dict.fromkeys(picks):
        state = ("absent" if not truths[i].mask.any() else
                 "thrombosed" if truths[i].thrombosed else "healthy")
        rows.append((images[i], truths[i].mask, results[i].mask,
                     f"{truths[i].force:.1f} N, {state}"))
    return rows


def run_eval(checkpoint: Path, phantom_path: Path, n: int, seed: int = 0,
             random_phantoms: int = 0, threads: int = 1, progress: bool = True,
             picture: Path | None = None) -> dict:
    """Generates the frames, segments them one at a time and returns the report (and writes
    `picture` from the first phantom's frames)."""
    if n < 1:
        raise ValueError(f"--n: need at least one frame, got {n}")
    if random_phantoms < 0:
        raise ValueError(f"--random-phantoms: must be ≥ 0, got {random_phantoms}")
    if not Path(phantom_path).is_file():
        raise FileNotFoundError(f"{phantom_path}: phantom spec not found")
    segmenter = Segmenter(checkpoint, threads)
    rng = np.random.default_rng(seed)
    sources = []
    if random_phantoms:
        base = _core.load_phantom_spec(str(phantom_path))
        for _ in range(random_phantoms):
            phantom, spec, params = randomize.random_phantom(base, rng)
            sources.append((spec["name"], int(spec["seed"]),
                            _core.UltrasoundSimulator(phantom, params=params)))
    else:
        spec = _core.load_phantom_spec(str(phantom_path))
        sources.append((spec["name"], int(spec["seed"]),
                        _core.UltrasoundSimulator(_core.Phantom.from_file(str(phantom_path)))))
    check_geometry(sources[0][2].geometry, segmenter.geometry, f"{phantom_path} frames")
    scores: list[FrameScore] = []
    per_phantom = []
    bar = tqdm(total=n * len(sources), desc="seg eval", unit="frame", disable=not progress)
    for name, phantom_seed, simulator in sources:
        images, truths = oracle_frames(simulator, n, rng)
        results = []
        for image in images:
            results.append(segmenter.segment(image))
            bar.update()
        phantom_scores = [score_frame(result, truth, simulator.geometry)
                          for result, truth in zip(results, truths)]
        if picture is not None and not per_phantom:
            write_picture(picture, _picture_rows(images, truths, results))
        scores += phantom_scores
        summary = summarise(phantom_scores)
        per_phantom.append({"phantom": name, "phantom_seed": phantom_seed,
                            **{key: summary[key] for key in (
                                "frames", "present", "dice", "centroid_err_mm", "detection_rate",
                                "false_positive_rate", "artery_as_vein")}})
    bar.close()
    training_seeds = set(segmenter.checkpoint.metadata.get("training_phantom_seeds", []))
    report = {
        "checkpoint": str(checkpoint),
        "phantom": str(phantom_path),
        "n_per_phantom": n,
        "seed": seed,
        "random_phantoms": random_phantoms,
        "force_range_n": EVAL_FORCE_RANGE,
        "threads": threads,
        "phantom_seeds_in_training": sum(seed in training_seeds for _, seed, _ in sources),
        **summarise(scores),
        "per_phantom": per_phantom,
    }
    return report


def write_report(report: dict, path: Path | None) -> None:
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(report, indent=2) + "\n")
