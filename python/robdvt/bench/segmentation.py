"""`robdvt bench segmentation`: the shipped UNet (v3: every vein, the artery, the shadow) against
its predecessor (v2: one vein class), in one run, broken down by phantom variant.

Frames (robdvt.segmentation.evaluate.evaluation_frames): the first `phantoms` phantoms of the
segmentation stream (robdvt.bench.phantoms: unseen by the UNet; every variant drawn with its
probability) × `n` frames each (scan, compression-ramp and out-of-view placements, the artery at
a random phase of its pulse), from `seed`.
Every frame goes through each segmenter in turn (so machine load affects both alike), one thread,
ONNX Runtime (as `seg serve` runs them). The JSON records the CPU model name (lscpu), the load
averages before and after, and the torch / ONNX Runtime versions.
"""

from __future__ import annotations

import os
from pathlib import Path

import torch

from robdvt.bench.phantoms import STREAMS, bench_phantoms
from robdvt.runtime.machine import cpu_model_name
from robdvt.segmentation.evaluate import evaluate_segmenter, evaluation_frames, summarise
from robdvt.segmentation.model import parameter_count
from robdvt.segmentation.segmenter import Segmenter
from robdvt.sim import randomize


def run_bench(model: Path, predecessor: Path | None, phantoms: int, n: int, seed: int,
              progress: bool = True) -> dict:
    """Both segmenters on the same frames (module docstring)."""
    if phantoms < 1:
        raise ValueError(f"--phantoms: need at least one phantom, got {phantoms}")
    load_before = os.getloadavg()
    kept, skipped = bench_phantoms(STREAMS["segmentation"], phantoms, reachable_only=False)
    sources = [(*randomize.bench_phantom(p.k, stream=STREAMS["segmentation"]), True) for p in kept]
    frames = evaluation_frames(sources, n, seed, progress)
    segmenters = {"v3 onnxruntime (shipped)": model}
    if predecessor is not None:
        segmenters["v2 onnxruntime (the model before)"] = predecessor
    results = {}
    for name, path in segmenters.items():
        segmenter = Segmenter(path, threads=1)
        summary = summarise(evaluate_segmenter(segmenter, frames, progress))
        summary["model"] = str(path)
        summary["parameters"] = parameter_count(segmenter.checkpoint.model)
        summary["checkpoint_bytes"] = Path(path).stat().st_size
        results[name] = summary
    import onnxruntime

    return {
        "segmenters": results,
        "frames": len(frames.images),
        "phantoms": frames.phantoms,
        "stream": STREAMS["segmentation"],
        "skipped_draws": {str(k): reason for k, reason in skipped.items()},
        "seed": seed,
        "frames_per_phantom": n,
        "variants": {name: sum(name in record["variants"] for record in frames.records)
                     for name in sorted({v for r in frames.records for v in r["variants"]})},
        "cpu": cpu_model_name(),
        "load_average": {"before": load_before, "after": os.getloadavg()},
        "torch": str(torch.__version__),
        "onnxruntime": onnxruntime.__version__,
    }


def _number(value, digits: int = 3) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def readme_tables(result: dict) -> str:
    """The results tables (markdown): per segmenter, per variant, by open fraction."""
    lines = [("| segmenter | vein Dice | detection | centroid mean / p95 (mm) | false veins / frame | "
              "artery as vein | vein as artery | closed veins found | coupling error | "
              "infer p50 / p99 (ms) |"), "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name, s in result["segmenters"].items():
        veins, confusion = s["veins"], s["confusion"]
        lines.append(
            f"| {name} | {_number(veins['dice'])} | {_number(veins['detection_rate'])} | "
            f"{_number(veins['centroid_err_mm'], 2)} / {_number(veins['centroid_err_mm_p95'], 2)} | "
            f"{_number(s['false_veins_per_frame'])} | {confusion['artery_as_vein']} of "
            f"{confusion['frames_with_artery']} | {confusion['vein_as_artery']} | "
            f"{_number(s['closed']['detection_rate'])} | {_number(s['coupling']['mean_abs_error'])} | "
            f"{_number(s['infer_ms_p50'], 2)} / {_number(s['infer_ms_p99'], 2)} |")
    shipped = next(iter(result["segmenters"].values()))
    lines += ["", ("| variant (shipped model) | frames | vein Dice | detection | artery as vein | "
                   "coupling error |"), "| --- | --- | --- | --- | --- | --- |"]
    for variant, s in shipped["by_variant"].items():
        lines.append(f"| {variant} | {s['frames']} | {_number(s['veins']['dice'])} | "
                     f"{_number(s['veins']['detection_rate'])} | {s['confusion']['artery_as_vein']} | "
                     f"{_number(s['coupling']['mean_abs_error'])} |")
    lines += ["", "| open fraction | veins | " + " | ".join(f"{name} detection"
                                                        for name in result["segmenters"]) + " |",
              "| --- | --- |" + " --- |" * len(result["segmenters"])]
    bins = shipped["veins"]["by_open_fraction"]
    for i, row in enumerate(bins):
        lo, hi = row["open_fraction"]
        cells = [_number(s["veins"]["by_open_fraction"][i]["detection_rate"])
                 for s in result["segmenters"].values()]
        lines.append(f"| {lo:g}–{min(hi, 1.0):g} | {row['veins']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
