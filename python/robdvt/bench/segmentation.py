"""`robdvt bench segmentation`: the shipped vein UNet against its predecessor, in one run.

Frames (robdvt.segmentation.evaluate): `phantoms` unseen random phantoms × `n` frames along
their oracle paths (the same frames as the predecessor's benchmark for the same seed), plus per
phantom `ramps` compression ramps and `out_of_view` frames with the vein out of the image, and
4·n frames along the default phantom's oracle path.

Segmenters, every frame through each in turn (so machine load affects all alike), one thread:
  v1 torch            models/segmentation/unet_v1.pt as it ran before (eager torch, channels-last)
  v1 onnxruntime      the same model through ONNX Runtime
  v2 torch            the shipped model, eager torch
  v2 torchscript      traced, frozen and optimised for inference
  v2 torch.ao int8    static int8 quantisation (FX, x86 backend; transposed convolutions stay
                      float), calibrated on CALIBRATION_FRAMES frames of the default phantom
                      (not benchmark frames)
  v2 onnxruntime      the shipped model as `seg serve` runs it
and architecture candidates, untrained (speed does not depend on the weights): the network
alone (incl. its resampling) on a real ROI, eager torch and ONNX Runtime, interleaved.

The JSON also records the CPU model name (lscpu), the load averages before and after, and the
torch / ONNX Runtime versions.
"""

from __future__ import annotations

import os
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import torch
from torch import nn

from robdvt.runtime.controller_process import DEFAULT_PHANTOM, REPO_ROOT
from robdvt.runtime.machine import cpu_model_name
from robdvt.segmentation.evaluate import evaluate_segmenters, evaluation_frames, oracle_frames
from robdvt.segmentation.model import (
    OnnxRuntimeModel,
    RoiGraph,
    UNet,
    UNetConfig,
    fold_batch_norm,
    load_checkpoint,
    parameter_count,
)
from robdvt.segmentation.segmenter import Segmenter, TorchModel

PREDECESSOR = REPO_ROOT / "models" / "segmentation" / "unet_v1.pt"
CALIBRATION_FRAMES = 32
CALIBRATION_SEED = 77
ARCHITECTURE_REPEATS = 200
SUMMARY_KEYS = ("dice", "centroid_err_mm", "centroid_err_mm_p95", "detection_rate",
                "false_positive_rate", "artery_as_vein", "infer_ms_p50", "infer_ms_p99")


class TorchScriptModel:
    """An Engine on the traced, frozen, inference-optimised BN-folded model."""

    def __init__(self, model: UNet, roi_shape: tuple[int, int]) -> None:
        graph = RoiGraph(fold_batch_norm(model)).eval()
        with torch.no_grad(), warnings.catch_warnings():
            warnings.simplefilter("ignore", torch.jit.TracerWarning)  # one fixed ROI shape
            traced = torch.jit.trace(graph, torch.zeros(1, 1, *roi_shape))
            self.module = torch.jit.optimize_for_inference(torch.jit.freeze(traced))

    def __call__(self, roi: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        with torch.inference_mode():
            outputs = self.module(torch.from_numpy(roi))
        return outputs[0].numpy(), (outputs[1].numpy() if len(outputs) > 1 else None)


class _Outputs(nn.Module):
    """UNet.outputs with tensor outputs only (FX-traceable: no resampling)."""

    def __init__(self, model: UNet) -> None:
        super().__init__()
        self.model = model

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, ...]:
        logits, state = self.model.outputs(x)
        return (logits,) if state is None else (logits, state)


class Int8Model:
    """An Engine on torch.ao static int8 quantisation (FX graph mode, x86 backend) of the
    BN-folded model, calibrated on `calibration` ROIs. The model's input must be its ROI at
    frame resolution (no resampling)."""

    def __init__(self, model: UNet, calibration: list[np.ndarray]) -> None:
        from torch.ao.quantization import get_default_qconfig_mapping
        from torch.ao.quantization.quantize_fx import convert_fx, prepare_fx

        if tuple(calibration[0].shape[-2:]) != model.config.input_shape:
            raise ValueError(f"Int8Model: the ROI {calibration[0].shape[-2:]} must be the model's "
                             f"input {model.config.input_shape}")
        torch.backends.quantized.engine = "x86"
        graph = _Outputs(fold_batch_norm(model)).eval()
        example = (torch.from_numpy(calibration[0]),)
        # Quantised transposed convolutions garble the output here (measured: logits correlating
        # 0.30 with float, 0.996 with them left in float, per-tensor weights no better): float.
        mapping = get_default_qconfig_mapping("x86").set_object_type(nn.ConvTranspose2d, None)
        prepared = prepare_fx(graph, mapping, example)
        with torch.no_grad():
            for roi in calibration:
                prepared(torch.from_numpy(roi))
        self.module = convert_fx(prepared)

    def __call__(self, roi: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        with torch.inference_mode():
            outputs = self.module(torch.from_numpy(roi))
        return outputs[0].numpy(), (outputs[1].numpy() if len(outputs) > 1 else None)


def _rois(segmenter: Segmenter, images: np.ndarray) -> list[np.ndarray]:
    return [np.multiply(image[:segmenter.roi_rows], np.float32(1.0 / 255.0),
                        dtype=np.float32)[None, None] for image in images]


def architectures(shipped: UNetConfig, predecessor: UNetConfig) -> dict[str, UNetConfig]:
    """The architecture candidates: both shipped models and variants of each."""
    return {
        "v1 (unet_v1.pt): 128×128 input (area ½), full-res stem 8, body 8→128, 4 levels":
            predecessor,
        "v1 cropped to a 160-row ROI (160×128 input: ½ columns)":
            replace(predecessor, roi_rows=160, input_rows=160),
        f"v2 (unet.pt): {shipped.roi_rows}-row ROI at full res, unshuffle "
        f"{shipped.unshuffle_rows}×{shipped.unshuffle_cols}, body {list(shipped.widths)}, "
        f"{shipped.levels} levels, state head": shipped,
        "v2 without the ROI crop (256 rows)": replace(shipped, roi_rows=0, input_rows=256),
        "v2 with a 128-row ROI (27.5 mm)": replace(shipped, roi_rows=128, input_rows=128),
        "v2 with a 160-row ROI, unshuffle 4×4, body 16,32,64,128":
            replace(shipped, roi_rows=160, input_rows=160, unshuffle_rows=4,
                    channels=(16, 32, 64, 128)),
        "v2 with a 160-row ROI (34.4 mm)": replace(shipped, roi_rows=160, input_rows=160),
        "v2 with body widths doubling from 16": replace(shipped, channels=()),
    }


def architecture_speeds(candidates: dict[str, UNetConfig], image: np.ndarray,
                        repeats: int = ARCHITECTURE_REPEATS) -> list[dict]:
    """Network time (ms, p50/p99) of each candidate, untrained, eager torch and ONNX Runtime,
    all interleaved."""
    torch.manual_seed(0)
    engines = {}
    for name, config in candidates.items():
        model = UNet(config).eval()
        roi_rows = config.roi_rows or image.shape[0]
        roi = np.multiply(image[:roi_rows], np.float32(1.0 / 255.0), dtype=np.float32)[None, None]
        engines[name] = (model, roi, {"torch": TorchModel(model),
                                      "onnxruntime": OnnxRuntimeModel(model, roi.shape[-2:])})
    times: dict[tuple[str, str], list[float]] = {}
    for repeat in range(repeats + 10):
        for name, (_, roi, backends) in engines.items():
            for backend, engine in backends.items():
                start = time.perf_counter()
                engine(roi)
                if repeat >= 10:  # the first calls warm caches and allocators
                    times.setdefault((name, backend), []).append((time.perf_counter() - start) * 1e3)
    rows = []
    for name, (model, roi, backends) in engines.items():
        row = {"architecture": name, "parameters": parameter_count(model),
               "roi": list(roi.shape[-2:]), "input": list(model.config.input_shape)}
        for backend in backends:
            values = times[(name, backend)]
            row[f"{backend}_ms_p50"] = float(np.percentile(values, 50))
            row[f"{backend}_ms_p99"] = float(np.percentile(values, 99))
        rows.append(row)
    return rows


def run_bench(model: Path, predecessor: Path = PREDECESSOR, phantoms: int = 20, n: int = 60,
              seed: int = 1000, ramps: int = 2, out_of_view: int = 4,
              progress: bool = True) -> dict:
    load_before = os.getloadavg()
    started = time.monotonic()
    current = load_checkpoint(model)
    old = load_checkpoint(predecessor)
    calibration_images, _ = oracle_frames(_default_simulator(), CALIBRATION_FRAMES,
                                          np.random.default_rng(CALIBRATION_SEED))
    v2_torch = Segmenter(current, backend="torch")
    segmenters = {
        "v1 torch": Segmenter(old, backend="torch"),
        "v1 onnxruntime": Segmenter(old, backend="onnxruntime"),
        "v2 torch": v2_torch,
        "v2 torchscript": Segmenter(current, engine=TorchScriptModel(
            current.model, (v2_torch.roi_rows, v2_torch.geometry.width))),
        "v2 torch.ao int8": Segmenter(current, engine=Int8Model(
            current.model, _rois(v2_torch, calibration_images))),
        "v2 onnxruntime": Segmenter(current, backend="onnxruntime"),
    }
    unseen_frames = evaluation_frames(DEFAULT_PHANTOM, n, seed, phantoms, ramps, out_of_view,
                                      progress)
    unseen = evaluate_segmenters(segmenters, unseen_frames, progress)
    default_frames = evaluation_frames(DEFAULT_PHANTOM, 4 * n, seed, progress=progress)
    default = evaluate_segmenters({key: segmenters[key] for key in ("v1 torch", "v2 onnxruntime")},
                                  default_frames, progress)
    speeds = architecture_speeds(architectures(current.model.config, old.model.config),
                                 unseen_frames[0].oracle_images[0])
    return {
        "cpu_model": cpu_model_name(),
        "load_average_before": list(load_before),
        "load_average_after": list(os.getloadavg()),
        "threads": 1,
        "torch": str(torch.__version__),
        "onnxruntime": _onnxruntime_version(),
        "model": str(model),
        "predecessor": str(predecessor),
        "model_bytes": Path(model).stat().st_size,
        "predecessor_bytes": Path(predecessor).stat().st_size,
        "phantoms": phantoms, "n_per_phantom": n, "seed": seed,
        "ramps_per_phantom": ramps, "out_of_view_per_phantom": out_of_view,
        "frames": {"oracle": phantoms * n,
                   "ramps_and_out_of_view": sum(len(f.ramp_images) for f in unseen_frames)},
        "unseen_random_phantoms": unseen,
        "default_phantom": default,
        "architectures": speeds,
        "wall_time_s": time.monotonic() - started,
    }


def _default_simulator():
    from robdvt import _core

    return _core.UltrasoundSimulator(_core.Phantom.from_file(str(DEFAULT_PHANTOM)))


def _onnxruntime_version() -> str:
    import onnxruntime

    return str(onnxruntime.__version__)


def _fmt(value: float | None, digits: int) -> str:
    return "–" if value is None else f"{value:.{digits}f}"


def readme_tables(result: dict) -> str:
    """The markdown tables docs/results.md quotes: old vs new by segmenter, detection by open
    fraction, lumen states, and the architecture candidates."""
    unseen = result["unseen_random_phantoms"]
    lines = [(f"CPU: {result['cpu_model']}, one thread; load average "
             f"{result['load_average_before'][0]:.2f} before, {result['load_average_after'][0]:.2f} "
             f"after."), "",
             ("| segmenter | Dice | centroid mean / p95 (mm) | detection | false positives | "
             "artery as vein | infer p50 / p99 (ms) | ramps: detection / false positives |"),
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for name, report in unseen.items():
        o, r = report["oracle"], report.get("ramps", {})
        lines.append(
            f"| {name} | {_fmt(o['dice'], 3)} | {_fmt(o['centroid_err_mm'], 2)} / "
            f"{_fmt(o['centroid_err_mm_p95'], 2)} | {_fmt(o['detection_rate'], 3)} | "
            f"{_fmt(100 * o['false_positive_rate'], 1)} % | {o['artery_as_vein'] + r.get('artery_as_vein', 0)} | "
            f"{_fmt(o['infer_ms_p50'], 2)} / {_fmt(o['infer_ms_p99'], 2)} | "
            f"{_fmt(r.get('detection_rate'), 3)} / {_fmt(r.get('false_positive_rate'), 3)} |")
    lines += ["", "| open fraction (oracle + ramps) | frames | " +
              " | ".join(f"{name} detection" for name in ("v1 torch", "v2 onnxruntime")) + " |",
              "| --- | --- | --- | --- |"]
    old_bins = unseen["v1 torch"]["all"]["by_open_fraction"]
    new_bins = unseen["v2 onnxruntime"]["all"]["by_open_fraction"]
    for old_bin, new_bin in zip(old_bins, new_bins):
        lo, hi = new_bin["open_fraction"]
        lines.append(f"| {lo:g}–{min(hi, 1.0):g} | {new_bin['present']} | "
                     f"{_fmt(old_bin['detection_rate'], 3)} | {_fmt(new_bin['detection_rate'], 3)} |")
    states = unseen["v2 onnxruntime"]["all"]["states"]
    lines += ["", ("| true state → reported (v2, oracle + ramps + out of view) | open | sliver | "
              "closed | absent |"), "| --- | --- | --- | --- | --- |"]
    for truth, row in states["confusion"].items():
        lines.append(f"| {truth} | " + " | ".join(str(v) for v in row.values()) + " |")
    lines.append(f"\nState accuracy {_fmt(states['accuracy'], 3)}; P(closed): Brier "
                 f"{_fmt(states['closed_brier'], 3)}, ECE {_fmt(states['closed_ece'], 3)}.")
    lines += ["", ("| architecture (untrained, network only) | parameters | eager torch p50 (ms) | "
              "ONNX Runtime p50 / p99 (ms) |"), "| --- | --- | --- | --- |"]
    for row in result["architectures"]:
        lines.append(f"| {row['architecture']} | {row['parameters'] / 1e3:.0f} k | "
                     f"{row['torch_ms_p50']:.2f} | {row['onnxruntime_ms_p50']:.2f} / "
                     f"{row['onnxruntime_ms_p99']:.2f} |")
    return "\n".join(lines)
