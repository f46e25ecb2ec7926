"""`robdvt bench path`: accuracy on the reference paths (clean and noisy) and timing.

Accuracy: each reference path (robdvt.path.reference) from 300 waypoints, once noise-free and
`seeds` times with isotropic Gaussian noise σ = 0.5 mm per axis on the interior waypoints (the
start and end marks exact); the noisy figures are the worst over the seeds, with the mean beside.
Timing: fit_ms is the median wall time of fit_path on the 300-waypoint S-curve; eval_us_per_pose is
the C++ mean time of one full evaluation (position, orientation and both s-derivatives), timed in a
C++ loop (PathModel.benchmark), i.e. what the 1 kHz controller pays.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np

from robdvt.path.fit import fit_path
from robdvt.path.reference import REFERENCE_PATHS, PathErrors, path_errors

WAYPOINTS = 300
NOISE_SIGMA = 0.5e-3  # m, per axis
FIT_REPEATS = 21
EVAL_CALLS = 200_000
# The authors' Python implementation (issue figures): one position sample, one 0.3 m fit.
AUTHORS_POSITION_US = 190.0
AUTHORS_FIT_MS = 200.0


def accuracy(seeds: int) -> dict:
    results = {}
    for name, reference in REFERENCE_PATHS.items():
        points, axes = reference.waypoints(WAYPOINTS)
        clean = path_errors(fit_path(points, axes), reference, points[0], points[-1])
        noisy = []
        for seed in range(seeds):
            noisy_points, noisy_axes = reference.noisy_waypoints(
                WAYPOINTS, NOISE_SIGMA, np.random.default_rng(seed)
            )
            noisy.append(
                path_errors(
                    fit_path(noisy_points, noisy_axes), reference, noisy_points[0], noisy_points[-1]
                )
            )
        results[name] = {"clean": asdict(clean), "noisy": _summary(noisy)}
    return results


def _summary(errors: list[PathErrors]) -> dict:
    table = {key: np.array([asdict(e)[key] for e in errors]) for key in asdict(errors[0])}
    summary = {
        key: float(values.max()) for key, values in table.items() if key != "path_length_err_mm"
    }
    summary["path_length_err_mm"] = float(
        table["path_length_err_mm"][np.abs(table["path_length_err_mm"]).argmax()]
    )
    summary["mean"] = {key: float(values.mean()) for key, values in table.items()}
    return summary


def timing() -> dict:
    reference = REFERENCE_PATHS["s_curve"]
    points, axes = reference.waypoints(WAYPOINTS)
    durations = []
    for _ in range(FIT_REPEATS):
        start = time.perf_counter()
        model = fit_path(points, axes)
        durations.append(time.perf_counter() - start)
    cpp = model.benchmark(EVAL_CALLS)
    s = np.linspace(0.0, 1.0, EVAL_CALLS)
    start = time.perf_counter()
    model.position(s)
    model.orientation(s)
    python_us = (time.perf_counter() - start) / EVAL_CALLS * 1e6
    fit_ms = 1e3 * float(np.median(durations))
    return {
        "fit_ms": fit_ms,
        "fit_waypoints": WAYPOINTS,
        "eval_us_per_pose": cpp["sample_us"],
        "eval_us_per_position": cpp["position_us"],
        "closest_local_us": cpp["closest_local_us"],
        "closest_global_us": cpp["closest_global_us"],
        "python_vectorised_us_per_pose": python_us,
        "speedup_eval_vs_authors": AUTHORS_POSITION_US / cpp["sample_us"],
        "speedup_fit_vs_authors": AUTHORS_FIT_MS / fit_ms,
    }


def run_benchmark(json_path: str | Path, seeds: int = 10) -> dict:
    if seeds < 1:
        raise ValueError(f"--seeds: must be ≥ 1, got {seeds}")
    paths = accuracy(seeds)
    result = {
        "benchmark": "path",
        "waypoints": WAYPOINTS,
        "noise_sigma_mm": NOISE_SIGMA * 1e3,
        "seeds": seeds,
        "reference_paths": paths,
        **timing(),
    }
    result["max_pos_err_mm"] = max(p["clean"]["max_pos_err_mm"] for p in paths.values())
    result["max_ori_err_deg"] = max(p["clean"]["max_ori_err_deg"] for p in paths.values())
    result["noisy_max_pos_err_mm"] = max(p["noisy"]["max_pos_err_mm"] for p in paths.values())
    result["noisy_max_ori_err_deg"] = max(p["noisy"]["max_ori_err_deg"] for p in paths.values())
    Path(json_path).write_text(json.dumps(result, indent=2) + "\n")
    print(readme_line(result))
    return result


def readme_line(result: dict) -> str:
    return (
        f"| path model | eval {result['eval_us_per_pose']:.2f} µs/pose (C++, "
        f"{result['speedup_eval_vs_authors']:.0f}× authors') | fit {result['fit_ms']:.1f} ms "
        f"({result['fit_waypoints']} waypoints) | clean ≤ {result['max_pos_err_mm']:.3f} mm / "
        f"{result['max_ori_err_deg']:.2f}° | σ {result['noise_sigma_mm']:g} mm noise ≤ "
        f"{result['noisy_max_pos_err_mm']:.2f} mm / {result['noisy_max_ori_err_deg']:.1f}° |"
    )
