"""`robdvt bench plan`: `robdvt plan --evaluate` on the default phantom and on randomised ones,
one row per phantom for the table of docs/results.md, checked against the issue's targets.

Phantoms: robdvt.sim.randomize draws (anatomy, arm placement and yaw, tissue, thrombi) of the
planning stream of bench/phantoms.py (unseen by the UNet, within the robot's reach).

Per phantom: the deviation of the true vein centroid from the image centre line over the
evaluation sweep of the coarse and of the fine path (deviation.*, mm), each path's distance to
the skin line above the vein (path_to_vein.*.max_mm), to the vein centre line (.vertical) and
of the vein from its probe axis (.axis; planning/evaluation.py), the wall time of the run and
the controller's late ticks (it runs in real time beside seg serve), and the planning sweeps
made (more than one: the coarse path's sweep lost the vein and re-centred ones followed).
"""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

from robdvt.bench.phantoms import STREAMS, bench_phantoms
from robdvt.runtime.controller_process import DEFAULT_PHANTOM

TARGETS = {  # mm, the bounds on the fine path
    ("deviation", "fine", "mean_mm"): 0.8,
    ("deviation", "fine", "std_mm"): 0.4,
    ("deviation", "fine", "max_mm"): 1.7,
    ("path_to_vein", "fine", "max_mm"): 1.0,
}


def _value(metrics: dict, key: tuple[str, ...]):
    for part in key:
        if not isinstance(metrics, dict) or part not in metrics:
            return None
        metrics = metrics[part]
    return metrics


def phantom_row(name: str, metrics: dict) -> dict:
    """One table row of a run's metrics.json; `meets_targets` False when a figure is missing."""
    row = {"phantom": name, "outcome": metrics["outcome"],
           "fault": (metrics.get("fault") or {}).get("message")}
    for stage in ("coarse", "fine"):
        for stat in ("mean_mm", "std_mm", "max_mm"):
            row[f"deviation_{stage}_{stat}"] = _value(metrics, ("deviation", stage, stat))
        row[f"path_to_vein_{stage}_max_mm"] = _value(metrics, ("path_to_vein", stage, "max_mm"))
        for kind in ("vertical", "axis"):
            row[f"path_to_vein_{stage}_{kind}_max_mm"] = _value(
                metrics, ("path_to_vein", stage, kind, "max_mm"))
    row["planning_sweeps"] = len(metrics.get("planning_sweeps", []))
    row["wall_s"] = _value(metrics, ("timing", "total_s"))
    row["late_ticks"] = _value(metrics, ("controller", "late_ticks"))
    row["ticks"] = _value(metrics, ("controller", "ticks"))
    missed = [".".join(key) for key, bound in TARGETS.items()
              if (value := _value(metrics, key)) is None or value > bound]
    row["missed_targets"] = missed
    row["meets_targets"] = metrics["outcome"] == "completed" and not missed
    return row


def run_bench(n: int, json_path: Path, keep: Path | None = None, default: bool = True,
              say=print) -> dict:
    """The default phantom (if `default`) and the first `n` randomised ones; writes json_path."""
    from robdvt.planning.workflow import PlanRequest, run_planning

    directory = Path(tempfile.mkdtemp(prefix="robdvt-bench-plan-")) if keep is None else keep
    directory.mkdir(parents=True, exist_ok=True)
    phantoms = [("default", DEFAULT_PHANTOM)] if default else []
    drawn, _ = bench_phantoms(STREAMS["plan"], n)
    for index, phantom in enumerate(drawn):
        path = directory / f"random_{index:02d}.yaml"
        path.write_text(phantom.yaml())
        phantoms.append((f"random_{index:02d}", path))
    rows = []
    try:
        for name, phantom in phantoms:
            metrics = run_planning(PlanRequest(phantom=phantom, out=directory / name,
                                               evaluate=True), say=lambda *a: None)
            rows.append(phantom_row(name, metrics))
            row = rows[-1]
            say(f"bench plan: {name}: {row['outcome']}, deviation coarse "
                f"{row['deviation_coarse_mean_mm']} / fine {row['deviation_fine_mean_mm']} mm "
                f"mean, fine max {row['deviation_fine_max_mm']} mm, path to vein "
                f"{row['path_to_vein_fine_max_mm']} mm, {row['planning_sweeps']} planning "
                f"sweep(s), {row['wall_s']:.0f} s, "
                f"{row['late_ticks']} late ticks"
                + ("" if row["meets_targets"] else f"; MISSED {row['missed_targets']}"))
            _write(json_path, n, default, rows)
    finally:
        if keep is None:
            shutil.rmtree(directory, ignore_errors=True)
    return _write(json_path, n, default, rows)


def _write(json_path: Path, n: int, default: bool, rows: list[dict]) -> dict:
    result = {
        "phantoms": {"default": default, "randomised": n,
                     "stream": f"SeedSequence([{STREAMS['plan']}, k]), bench/phantoms.py"},
        "targets_mm": {".".join(key): bound for key, bound in TARGETS.items()},
        "completed": sum(row["outcome"] == "completed" for row in rows),
        "meet_targets": sum(row["meets_targets"] for row in rows),
        "rows": rows,
    }
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(result, indent=2) + "\n")
    return result
