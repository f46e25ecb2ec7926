"""Ultrasound segmentation datasets: B-mode frames with the ground truth of every vessel.

Layout of a dataset directory:
    images/NNNNNN.png   8-bit B-mode in MODEL_GEOMETRY (256 × 256 over 37.5 × 55 mm, row 0 at the
                        probe face): a frame of another depth preset is resampled along its rows
                        to this row spacing (robdvt.sim.images.to_model_rows, as the segmenter
                        does) and cropped or padded with black
    labels/NNNNNN.png   lumen per pixel, same geometry: 0 none, vein k → k + 1, 255 the artery
                        (clot included)
    walls/NNNNNN.png    255 on the coapted walls of a vein collapsed beyond
                        UltrasoundSimulator::kCollapsedWallCollapse, 0 elsewhere
    samples.jsonl       one JSON object per sample: phantom and its variants, probe placement,
                        time, coupling per column, and each vessel's ground truth
    dataset.json        summary: count, geometry, sampling and (with randomize) the ranges used

Samples: with randomize, a new phantom (robdvt.sim.randomize.random_phantom, every variant drawn
with VARIANT_PROBABILITY) and ultrasound appearance every SAMPLES_PER_PHANTOM samples, from the
generator default_rng([DATASET_STREAM, seed]) (disjoint from the benchmarks' stream). Of each
phantom's samples, SCAN_SAMPLES lie along the oracle path (s uniform, contact force log-uniform in
FORCE_RANGE, lateral offset uniform in LATERAL_RANGE), RAMP_SAMPLES form one compression ramp of a
vein in view (the forces that bring it to collapses spread over RAMP_COLLAPSES, half of them where
the lumen is a sliver or just closed) and the rest have the probe OUT_OF_VIEW_LATERAL beside the
vein. Each frame's time (the artery's pulse phase) is uniform in [0, PULSE_TIME_RANGE).
Without randomize, every sample is a scan sample of the given phantom.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from robdvt import _core
from robdvt.sim import randomize
from robdvt.sim.images import to_model_rows, write_grey

FORCE_RANGE = (0.2, 15.0)        # N, log-uniform
LATERAL_RANGE = (-0.008, 0.008)  # m
OUT_OF_VIEW_LATERAL = (0.03, 0.045)  # m, |offset| of the probe centre from the target vein
SAMPLES_PER_PHANTOM = 16
SCAN_SAMPLES = 8
RAMP_SAMPLES = 6
FULL_COLLAPSE_RANGE = (0.0, 1.15)     # collapse c of half a ramp's frames ...
NEAR_CLOSED_COLLAPSE = (0.7, 1.02)    # ... and of the other half (sliver to just closed)
PULSE_TIME_RANGE = 10.0               # s
DATASET_STREAM = 4242                 # default_rng([DATASET_STREAM, seed]): the training phantoms
MODEL_GEOMETRY = _core.UltrasoundGeometry()  # 256 × 256 over 37.5 mm × 55 mm


def geometry_record(geometry: _core.UltrasoundGeometry) -> dict:
    """The image geometry as a dataset records it (with its pixel spacing, m)."""
    return {**geometry.to_dict(), "col_spacing": geometry.col_spacing,
            "row_spacing": geometry.row_spacing}


def prepare_dataset_directory(phantom_path: Path, n: int, out: Path, what: str = "--n") -> None:
    """Checks a dataset request (n ≥ 1 samples of an existing phantom spec) and makes out/images,
    out/labels and out/walls."""
    if n < 1:
        raise ValueError(f"{what}: need at least one sample, got {n}")
    if not Path(phantom_path).is_file():
        raise FileNotFoundError(f"{phantom_path}: phantom spec not found")
    for sub in ("images", "labels", "walls"):
        (out / sub).mkdir(parents=True, exist_ok=True)


def _phantoms(phantom_path: Path, randomized: bool, rng: np.random.Generator
              ) -> Iterator[tuple[_core.UltrasoundSimulator, dict]]:
    """Endless (simulator, spec) pairs: the given phantom, or fresh random ones."""
    base = _core.load_phantom_spec(str(phantom_path))
    if not randomized:
        phantom = _core.Phantom.from_file(str(phantom_path))
        simulator = _core.UltrasoundSimulator(phantom)
        while True:
            yield simulator, {"spec": base, "params": simulator.params.to_dict()}
    while True:
        phantom, spec, params = randomize.random_phantom(base, rng, draw_variants=True)
        yield _core.UltrasoundSimulator(phantom, params=params), {"spec": spec,
                                                                  "params": params.to_dict()}


def collapse_force(spec: dict, vein: int) -> float:
    """Vein `vein`'s collapse force (N) in a spec dict (0: the target vein)."""
    return float((spec["vein"] if vein == 0 else spec["other_veins"][vein - 1])["collapse_force"])


def ramp_forces(simulator: _core.UltrasoundSimulator, spec: dict, vein: int, s: float,
                lateral: float, collapses: np.ndarray) -> np.ndarray:
    """Contact forces (N) that bring vein `vein` at placement (s, lateral) to the collapses
    c = f·w/collapse_force, w its pressure ratio read from a frame at 1 N (w varies little with
    force); clipped to FORCE_RANGE."""
    position, quaternion = simulator.place_on_oracle_path(s, 1.0, lateral)
    frame = simulator.simulate(position, quaternion)
    ratio = max(float(frame["veins"][vein]["pressure_ratio"]), 0.05)
    return np.clip(np.asarray(collapses) * collapse_force(spec, vein) / ratio, *FORCE_RANGE)


def _placements(rng: np.random.Generator, simulator: _core.UltrasoundSimulator, spec: dict,
                randomized: bool) -> list[tuple[str, float, float, float]]:
    """One phantom's (kind, s, force N, lateral m) placements (module docstring)."""
    def scan() -> tuple[str, float, float, float]:
        return ("scan", float(rng.uniform(0.0, 1.0)),
                float(np.exp(rng.uniform(*np.log(FORCE_RANGE)))), float(rng.uniform(*LATERAL_RANGE)))

    if not randomized:
        return [scan() for _ in range(SAMPLES_PER_PHANTOM)]
    placements = [scan() for _ in range(SCAN_SAMPLES)]
    s, lateral = float(rng.uniform(0.05, 0.95)), float(rng.uniform(*LATERAL_RANGE))
    position, quaternion = simulator.place_on_oracle_path(s, 1.0, lateral)
    frame = simulator.simulate(position, quaternion)
    in_view = [k for k, vein in enumerate(frame["veins"]) if vein["visible"]] or [0]
    vein = int(rng.choice(in_view))
    half = RAMP_SAMPLES // 2
    collapses = np.sort(np.concatenate([rng.uniform(*FULL_COLLAPSE_RANGE, half),
                                        rng.uniform(*NEAR_CLOSED_COLLAPSE, RAMP_SAMPLES - half)]))
    placements += [("ramp", s, float(force), lateral)
                   for force in ramp_forces(simulator, spec, vein, s, lateral, collapses)]
    while len(placements) < SAMPLES_PER_PHANTOM:
        offset = float(rng.choice([-1.0, 1.0]) * rng.uniform(*OUT_OF_VIEW_LATERAL))
        placements.append(("out_of_view", float(rng.uniform(0.0, 1.0)),
                           float(np.exp(rng.uniform(*np.log(FORCE_RANGE)))), offset))
    return placements


def model_frame(frame: dict, geometry: _core.UltrasoundGeometry) -> dict:
    """A simulated frame's image, labels and walls in MODEL_GEOMETRY (module docstring)."""
    return {"image": to_model_rows(frame["image"], geometry, MODEL_GEOMETRY),
            "labels": to_model_rows(frame["labels"], geometry, MODEL_GEOMETRY, cv2.INTER_NEAREST),
            "walls": to_model_rows(frame["collapsed_walls"], geometry, MODEL_GEOMETRY,
                                   cv2.INTER_NEAREST)}


def vessel_records(frame: dict, labels: np.ndarray, geometry: _core.UltrasoundGeometry) -> dict:
    """Per vessel of a simulated frame the truth a sample records; pixel counts in MODEL_GEOMETRY."""
    scale = geometry.row_spacing / MODEL_GEOMETRY.row_spacing
    pixel_area_mm2 = MODEL_GEOMETRY.pixel_area * 1e6
    veins = []
    for k, vein in enumerate(frame["veins"]):
        pixels = int(np.count_nonzero(labels == k + 1))
        veins.append({
            "id": vein["id"], "present": bool(vein["present"]), "visible": bool(vein["visible"]),
            "thrombosed": bool(vein["thrombosed"]), "compliance": vein["compliance"],
            "residual_open": vein["residual_open"], "collapse": vein["collapse"],
            "pixels": pixels, "area_mm2": pixels * pixel_area_mm2,
            "rest_area_mm2": vein["rest_area"] * 1e6, "coupled": vein["coupled"],
            "open_fraction": vein["area"] / vein["rest_area"] if vein["rest_area"] > 0 else 0.0,
            "center_px": [vein["center_px"][0] * scale, vein["center_px"][1]]})
    artery = frame["artery"]
    return {"veins": veins,
            "artery": {"visible": bool(artery["visible"]),
                       "pixels": int(np.count_nonzero(labels == 255)),
                       "center_px": [artery["center_px"][0] * scale, artery["center_px"][1]]}}


def phantom_samples(simulator: _core.UltrasoundSimulator, spec: dict, rng: np.random.Generator,
                    randomized: bool = True) -> Iterator[tuple[dict, dict]]:
    """One phantom's SAMPLES_PER_PHANTOM samples (module docstring): (frame in MODEL_GEOMETRY:
    image, labels, walls; its record without file names)."""
    variants = randomize.variants_of(spec)
    geometry = simulator.geometry
    for kind, s, force, lateral in _placements(rng, simulator, spec, randomized):
        position, quaternion = simulator.place_on_oracle_path(s, force, lateral)
        time = float(rng.uniform(0.0, PULSE_TIME_RANGE))
        frame = simulator.simulate(position, quaternion, time=time)
        converted = model_frame(frame, geometry)
        record = {
            "phantom": spec["name"], "phantom_seed": spec["seed"], "variants": list(variants),
            "kind": kind, "s": s, "force": force, "lateral": lateral, "time": time,
            "depth": geometry.depth, "probe_position": position.tolist(),
            "probe_quaternion": quaternion.tolist(), "contact_force": frame["contact_force"],
            "in_contact": frame["in_contact"], "coupled_fraction": frame["coupled_fraction"],
            "column_coupled": "".join(str(int(c)) for c in frame["column_coupled"]),
            **vessel_records(frame, converted["labels"], geometry),
        }
        yield converted, record


def write_dataset(phantom_path: Path, n: int, out: Path, randomized: bool = False,
                  seed: int = 0, progress: bool = True) -> dict:
    """Writes n samples to `out` (layout above); returns the dataset.json summary."""
    prepare_dataset_directory(phantom_path, n, out)
    rng = np.random.default_rng([DATASET_STREAM, seed])
    sources = _phantoms(phantom_path, randomized, rng)
    counts = {"vein_visible": 0, "empty_masks": 0, "phantoms": 0}
    variants_seen: dict[str, int] = {}
    index = 0
    bar = tqdm(total=n, desc="us-dataset", disable=not progress, unit="frame")
    with open(out / "samples.jsonl", "w") as samples:
        while index < n:
            simulator, description = next(sources)
            spec = description["spec"]
            counts["phantoms"] += 1
            for name in randomize.variants_of(spec):
                variants_seen[name] = variants_seen.get(name, 0) + 1
            for converted, record in phantom_samples(simulator, spec, rng, randomized):
                if index >= n:
                    break
                name = f"{index:06d}.png"
                write_grey(out / "images" / name, converted["image"])
                write_grey(out / "labels" / name, converted["labels"])
                write_grey(out / "walls" / name, converted["walls"] * 255)
                counts["vein_visible"] += any(v["visible"] for v in record["veins"])
                counts["empty_masks"] += not any(v["pixels"] for v in record["veins"])
                record = {"index": index, "image": f"images/{name}", "labels": f"labels/{name}",
                          "walls": f"walls/{name}", **record}
                if randomized:
                    record["spec"] = spec
                    record["ultrasound_params"] = description["params"]
                samples.write(json.dumps(record) + "\n")
                index += 1
                bar.update()
    bar.close()
    summary = {
        "count": n,
        "phantom": str(phantom_path),
        "randomize": randomized,
        "seed": seed,
        "stream": DATASET_STREAM,
        "geometry": geometry_record(MODEL_GEOMETRY),
        "sampling": {"force_log_uniform_n": FORCE_RANGE, "lateral_m": LATERAL_RANGE,
                     "out_of_view_lateral_m": OUT_OF_VIEW_LATERAL, "s": (0.0, 1.0),
                     "samples_per_phantom": SAMPLES_PER_PHANTOM if randomized else n,
                     "scan_samples": SCAN_SAMPLES, "ramp_samples": RAMP_SAMPLES,
                     "full_collapse": FULL_COLLAPSE_RANGE,
                     "near_closed_collapse": NEAR_CLOSED_COLLAPSE,
                     "pulse_time_s": (0.0, PULSE_TIME_RANGE)},
        "phantoms": counts["phantoms"],
        "variants": variants_seen,
        "vein_visible": counts["vein_visible"],
        "empty_masks": counts["empty_masks"],
    }
    if randomized:
        summary["phantom_ranges"] = randomize.PHANTOM_RANGES
        summary["variant_ranges"] = randomize.VARIANT_RANGES
        summary["ultrasound_ranges"] = randomize.ULTRASOUND_RANGES
    (out / "dataset.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary
