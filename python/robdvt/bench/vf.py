"""`robdvt bench vf`: the paper's pHRI experiment (Sec. V-C, Figs. 9–10, Table I) in simulation.

Each run is a real controller process (--fast, the realistic default plant of the phantom spec)
commanded over LCM in a private network namespace: the oracle path, LAND at the scenario's start,
INTERACT, and the simulated clinician of scenarios/paper-phri.yaml (robdvt.sim.operator) on the
handle and the pedal, in lockstep with the controller (a wrench answer every 5 ms of robot time),
then RETRACT. By default: the proposed, constrained and fundamental (k = 0.005) force laws, each
with both tracking laws (config contact.tracking_law: paper, Eq. 3–5 alone, and feed_forward, ḟ_d
fed forward; --tracking-laws), the expert clinician (--styles expert,novice,hurried: the
scenario's hand in each style, robdvt.sim.operator.styled), on the default phantom (or the
--phantom specs) and 3 randomised phantoms (robdvt.sim.randomize, seeds disjoint from the vein
UNet's training phantoms; --random-phantoms N, 0 by default when --phantom is given), 3
clinician seeds each.

Metrics, from the controller's per-tick trace while INTERACT holds the probe:
    moving       ticks with the pedal released (phase guiding) in which s moved: the clinician
                 pushing the probe along the path (Fig. 9's grey areas). |e_f| = |f − f_d| mean,
                 standard deviation and max (N), and the probe's speed max (mm/s, its true
                 linear speed, bumps and turns of the path included).
    compressing  ticks with the pedal held (phase pressing): the compression–release cycles
                 (Fig. 10's red and green areas). |e_f| mean, std, max (N); the probe's distance
                 from the path across its axis, mean and std (mm); the largest angle between the
                 probe and the path's orientation (deg).
    overshoot    the clinician's dwells after a lift (pedal held, f_d at rest): the most the
                 tissue force fell below f_d, max(f_d − f) (N, "at release"); after a press the
                 most it rose above, max(f − f_d).
OUT: controllers.KEY.{moving, compressing, overshoot} over all of KEY's runs (samples pooled;
KEY = "controller/tracking_law/style"), controllers.KEY.by_phantom.LABEL likewise per phantom
with the spread of its seeds' means, and runs[] with each run's own figures and outcome. --plot DIR: Fig. 9- and Fig. 10-like pictures of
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
from robdvt.bench.controllers import contact_law_config
from robdvt.path.deviation import path_deviation
from robdvt.runtime import phases
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, REPO_ROOT, ControllerProcess
from robdvt.runtime.lcm_client import ControllerClient, PathRefused, WorkflowFailure
from robdvt.runtime.machine import cpu_model_name
from robdvt.runtime.netns import enter_network
from robdvt.runtime.trace import load_trace, stack
from robdvt.sim.operator import (
    STYLES,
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
TRACKING_LAWS = ("paper", "feed_forward")
DEFAULT_TRACKING_LAW = "paper"  # config/controller.yaml's contact.tracking_law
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


def run_key(record: dict) -> str:
    return f"{record['controller']}/{record['tracking_law']}/{record['style']}"


def _summary(values: np.ndarray) -> dict:
    return {"mean": float(values.mean()), "std": float(values.std()), "max": float(values.max())}


def _after(operator: dict, t: np.ndarray, phase: str) -> np.ndarray:
    """Per tick of `t`: the clinician is still, its last action before that a `phase`."""
    op_t = np.asarray(operator["t"], dtype=float)
    if op_t.size == 0:
        return np.zeros(t.shape, dtype=bool)
    op_phase = np.asarray(operator["phase"])
    last, acting = "", []
    for p in op_phase:
        last = last if p == "still" else p
        acting.append(last)
    index = np.searchsorted(op_t, t, side="right") - 1
    valid = index >= 0
    still = np.zeros(t.shape, dtype=bool)
    previous = np.zeros(t.shape, dtype=bool)
    still[valid] = op_phase[index[valid]] == "still"
    previous[valid] = np.asarray(acting)[index[valid]] == phase
    return valid & still & previous


def vf_samples(trace: dict, model: _core.PathModel,
               operator: dict | None = None) -> dict[str, np.ndarray]:
    """Per-tick arrays of the moving and compressing samples, and (with the clinician's log
    `operator`) the overshoots after its lifts and presses (module docstring)."""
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
    if operator is None:
        below, after_lift = np.zeros(0), np.zeros(0, dtype=bool)
        after_press = after_lift
    else:
        below = trace["f_d"] - trace["f"]
        after_lift = compressing & _after(operator, trace["t"], "release")
        after_press = compressing & _after(operator, trace["t"], "compression")
    return {"moving_error": np.abs(trace["e_f"][moving]), "moving_speed": speed,
            "compressing_error": np.abs(trace["e_f"][compressing]),
            "compressing_deviation": deviation, "compressing_angle": angle,
            "release_overshoot": below[after_lift], "press_overshoot": -below[after_press]}


def vf_metrics(samples: dict[str, np.ndarray]) -> dict:
    """The OUT figures of pooled samples: moving.* and compressing.* (None where no sample)."""
    result: dict = {"moving": None, "compressing": None, "overshoot": None}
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
    release, press = samples.get("release_overshoot"), samples.get("press_overshoot")
    if release is not None and release.size and press is not None and press.size:
        result["overshoot"] = {"release_n": max(0.0, float(release.max())),
                               "press_n": max(0.0, float(press.max()))}
    return result


def run_vf(phantom: BenchPhantom, model: _core.PathModel, scenario: Scenario, controller: str,
           seed: int, out: Path, tracking_law: str = DEFAULT_TRACKING_LAW) -> tuple[dict, dict]:
    """One run (the scenario in its own style); returns (its record for OUT, the series for
    plots)."""
    out.mkdir(parents=True, exist_ok=True)
    trace_path = out / "trace.csv"
    outcome, failure = "completed", None
    started = time.monotonic()
    with ControllerProcess(phantom.path, fast=True, trace=trace_path, sensors=False,
                           config=contact_law_config("tracking_law", tracking_law,
                                                     DEFAULT_TRACKING_LAW, out)) as process:
        client = ControllerClient()
        client.wait_for_controller(timeout=30.0)
        node = OperatorNode(client.lcm, Clinician(scenario, model, seed))
        try:
            phases.path(client, model)
            phases.press(client, scenario.start_s, scenario.start_force, controller)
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
    operator = phase_log_json(node)
    (out / "clinician.json").write_text(json.dumps(operator) + "\n")
    samples = vf_samples(trace, model, operator)
    record = {"controller": controller, "tracking_law": tracking_law, "style": scenario.style,
              "phantom": phantom.label, "seed": seed, "outcome": outcome,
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
              "operator": operator}
    return record, {**series, "samples": samples}


def pooled(series: list[dict]) -> dict[str, np.ndarray]:
    keys = series[0]["samples"].keys()
    return {key: np.concatenate([s["samples"][key] for s in series]) for key in keys}


def seed_spread(records: list[dict], section: str, key: str) -> list[float] | None:
    values = [r[section][key] for r in records if r[section] is not None]
    return [min(values), max(values)] if values else None


def aggregate(records: list[dict], series: list[dict]) -> dict:
    """controllers.KEY (run_key): pooled over all its runs, and by phantom with the seeds'
    spread."""
    result: dict = {}
    for key in dict.fromkeys(run_key(r) for r in records):
        mine = [i for i, r in enumerate(records) if run_key(r) == key]
        entry = vf_metrics(pooled([series[i] for i in mine]))
        first = records[mine[0]]
        entry.update(controller=first["controller"], tracking_law=first["tracking_law"],
                     style=first["style"])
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
        result[key] = entry
    return result


# The targets (proposed law, expert clinician, all phantoms pooled); the novice within 2×.
TARGETS = {"moving_force_error_mean_n": 0.05, "moving_force_error_std_n": 0.05,
           "moving_force_error_max_n": 0.3, "compressing_force_error_mean_n": 0.15,
           "compressing_force_error_std_n": 0.10, "compressing_force_error_max_n": 0.5,
           "deviation_mean_mm": 0.2, "deviation_std_mm": 0.2, "release_overshoot_n": 0.2}
NOVICE_FACTOR = 2.0


def figures(entry: dict) -> dict[str, float | None]:
    """TARGETS' figures of one aggregate entry (None where it has no sample)."""
    moving, compressing, overshoot = entry["moving"], entry["compressing"], entry["overshoot"]
    out: dict[str, float | None] = dict.fromkeys(TARGETS)
    if moving is not None:
        for k in ("mean", "std", "max"):
            out[f"moving_force_error_{k}_n"] = moving[f"force_error_{k}_n"]
    if compressing is not None:
        for k in ("mean", "std", "max"):
            out[f"compressing_force_error_{k}_n"] = compressing[f"force_error_{k}_n"]
        out["deviation_mean_mm"] = compressing["deviation_mean_mm"]
        out["deviation_std_mm"] = compressing["deviation_std_mm"]
    if overshoot is not None:
        out["release_overshoot_n"] = overshoot["release_n"]
    return out


def targets(result: dict) -> dict:
    """Per tracking law: the proposed law with the expert clinician (all phantoms pooled) against
    TARGETS, the novice against NOVICE_FACTOR × TARGETS, and the expert on the default phantom
    at or below the paper's Table I."""
    out: dict = {}
    controllers = result["controllers"]
    for law in TRACKING_LAWS:
        for style, factor in (("expert", 1.0), ("novice", NOVICE_FACTOR)):
            entry = controllers.get(f"proposed/{law}/{style}")
            if entry is None:
                continue
            out[f"{law}/{style}"] = {
                name: None if value is None else value <= factor * TARGETS[name]
                for name, value in figures(entry).items()}
        default = controllers.get(f"proposed/{law}/expert", {}).get("by_phantom", {}).get("default")
        if not default or default["moving"] is None or default["compressing"] is None:
            continue
        paper = PAPER["proposed"]
        moving, compressing = default["moving"], default["compressing"]
        out[f"{law}/expert/paper"] = {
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
    return out


def _mean_std(section: dict | None, digits: int) -> str:
    if section is None:
        return "–"
    return f"{section['force_error_mean_n']:.{digits}f} ± {section['force_error_std_n']:.{digits}f}"


def readme_table(result: dict) -> str:
    """Markdown: per controller the paper's Table I row, then ours per tracking law and clinician
    style, on the default phantom and on all phantoms."""
    lines = [("| controller | tracking law, clinician | where | moving \\|e_f\\| (N) | moving max "
              "(N) | compressing \\|e_f\\| (N) | compressing max (N) | deviation compressing "
              "(mm) | overshoot at release (N) | orientation max (°) | probe speed max moving "
              "(mm/s) |"), "|---|---|---|---|---|---|---|---|---|---|---|"]
    entries = result["controllers"]
    for name in dict.fromkeys(entry["controller"] for entry in entries.values()):
        paper = PAPER.get(name)
        if paper:
            deviation = paper.get("deviation_mm")
            lines.append(f"| {name} | – | paper, real phantom | {paper['moving'][0]:.3f} ± "
                         f"{paper['moving'][1]:.3f} | – | {paper['compressing'][0]:.2f} ± "
                         f"{paper['compressing'][1]:.2f} | {paper['compressing_max']:.2f} | "
                         + (f"{deviation[0]:.2f} ± {deviation[1]:.2f}" if deviation else "–")
                         + " | – | – | – |")
        for entry in (e for e in entries.values() if e["controller"] == name):
            rows = [("default phantom", entry["by_phantom"].get("default")),
                    (f"all {len(entry['by_phantom'])} phantoms", entry)]
            for label, section in rows:
                if section is None:
                    continue
                moving, compressing = section["moving"], section["compressing"]
                overshoot = section.get("overshoot")
                cells = [_mean_std(moving, 3),
                         "–" if moving is None else f"{moving['force_error_max_n']:.2f}",
                         _mean_std(compressing, 2)]
                if compressing is None:
                    cells += ["–", "–"]
                else:
                    cells += [f"{compressing['force_error_max_n']:.2f}",
                              (f"{compressing['deviation_mean_mm']:.2f} ± "
                               f"{compressing['deviation_std_mm']:.2f}")]
                cells.append("–" if overshoot is None else f"{overshoot['release_n']:.2f}")
                cells.append("–" if compressing is None
                             else f"{compressing['orientation_deviation_max_deg']:.2f}")
                cells.append("–" if moving is None else f"{moving['speed_max_mm_s']:.1f}")
                lines.append(f"| {name} | {entry['tracking_law']}, {entry['style']} | {label} | "
                             + " | ".join(cells) + " |")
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
              scenario_path: Path, plot: Path | None, scratch: Path,
              tracking_laws: list[str] | None = None, styles: list[str] | None = None) -> dict:
    """The runs on `phantoms` (default: the default phantom) and `random_phantoms` randomised
    ones around the default phantom, per controller, tracking law and clinician style (default:
    both laws, the scenario's own style)."""
    scenario = load_scenario(scenario_path)
    tracking_laws = tracking_laws or list(TRACKING_LAWS)
    styles = styles or [scenario.style]
    load_before = os.getloadavg()
    bench_phantoms = [BenchPhantom("default" if p.resolve() == DEFAULT_PHANTOM.resolve() else p.stem, p)
                      for p in phantoms or [DEFAULT_PHANTOM]]
    if random_phantoms:
        bench_phantoms += random_bench_phantoms(random_phantoms, scratch / "phantoms")
    models = {p.label: oracle_path_model(p.path) for p in bench_phantoms}
    grid = [(c, law, style, p, k) for c in controllers for law in tracking_laws for style in styles
            for p in bench_phantoms for k in range(seeds)]
    records, series = [], []
    for controller, law, style, phantom, seed in tqdm(grid, desc="bench vf", unit="run"):
        record, run_series = run_vf(phantom, models[phantom.label], scenario.with_style(style),
                                    controller, seed,
                                    scratch / f"{controller}_{law}_{style}_{phantom.label}_{seed}",
                                    tracking_law=law)
        records.append(record)
        series.append(run_series)
    result = {
        "cpu_model": cpu_model_name(), "load_average_before": list(load_before),
        "load_average_after": list(os.getloadavg()), "scenario": str(scenario_path),
        "phantoms": {p.label: str(p.path) for p in bench_phantoms}, "seeds": seeds,
        "tracking_laws": tracking_laws, "styles": styles, "targets_wanted": TARGETS,
        "controllers": aggregate(records, series), "paper": PAPER, "runs": records,
    }
    result["targets"] = targets(result)
    if plot is not None:
        first = {f"{r['controller']} {r['tracking_law']}": s
                 for r, s in zip(records, series, strict=True)
                 if r["phantom"] == bench_phantoms[0].label and r["seed"] == 0
                 and r["style"] == styles[0]}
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
    laws = [law.strip() for law in args.tracking_laws.split(",") if law.strip()]
    for law in laws:
        if law not in TRACKING_LAWS:
            raise ValueError(f"--tracking-laws: unknown law {law!r} (expected some of "
                             f"{', '.join(TRACKING_LAWS)})")
    styles = [style.strip() for style in args.styles.split(",") if style.strip()] \
        if args.styles else None
    for style in styles or []:
        if style not in STYLES:
            raise ValueError(f"--styles: unknown style {style!r} (expected some of "
                             f"{', '.join(STYLES)})")
    load_scenario(args.scenario)
    enter_network(owns_run=True)
    with tempfile.TemporaryDirectory() as scratch:
        result = run_bench(args.phantom or [], random_phantoms, controllers, args.seeds,
                           args.scenario, args.plot, args.keep or Path(scratch), laws, styles)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    args.json.write_text(json.dumps(result, indent=2) + "\n")
    print(json.dumps(result["targets"], indent=2))
    print(readme_table(result))
    failed = [r for r in result["runs"] if r["outcome"] != "completed"]
    for record in failed:
        print(f"bench vf: {run_key(record)} {record['phantom']} seed {record['seed']}: "
              f"{record['outcome']}: {record['fault']}")
    return 0
