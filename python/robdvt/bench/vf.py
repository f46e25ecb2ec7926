"""`robdvt bench vf`: the paper's pHRI experiment (Sec. V-C, Figs. 9–10, Table I) in simulation.

Each run is a real controller process (--fast, the realistic default plant of the phantom spec)
commanded over LCM in a private network namespace: the oracle path, LAND at the scenario's start,
INTERACT, and the simulated clinician of scenarios/paper-phri.yaml (robdvt.sim.operator) on the
handle and the pedal, in lockstep with the controller (a wrench answer every 5 ms of robot time),
then RETRACT. By default: the proposed, constrained and fundamental (k = 0.005) force laws, on the
default phantom (or the --phantom specs) and 3 randomised phantoms (robdvt.sim.randomize, seeds
disjoint from the vein UNet's training phantoms; --random-phantoms N, 0 by default when --phantom
is given), 3 clinician seeds each.

Metrics, from the controller's per-tick trace while INTERACT holds the probe:
    moving       ticks with the pedal released (phase guiding) in which s moved: the clinician
                 pushing the probe along the path (Fig. 9's grey areas). |e_f| = |f − f_d| mean,
                 standard deviation and max (N), and the probe's speed max (mm/s, its true
                 linear speed, bumps and turns of the path included).
    compressing  ticks with the pedal held (phase pressing): the compression–release cycles
                 (Fig. 10's red and green areas). |e_f| mean, std, max (N); the probe's distance
                 from the path across its axis, mean and std (mm); the largest angle between the
                 probe and the path's orientation (deg).
OUT: controllers.NAME.{moving, compressing} over all of NAME's runs (samples pooled),
controllers.NAME.by_phantom.LABEL likewise per phantom with the spread of its seeds' means, and
runs[] with each run's own figures and outcome. --plot DIR: Fig. 9- and Fig. 10-like pictures of
the default phantom's first seed, per controller.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm import tqdm

from robdvt import _core
from robdvt.bench import phantoms as draws
from robdvt.path.deviation import path_deviation
from robdvt.runtime import phases
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, REPO_ROOT, ControllerProcess
from robdvt.runtime.lcm_client import ControllerClient, PathRefused, WorkflowFailure
from robdvt.runtime.machine import cpu_model_name
from robdvt.runtime.netns import enter_network
from robdvt.runtime.trace import load_trace, stack
from robdvt.sim.operator import (
    Clinician,
    ClinicianStuck,
    Compress,
    Move,
    Scenario,
    load_scenario,
)
from robdvt.sim.operator_lcm import OperatorNode, phase_log_json
from robdvt.sim.oracle import oracle_path_model

CONTROLLERS = ("proposed", "constrained", "fundamental")
DEFAULT_SCENARIO = REPO_ROOT / "scenarios" / "paper-phri.yaml"
URDF = REPO_ROOT / "models" / "panda" / "panda.urdf"
RANDOM_PHANTOMS = 3
SEEDS = 3
RUN_TIMEOUT = 900.0        # s of wall clock for one run's scenario

# The paper's Table I (mean ± std of |e_f|, N), its max errors and deviation (Sec. V-C).
PAPER = {
    "proposed": {"moving": (0.099, 0.079), "compressing": (0.35, 0.20), "compressing_max": 1.05,
                 "deviation_mm": (0.41, 0.27)},
    "constrained": {"moving": (0.128, 0.111), "compressing": (0.52, 0.28), "compressing_max": 1.62},
    "fundamental": {"moving": (0.435, 0.269), "compressing": (1.01, 0.68), "compressing_max": 2.33},
}


@dataclass(frozen=True)
class BenchPhantom:
    label: str       # "default" or the random phantom's name
    path: Path       # its spec file


def random_bench_phantoms(count: int, out: Path) -> list[BenchPhantom]:
    """`count` randomised phantoms of the vf stream (bench/phantoms.py: unseen by the UNet, their
    oracle path reachable), specs written to `out`."""
    out.mkdir(parents=True, exist_ok=True)
    found = []
    for phantom in draws.bench_phantoms(draws.STREAMS["vf"], count)[0]:
        path = out / f"{phantom.name}.yaml"
        path.write_text(phantom.yaml())
        found.append(BenchPhantom(phantom.name, path))
    return found


def _summary(values: np.ndarray) -> dict:
    return {"mean": float(values.mean()), "std": float(values.std()), "max": float(values.max())}


def vf_samples(trace: dict, model: _core.PathModel) -> dict[str, np.ndarray]:
    """Per-tick arrays of the moving and compressing samples (module docstring)."""
    mode, phase = trace["mode"], trace["phase"]
    s = trace["s"]
    moved = np.concatenate([[False], np.diff(s) != 0.0])
    moving = (mode == "INTERACT") & (phase == "guiding") & moved
    compressing = (mode == "INTERACT") & (phase == "pressing")
    flipped = bool(trace["probe_flipped"].any())
    deviation, angle = path_deviation(stack(trace, "x", "y", "z")[compressing],
                                      stack(trace, "qw", "qx", "qy", "qz")[compressing], model,
                                      flipped)
    speed = np.linalg.norm(stack(trace, "vx", "vy", "vz")[moving], axis=1)
    return {"moving_error": np.abs(trace["e_f"][moving]), "moving_speed": speed,
            "compressing_error": np.abs(trace["e_f"][compressing]),
            "compressing_deviation": deviation, "compressing_angle": angle}


def vf_metrics(samples: dict[str, np.ndarray]) -> dict:
    """The OUT figures of pooled samples: moving.* and compressing.* (None where no sample)."""
    result: dict = {"moving": None, "compressing": None}
    if samples["moving_error"].size:
        error = _summary(samples["moving_error"])
        result["moving"] = {"force_error_mean_n": error["mean"], "force_error_std_n": error["std"],
                            "force_error_max_n": error["max"],
                            "speed_max_mm_s": float(samples["moving_speed"].max() * 1e3),
                            "samples": int(samples["moving_error"].size)}
    if samples["compressing_error"].size:
        error = _summary(samples["compressing_error"])
        result["compressing"] = {
            "force_error_mean_n": error["mean"], "force_error_std_n": error["std"],
            "force_error_max_n": error["max"],
            "deviation_mean_mm": float(samples["compressing_deviation"].mean() * 1e3),
            "deviation_std_mm": float(samples["compressing_deviation"].std() * 1e3),
            "orientation_deviation_max_deg": float(samples["compressing_angle"].max()),
            "samples": int(samples["compressing_error"].size)}
    return result


def run_vf(phantom: BenchPhantom, model: _core.PathModel, scenario: Scenario, controller: str,
           seed: int, out: Path, config: Path | None = None) -> tuple[dict, dict]:
    """One run; returns (its record for OUT, the series for plots)."""
    out.mkdir(parents=True, exist_ok=True)
    trace_path = out / "trace.csv"
    outcome, failure = "completed", None
    started = time.monotonic()
    with ControllerProcess(phantom.path, fast=True, trace=trace_path, sensors=False,
                           config=config) as process:
        client = ControllerClient()
        client.wait_for_controller(timeout=30.0)
        node = OperatorNode(client.lcm, Clinician(scenario, model, seed))
        try:
            phases.path(client, model)
            phases.tare(client)  # the F/T zeroed in free space, as the exam does
            phases.land(client, scenario.start_s, scenario.start_force, controller)
            phases.interact(client, scenario.start_s, scenario.start_force,
                            until=lambda c: node.finished, timeout=RUN_TIMEOUT)
        except PathRefused as refused:
            outcome, failure = "refused", refused
        except WorkflowFailure as error:
            outcome, failure = "faulted", error
        except ClinicianStuck as stuck:
            outcome, failure = "stuck", stuck
        finally:
            if node.active:
                node.release()
            node.close()
        if outcome != "refused" and (retract_failure := phases.retract(client)) is not None:
            outcome, failure = "faulted", failure or retract_failure
        summary = process.stop()
    trace = load_trace(trace_path)
    samples = vf_samples(trace, model)
    record = {"controller": controller, "phantom": phantom.label, "seed": seed, "outcome": outcome,
              "fault": None if failure is None else str(failure),
              **vf_metrics(samples),
              "scenario_s": float(node.log[-1][0] - node.log[0][0]) if node.log else 0.0,
              "wall_s": time.monotonic() - started,
              "controller_summary": {k: summary[k] for k in ("realtime_factor", "tick_compute_us",
                                                            "operator_wrenches",
                                                            "dropped_operator_wrenches")}}
    series = {"trace": {key: trace[key] for key in ("t", "mode", "phase", "s", "f", "f_d")},
              "deviation": path_deviation(stack(trace, "x", "y", "z"),
                                          stack(trace, "qw", "qx", "qy", "qz"), model,
                                          bool(trace["probe_flipped"].any())),
              "operator": phase_log_json(node)}
    return record, {**series, "samples": samples}


def pooled(series: list[dict]) -> dict[str, np.ndarray]:
    keys = series[0]["samples"].keys()
    return {key: np.concatenate([s["samples"][key] for s in series]) for key in keys}


def seed_spread(records: list[dict], section: str, key: str) -> list[float] | None:
    values = [r[section][key] for r in records if r[section] is not None]
    return [min(values), max(values)] if values else None


def aggregate(records: list[dict], series: list[dict]) -> dict:
    """controllers.NAME: pooled over all its runs, and by phantom with the seeds' spread."""
    result: dict = {}
    for controller in dict.fromkeys(r["controller"] for r in records):
        mine = [i for i, r in enumerate(records) if r["controller"] == controller]
        entry = vf_metrics(pooled([series[i] for i in mine]))
        entry["runs"] = len(mine)
        entry["completed_runs"] = sum(records[i]["outcome"] == "completed" for i in mine)
        entry["by_phantom"] = {}
        for label in dict.fromkeys(records[i]["phantom"] for i in mine):
            here = [i for i in mine if records[i]["phantom"] == label]
            by = vf_metrics(pooled([series[i] for i in here]))
            by["seed_spread"] = {
                "moving_force_error_mean_n": seed_spread([records[i] for i in here], "moving",
                                                         "force_error_mean_n"),
                "compressing_force_error_mean_n": seed_spread([records[i] for i in here],
                                                              "compressing", "force_error_mean_n"),
                "compressing_deviation_mean_mm": seed_spread([records[i] for i in here],
                                                             "compressing", "deviation_mean_mm")}
            entry["by_phantom"][label] = by
        result[controller] = entry
    return result


def targets(result: dict) -> dict:
    """The issue's targets: the proposed controller at or below the paper's Table I figures on
    the default phantom."""
    default = result["controllers"].get("proposed", {}).get("by_phantom", {}).get("default")
    if not default or default["moving"] is None or default["compressing"] is None:
        return {}
    paper = PAPER["proposed"]
    moving, compressing = default["moving"], default["compressing"]
    return {
        "moving_force_error_mean_le_paper": moving["force_error_mean_n"] <= paper["moving"][0],
        "moving_force_error_std_le_paper": moving["force_error_std_n"] <= paper["moving"][1],
        "compressing_force_error_mean_le_paper":
            compressing["force_error_mean_n"] <= paper["compressing"][0],
        "compressing_force_error_std_le_paper":
            compressing["force_error_std_n"] <= paper["compressing"][1],
        "compressing_force_error_max_le_paper":
            compressing["force_error_max_n"] <= paper["compressing_max"],
        "deviation_mean_le_paper": compressing["deviation_mean_mm"] <= paper["deviation_mm"][0],
        "deviation_std_le_paper": compressing["deviation_std_mm"] <= paper["deviation_mm"][1],
    }


def _mean_std(section: dict | None, digits: int) -> str:
    if section is None:
        return "–"
    return f"{section['force_error_mean_n']:.{digits}f} ± {section['force_error_std_n']:.{digits}f}"


def readme_table(result: dict) -> str:
    """Markdown: the paper's Table I row, then ours on the default phantom and on all phantoms."""
    lines = [("| controller | where | moving \\|e_f\\| (N) | compressing \\|e_f\\| (N) | compressing "
             "max (N) | deviation compressing (mm) | orientation max (°) | probe speed max "
             "moving (mm/s) |"), "|---|---|---|---|---|---|---|---|"]
    for name, entry in result["controllers"].items():
        paper = PAPER.get(name)
        if paper:
            deviation = paper.get("deviation_mm")
            lines.append(f"| {name} | paper, real phantom | {paper['moving'][0]:.3f} ± "
                         f"{paper['moving'][1]:.3f} | {paper['compressing'][0]:.2f} ± "
                         f"{paper['compressing'][1]:.2f} | {paper['compressing_max']:.2f} | "
                         + (f"{deviation[0]:.2f} ± {deviation[1]:.2f}" if deviation else "–")
                         + " | – | – |")
        rows = [("default phantom", entry["by_phantom"].get("default")),
                (f"all {len(entry['by_phantom'])} phantoms", entry)]
        for label, section in rows:
            if section is None:
                continue
            moving, compressing = section["moving"], section["compressing"]
            cells = [_mean_std(moving, 3), _mean_std(compressing, 2)]
            if compressing is None:
                cells += ["–", "–", "–"]
            else:
                cells += [f"{compressing['force_error_max_n']:.2f}",
                          (f"{compressing['deviation_mean_mm']:.2f} ± "
                          f"{compressing['deviation_std_mm']:.2f}"),
                          f"{compressing['orientation_deviation_max_deg']:.2f}"]
            cells.append("–" if moving is None else f"{moving['speed_max_mm_s']:.1f}")
            lines.append(f"| {name} | {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _shade(axis, t: np.ndarray, mask: np.ndarray, colour: str, label: str | None) -> None:
    axis.fill_between(t, 0, 1, where=mask, color=colour, alpha=0.18, lw=0,
                      transform=axis.get_xaxis_transform(), label=label)


def plot_runs(series_by_controller: dict[str, dict], scenario: Scenario, out: Path) -> list[Path]:
    """vf_moving.png (Fig. 9: the move steps) and vf_compression.png (Fig. 10: the compression
    sites): per controller, desired and measured force with the clinician's moving (grey),
    compression (red) and release (green) phases shaded, and the probe's deviation below."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    written = []
    parts = (("vf_moving.png", Move, "moving between sections (Fig. 9)"),
             ("vf_compression.png", Compress, "compression–release at three sites (Fig. 10)"))
    for name, kind, title in parts:
        steps = [i for i, step in enumerate(scenario.steps) if isinstance(step, kind)]
        controllers = list(series_by_controller)
        figure, axes = plt.subplots(2 * len(controllers), 1, figsize=(11, 3.2 * len(controllers)),
                                    sharex=True, gridspec_kw={"height_ratios": [2, 1] * len(controllers)})
        for row, controller in enumerate(controllers):
            series = series_by_controller[controller]
            operator = series["operator"]
            op_t = np.asarray(operator["t"])
            op_step = np.asarray(operator["step"])
            inside = np.isin(op_step, steps)
            if not inside.any():
                continue
            t0, t1 = op_t[inside][0], op_t[inside][-1]
            trace = series["trace"]
            window = (trace["t"] >= t0) & (trace["t"] <= t1)
            t = trace["t"][window] - t0
            force_axis, deviation_axis = axes[2 * row], axes[2 * row + 1]
            force_axis.plot(t, trace["f_d"][window], "r", lw=1.0, label="desired f_d")
            force_axis.plot(t, trace["f"][window], "b", lw=0.7, label="measured f")
            op_window = (op_t >= t0) & (op_t <= t1)
            op_phase = np.asarray(operator["phase"])[op_window]
            op_time = op_t[op_window] - t0
            for axis in (force_axis, deviation_axis):
                for phase, colour in (("moving", "0.5"), ("compression", "red"), ("release", "green")):
                    _shade(axis, op_time, op_phase == phase, colour,
                           phase if axis is force_axis else None)
            force_axis.set_ylabel(f"{controller}\nforce (N)")
            force_axis.legend(loc="upper right", fontsize=7, ncol=5)
            deviation, angle = series["deviation"]
            deviation_axis.plot(t, deviation[window] * 1e3, "k", lw=0.8, label="position (mm)")
            deviation_axis.plot(t, angle[window], "C1", lw=0.8, label="orientation (°)")
            deviation_axis.set_ylabel("off the path")
            deviation_axis.legend(loc="upper right", fontsize=7, ncol=2)
        axes[-1].set_xlabel("time (s)")
        figure.suptitle(f"INTERACT on the default phantom: {title}")
        figure.tight_layout()
        target = out / name
        figure.savefig(target, dpi=100)
        plt.close(figure)
        written.append(target)
    return written


def run_bench(phantoms: list[Path], random_phantoms: int, controllers: list[str], seeds: int,
              scenario_path: Path, plot: Path | None, scratch: Path) -> dict:
    """The runs on `phantoms` (default: the default phantom) and `random_phantoms` randomised
    ones around the default phantom."""
    scenario = load_scenario(scenario_path)
    load_before = os.getloadavg()
    bench_phantoms = [BenchPhantom("default" if p.resolve() == DEFAULT_PHANTOM.resolve() else p.stem, p)
                      for p in phantoms or [DEFAULT_PHANTOM]]
    if random_phantoms:
        bench_phantoms += random_bench_phantoms(random_phantoms, scratch / "phantoms")
    models = {p.label: oracle_path_model(p.path) for p in bench_phantoms}
    grid = [(c, p, k) for c in controllers for p in bench_phantoms for k in range(seeds)]
    records, series = [], []
    for controller, phantom, seed in tqdm(grid, desc="bench vf", unit="run"):
        record, run_series = run_vf(phantom, models[phantom.label], scenario, controller, seed,
                                    scratch / f"{controller}_{phantom.label}_{seed}")
        records.append(record)
        series.append(run_series)
    result = {
        "cpu_model": cpu_model_name(), "load_average_before": list(load_before),
        "load_average_after": list(os.getloadavg()), "scenario": str(scenario_path),
        "phantoms": {p.label: str(p.path) for p in bench_phantoms}, "seeds": seeds,
        "controllers": aggregate(records, series), "paper": PAPER, "runs": records,
    }
    result["targets"] = targets(result)
    if plot is not None:
        first = {r["controller"]: s for r, s in zip(records, series, strict=True)
                 if r["phantom"] == bench_phantoms[0].label and r["seed"] == 0}
        plot_runs(first, scenario, plot)
    return result


def run_command(args: argparse.Namespace) -> int:
    """The command line's entry (robdvt.bench.commands registers the arguments)."""
    controllers = [c.strip() for c in args.controllers.split(",") if c.strip()]
    for controller in controllers:
        if controller not in _core.FORCE_CONTROLLERS:
            raise ValueError(f"--controllers: unknown controller {controller!r} "
                             f"(expected some of {', '.join(_core.FORCE_CONTROLLERS)})")
    random_phantoms = (args.random_phantoms if args.random_phantoms is not None
                       else 0 if args.phantom else RANDOM_PHANTOMS)
    load_scenario(args.scenario)
    enter_network(owns_run=True)
    with tempfile.TemporaryDirectory() as scratch:
        result = run_bench(args.phantom or [], random_phantoms, controllers, args.seeds,
                           args.scenario, args.plot, Path(scratch))
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result["targets"], indent=2))
    print(readme_table(result))
    failed = [r for r in result["runs"] if r["outcome"] != "completed"]
    for record in failed:
        print(f"bench vf: {record['controller']} {record['phantom']} seed {record['seed']}: "
              f"{record['outcome']}: {record['fault']}")
    return 0
