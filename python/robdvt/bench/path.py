"""`robdvt bench path`: accuracy on the reference paths (clean and noisy) and timing.

Accuracy: each reference path (robdvt.path.reference) from 300 waypoints, once noise-free and
`seeds` times with isotropic Gaussian noise σ = 0.5 mm per axis on the interior waypoints (the
start and end marks exact); the noisy figures are the worst over the seeds, with the mean beside.
Beside each noisy fit, on the same waypoints: the baseline of a generalised-cross-validation
smoothing spline (SmoothingSplinePath), scored the same way; "fit_no_worse" says whether the fit's
worst position and orientation errors are at most the spline's on every path.
Spacing × noise table (the issue's judgement of a fit that adapts to its data): on each reference
path and the tapered arm, waypoints every 1–5 mm (evenly spaced t; the spacing quoted is the mean),
with σ = 0–1 mm Gaussian noise per axis on every waypoint, ends included, and the matching probe-axis
noise (AXIS_NOISE_PER_POSITION: σ = 0.3 mm goes with 3 mrad per perpendicular direction); per cell
the mean over `table_seeds` realisations (seeds from TABLE_SEED_BASE, disjoint from every seed
the fit's tests and settings were made on; one realisation when σ = 0) of the max position and
orientation errors of the fit and of the spline, and their ratios (fit / spline, > 1: the fit is
worse).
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
from scipy.interpolate import make_smoothing_spline
from scipy.spatial import cKDTree

from robdvt.geometry import matrix_to_quaternion, probe_frames
from robdvt.path.fit import fit_path
from robdvt.path.reference import REFERENCE_PATHS, TAPERED_ARM, PathErrors, path_errors

WAYPOINTS = 300
NOISE_SIGMA = 0.5e-3  # m, per axis
FIT_REPEATS = 21
EVAL_CALLS = 200_000
# The authors' Python implementation (issue figures): one position sample, one 0.3 m fit.
AUTHORS_POSITION_US = 190.0
AUTHORS_FIT_MS = 200.0

TABLE_PATHS = {**REFERENCE_PATHS, TAPERED_ARM.name: TAPERED_ARM}
TABLE_SPACINGS_MM = (1.0, 2.0, 3.0, 4.0, 5.0)
TABLE_NOISE_MM = (0.0, 0.25, 0.5, 1.0)
AXIS_NOISE_PER_POSITION = 10.0  # rad of probe-axis noise per m of position noise
TABLE_SEED_BASE = 10_000

SPLINE_SAMPLES = 4001  # samples of the spline for its closest points (75 µm apart on 0.3 m)


class SmoothingSplinePath:
    """The baseline: scipy's make_smoothing_spline (λ by generalised cross-validation) per axis
    of the waypoints and of their probe axes, over the waypoints' normalised chord length s; the
    frame at s has z along the smoothed probe axis and x along the spline's derivative made
    perpendicular to it. It offers what path_errors reads of a path model."""

    def __init__(self, points: np.ndarray, axes: np.ndarray) -> None:
        chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
        s = chord / chord[-1]
        self._position = [make_smoothing_spline(s, points[:, k]) for k in range(3)]
        self._tangent = [spline.derivative() for spline in self._position]
        self._axis = [make_smoothing_spline(s, axes[:, k]) for k in range(3)]
        self._s = np.linspace(0.0, 1.0, SPLINE_SAMPLES)
        self._samples = self.position(self._s)
        self._tree = cKDTree(self._samples)
        self.path_length = float(np.linalg.norm(np.diff(self._samples, axis=0), axis=1).sum())

    def position(self, s: np.ndarray) -> np.ndarray:
        return np.column_stack([spline(s) for spline in self._position])

    def orientation(self, s: np.ndarray) -> np.ndarray:
        tangent = np.column_stack([spline(s) for spline in self._tangent])
        axis = np.column_stack([spline(s) for spline in self._axis])
        return matrix_to_quaternion(probe_frames(tangent, axis))

    def closest_s(self, points: np.ndarray) -> np.ndarray:
        """s of the closest point of the sampled spline (foot point on the nearer of the two
        sample segments around the nearest sample)."""
        _, nearest = self._tree.query(points)
        best_s = self._s[nearest]
        best = np.linalg.norm(self._samples[nearest] - points, axis=1)
        for offset in (-1, 0):
            lo = np.clip(nearest + offset, 0, SPLINE_SAMPLES - 2)
            a, b = self._samples[lo], self._samples[lo + 1]
            u = np.clip(np.sum((points - a) * (b - a), axis=1) / np.sum((b - a) ** 2, axis=1), 0, 1)
            distance = np.linalg.norm(a + u[:, None] * (b - a) - points, axis=1)
            closer = distance < best
            best = np.where(closer, distance, best)
            best_s = np.where(closer, self._s[lo] + u * (self._s[lo + 1] - self._s[lo]), best_s)
        return best_s


def accuracy(seeds: int) -> dict:
    results = {}
    for name, reference in REFERENCE_PATHS.items():
        points, axes = reference.waypoints(WAYPOINTS)
        clean = path_errors(fit_path(points, axes), reference, points[0], points[-1])
        noisy, spline = [], []
        for seed in range(seeds):
            noisy_points, noisy_axes = reference.noisy_waypoints(
                WAYPOINTS, NOISE_SIGMA, np.random.default_rng(seed)
            )
            ends = (noisy_points[0], noisy_points[-1])
            noisy.append(path_errors(fit_path(noisy_points, noisy_axes), reference, *ends))
            spline.append(path_errors(SmoothingSplinePath(noisy_points, noisy_axes), reference, *ends))
        results[name] = {"clean": asdict(clean), "noisy": _summary(noisy),
                         "noisy_smoothing_spline": _summary(spline)}
    return results


def spacing_noise_table(seeds: int) -> list[dict]:
    """One cell per path, spacing and noise (module docstring)."""
    cells = []
    for name, reference in TABLE_PATHS.items():
        length = reference.length()
        for spacing_mm in TABLE_SPACINGS_MM:
            count = round(length / (spacing_mm * 1e-3)) + 1
            for noise_mm in TABLE_NOISE_MM:
                fit, spline = [], []
                for seed in range(TABLE_SEED_BASE, TABLE_SEED_BASE + (seeds if noise_mm else 1)):
                    points, axes = reference.noisy_waypoints(
                        count,
                        noise_mm * 1e-3,
                        np.random.default_rng(seed),
                        axis_sigma=AXIS_NOISE_PER_POSITION * noise_mm * 1e-3,
                        exact_ends=False,
                    )
                    ends = (points[0], points[-1])
                    fit.append(path_errors(fit_path(points, axes), reference, *ends))
                    spline.append(path_errors(SmoothingSplinePath(points, axes), reference, *ends))
                cell = {"path": name, "spacing_mm": spacing_mm, "noise_mm": noise_mm,
                        "waypoints": count, "realisations": len(fit)}
                for key in ("max_pos_err_mm", "max_ori_err_deg"):
                    cell[f"fit_{key}"] = float(np.mean([getattr(e, key) for e in fit]))
                    cell[f"spline_{key}"] = float(np.mean([getattr(e, key) for e in spline]))
                    cell[f"{key}_ratio"] = cell[f"fit_{key}"] / cell[f"spline_{key}"]
                cells.append(cell)
    return cells


def table_markdown(cells: list[dict]) -> str:
    """The table as docs/results.md quotes it: one row per path and spacing, one column per noise
    level with "fit / spline" position (mm) and orientation (°) errors."""
    header = "| path | spacing | " + " | ".join(f"σ {noise:g} mm" for noise in TABLE_NOISE_MM) + " |"
    lines = [header, "| --- | --- |" + " --- |" * len(TABLE_NOISE_MM)]
    rows: dict[tuple[str, float], list[str]] = {}
    for cell in cells:
        rows.setdefault((cell["path"], cell["spacing_mm"]), []).append(
            f"{cell['fit_max_pos_err_mm']:.3f} / {cell['spline_max_pos_err_mm']:.3f} mm, "
            f"{cell['fit_max_ori_err_deg']:.2f}° / {cell['spline_max_ori_err_deg']:.2f}°"
        )
    for (path, spacing), entries in rows.items():
        lines.append(f"| {path} | {spacing:g} mm | " + " | ".join(entries) + " |")
    return "\n".join(lines)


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


def run_benchmark(json_path: str | Path, seeds: int = 10, table_seeds: int = 5) -> dict:
    if seeds < 1:
        raise ValueError(f"--seeds: must be ≥ 1, got {seeds}")
    if table_seeds < 1:
        raise ValueError(f"--table-seeds: must be ≥ 1, got {table_seeds}")
    paths = accuracy(seeds)
    table = spacing_noise_table(table_seeds)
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
    for key in ("max_pos_err_mm", "max_ori_err_deg"):
        result[f"spline_noisy_{key}"] = max(
            p["noisy_smoothing_spline"][key] for p in paths.values()
        )
    result["fit_no_worse"] = all(
        p["noisy"][key] <= p["noisy_smoothing_spline"][key]
        for p in paths.values()
        for key in ("max_pos_err_mm", "max_ori_err_deg")
    )
    result["table_seeds"] = table_seeds
    result["spacing_noise_table"] = table
    for key in ("max_pos_err_mm", "max_ori_err_deg"):
        result[f"table_worst_{key}_ratio"] = max(cell[f"{key}_ratio"] for cell in table)
    result["table_cells_fit_worse"] = sum(
        cell["max_pos_err_mm_ratio"] > 1.0 or cell["max_ori_err_deg_ratio"] > 1.0 for cell in table
    )
    Path(json_path).write_text(json.dumps(result, indent=2) + "\n")
    print(readme_line(result))
    print(table_markdown(table))
    return result


def readme_line(result: dict) -> str:
    return (
        f"| path model | eval {result['eval_us_per_pose']:.2f} µs/pose (C++, "
        f"{result['speedup_eval_vs_authors']:.0f}× authors') | fit {result['fit_ms']:.1f} ms "
        f"({result['fit_waypoints']} waypoints) | clean ≤ {result['max_pos_err_mm']:.3f} mm / "
        f"{result['max_ori_err_deg']:.2f}° | σ {result['noise_sigma_mm']:g} mm noise ≤ "
        f"{result['noisy_max_pos_err_mm']:.2f} mm / {result['noisy_max_ori_err_deg']:.1f}° "
        f"(GCV smoothing spline {result['spline_noisy_max_pos_err_mm']:.2f} mm / "
        f"{result['spline_noisy_max_ori_err_deg']:.1f}°) |"
    )
