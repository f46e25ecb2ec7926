"""`robdvt bench controllers`: the paper's controller comparison (Sec. V-A, Fig. 6–7) on the
default phantom and on randomised phantoms, each with repeated sensor seeds, with confidence
intervals. This module is the benchmark (its runs, the run of one, the statistics, tables and
plots); the command is its Ray study (robdvt.study: benchmarks.py "controllers", one task per run,
each in its own process and network namespace; the study directory resumes an interrupted one).

The grid: CONTROLLERS × FORCES × SPEEDS on the default phantom and `--random` phantoms drawn by
robdvt.sim.randomize (stiffness curve, bumps, friction, payload error, anatomy) from the stream
bench/phantoms.py keeps for it (unseen by the UNet, reachable; skipped draws listed) — each run
with every one of `--seeds` sensor seeds: a variant of the
phantom file that differs only in sensors.noise_seed (the simulated robot's noise and F/T drift
stream; the patient is the same), written beside it, so a run's phantom file describes it
fully; plus TARGET_SEEDS seeds of the target cell (proposed, 6 N, 15 mm/s,
default phantom). Every run lands with the shipped config's landing law (contact.landing_law,
spring_lead); the proposed law also lands with the paper's (Eq. 4–5 alone) at every force at
LANDING_SPEED on every phantom and seed, and in the target cell's TARGET_SEEDS seeds, with a
copy of config/controller.yaml that differs only in that field. Each run is the real controller
process doing `robdvt sweep` (hover, tare, land, sweep, retract; run_sweep, --fast).

Reported per cell, over its runs (n = phantoms × seeds): the mean ± 95 % confidence interval
(Student t) of the run's mean and max |e_f| against the F/T force (what the controller saw) and
against the true tissue force (what the patient felt); for every baseline, the paired difference
to the proposed law (same phantom, seed and cell) with its 95 % CI and whether it is significant
after Holm's correction over all the comparisons of that metric; landing overshoot and settling
time per controller; the target cell's distribution over seeds; violins of the true error.
The landing laws are compared on the proposed law's runs they share (median and range of
settling, overshoot and max |e_f| per force), and the target cell's verdict is given for each.
A faulted run counts as a fault (listed), not as a number. A run whose commander fell silent
(the controller dropped this process's ownership or its watchdog fired: a Python process starved
for longer than the --fast loop's kFastCommanderGrace of 2 s wall clock) is run
again, up to RUN_ATTEMPTS times in all (run_with_retries, inside its task); every record keeps its
attempts and the summary counts the runs that needed more than one.
"""

from __future__ import annotations

import shutil
import tempfile
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import yaml

from robdvt import _core
from robdvt.bench import phantoms as draws
from robdvt.bench.stats import holm_significant, mean_ci, paired_p_value
from robdvt.exam.sweep import run_sweep
from robdvt.runtime.controller_process import DEFAULT_PHANTOM, REPO_ROOT
from robdvt.runtime.phases import SweepSettings
from robdvt.runtime.recovery import lapse_in_record
from robdvt.sim.oracle import oracle_path_model

CONTROLLERS = (
    ("proposed", "proposed", 0.0),
    ("constrained", "constrained", 0.0),
    ("impedance", "impedance", 0.0),
    ("fundamental k=0.005", "fundamental", 0.005),
    ("fundamental k=0.015", "fundamental", 0.015),
)
PROPOSED = CONTROLLERS[0][0]
FORCES = (3.0, 6.0, 12.0)            # N
SPEEDS = (0.005, 0.015, 0.030)       # m/s
NOISE_SEED_BASE = 70_000             # + sensor seed k: the variant's sensors.noise_seed (0 = none)
TARGET = (PROPOSED, 6.0, 0.015)      # the paper's real-robot figures: max |e_f| ≤ 0.6 N,
TARGET_SEEDS = 10                    # overshoot ≤ 0.5 N, settling ≤ 0.35 s
TARGET_LIMITS = {"force_error_max_n": 0.6, "overshoot_n": 0.5, "settling_time_s": 0.35}
CONFIG = REPO_ROOT / "config" / "controller.yaml"
LANDING_LAWS = ("spring_lead", "paper")   # the shipped config's first
DEFAULT_LANDING_LAW = LANDING_LAWS[0]
LANDING_SPEED = 0.015                # m/s: the cells in which the proposed law lands both ways
URDF = REPO_ROOT / "models" / "panda" / "panda.urdf"
RUN_ATTEMPTS = 3                     # a run whose commander lapsed is tried this often in all
VIOLIN_SAMPLES = 300                 # |true e_f| samples kept per run
METRICS = ("force_error_mean_n", "force_error_max_n", "true_force_error_mean_n",
           "true_force_error_max_n")
TRACKING_METRICS = ("along_path_error_mean_mm", "along_path_error_max_mm", "position_error_max_mm",
                    "orientation_error_max_deg")


@dataclass(frozen=True)
class Run:
    phantom: str          # name of the patient (the same for all its sensor seeds)
    phantom_path: str     # the noise variant (noise_variant)
    label: str            # controller as listed (CONTROLLERS)
    controller: str
    gain: float
    force: float
    speed: float
    seed: int             # sensor seed k: sensors.noise_seed = NOISE_SEED_BASE + k
    landing_law: str = DEFAULT_LANDING_LAW   # config contact.landing_law

    def key(self) -> str:
        law = "" if self.landing_law == DEFAULT_LANDING_LAW else f"_{self.landing_law}-landing"
        return (f"{self.phantom}/{self.label.replace(' ', '_').replace('=', '')}_"
                f"{self.force:g}N_{self.speed * 1e3:g}mms_seed{self.seed}{law}")


def landing_law_of(record: dict) -> str:
    return record["run"].get("landing_law", DEFAULT_LANDING_LAW)


# ------------------------------------------------------------------ phantoms


def bench_phantoms(work: Path, count: int) -> tuple[list[tuple[str, Path]], list[dict]]:
    """[(name, spec path)]: the default phantom and `count` randomised ones (bench/phantoms.py)
    written to WORK/phantoms; and the draws skipped (name, why)."""
    directory = work / "phantoms"
    directory.mkdir(parents=True, exist_ok=True)
    drawn, skipped = draws.bench_phantoms(draws.STREAMS["controllers"], count)
    paths = [("default", DEFAULT_PHANTOM)]
    for phantom in drawn:
        path = directory / f"{phantom.name}.yaml"
        path.write_text(phantom.yaml())
        paths.append((phantom.name, path))
    return paths, [{"draw": k, "why": why} for k, why in skipped.items()]


def noise_variant(phantom_path: Path, name: str, seed: int, directory: Path) -> Path:
    """DIRECTORY/NAME_noiseK.yaml: the phantom with sensors.noise_seed = NOISE_SEED_BASE + K and
    nothing else changed (checked by loading it back)."""
    spec = _core.load_phantom_spec(str(phantom_path))
    spec["sensors"]["noise_seed"] = NOISE_SEED_BASE + seed
    path = directory / f"{name}_noise{seed}.yaml"
    path.write_text(yaml.safe_dump(spec, sort_keys=False))
    if _core.load_phantom_spec(str(path)) != spec:
        raise RuntimeError(f"{path}: the noise variant of {phantom_path} does not load back as written")
    return path


def grid_runs(phantoms: list[tuple[str, Path]], seeds: int, directory: Path) -> list[Run]:
    """Every run of the grid, of the target cell and of the landing-law comparison, its phantom
    variants written to DIRECTORY."""
    directory.mkdir(parents=True, exist_ok=True)
    label, force, speed = TARGET
    target_seeds = max(seeds, TARGET_SEEDS)
    variants = {(name, seed): str(noise_variant(path, name, seed, directory))
                for name, path in phantoms
                for seed in range(target_seeds if name == "default" else seeds)}
    runs = [Run(name, variants[name, seed], label, controller, gain, force, speed, seed)
            for name, _ in phantoms
            for label, controller, gain in CONTROLLERS
            for force in FORCES for speed in SPEEDS
            for seed in range(seeds)]
    _, controller, gain = next(c for c in CONTROLLERS if c[0] == label)
    runs += [Run("default", variants["default", seed], label, controller, gain, force, speed, seed)
             for seed in range(seeds, target_seeds)]
    for law in LANDING_LAWS[1:]:
        runs += [Run(name, variants[name, seed], label, controller, gain, landing_force,
                     LANDING_SPEED, seed, law)
                 for name, _ in phantoms for landing_force in FORCES
                 for seed in range(target_seeds if name == "default" and landing_force == force
                                   else seeds)]
    # Phantom by phantom (the default first): a benchmark cut short has whole phantoms.
    order = {name: k for k, (name, _) in enumerate(phantoms)}
    return sorted(runs, key=lambda run: order[run.phantom])


# ------------------------------------------------------------------ running


def commander_lapsed(record: dict) -> bool:
    """The run failed because the controller dropped its commander for silence
    (runtime/recovery.py's rule on its failure record)."""
    return record["outcome"] != "completed" and lapse_in_record(record.get("fault"))


def run_with_retries(run: Run) -> dict:
    """The run's metrics (attempt_run), tried again while its commander lapsed, RUN_ATTEMPTS
    times in all; the record keeps its attempts and the messages of the lapses it was tried
    again after."""
    record, attempts, lapses = attempt_run(run), 1, []
    while commander_lapsed(record) and attempts < RUN_ATTEMPTS:
        lapses.append(record["fault"]["message"])
        record, attempts = attempt_run(run), attempts + 1
    return {**record, "attempts": attempts, "lapses": lapses}


def contact_law_config(field: str, law: str, shipped: str, directory: Path) -> Path | None:
    """config/controller.yaml with contact.FIELD = law (FIELD: landing_law, tracking_law), written
    to DIRECTORY (None when law is `shipped`, the shipped file's)."""
    if law == shipped:
        return None
    config = yaml.safe_load(CONFIG.read_text())
    config["contact"][field] = law
    path = directory / f"controller_{law}_{field.removesuffix('_law')}.yaml"
    path.write_text(yaml.safe_dump(config, sort_keys=False))
    return path


def landing_config(law: str, directory: Path) -> Path | None:
    """contact_law_config of contact.landing_law."""
    return contact_law_config("landing_law", law, DEFAULT_LANDING_LAW, directory)


def attempt_run(run: Run) -> dict:
    """One `robdvt sweep` of the run (--fast) on this process's LCM network; its metrics, the
    trace not kept."""
    scratch = Path(tempfile.mkdtemp(prefix="robdvt-bench-"))
    try:
        metrics = run_sweep(Path(run.phantom_path), oracle_path_model(Path(run.phantom_path)),
                            SweepSettings(run.force, run.speed, run.controller, run.gain),
                            scratch / "run", quiet=True,
                            config=landing_config(run.landing_law, scratch), plot=False)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    errors = np.asarray(metrics.pop("abs_true_force_errors_n"))
    metrics.pop("abs_force_errors_n")
    metrics["true_errors_sample_n"] = errors[:: max(1, errors.size // VIOLIN_SAMPLES)].tolist()
    return {"run": asdict(run), **metrics}


# ------------------------------------------------------------------ statistics


def completed(records: list[dict]) -> list[dict]:
    return [r for r in records if r["outcome"] == "completed" and r["sweep"] is not None]


def cell_records(records: list[dict], label: str, force: float, speed: float,
                 phantom: str | None = None, seeds: int | None = None,
                 law: str = DEFAULT_LANDING_LAW) -> list[dict]:
    return [r for r in records
            if r["run"]["label"] == label and r["run"]["force"] == force
            and r["run"]["speed"] == speed and landing_law_of(r) == law
            and (phantom is None or r["run"]["phantom"] == phantom)
            and (seeds is None or r["run"]["seed"] < seeds)]


def paired_differences(records: list[dict], metric: str, seeds: int) -> list[dict]:
    """Baseline − proposed per cell over the runs both completed (same phantom and seed)."""
    comparisons = []
    for label, _, _ in CONTROLLERS[1:]:
        for force in FORCES:
            for speed in SPEEDS:
                mine = {(r["run"]["phantom"], r["run"]["seed"]): r["sweep"][metric]
                        for r in completed(cell_records(records, PROPOSED, force, speed, seeds=seeds))}
                theirs = {(r["run"]["phantom"], r["run"]["seed"]): r["sweep"][metric]
                          for r in completed(cell_records(records, label, force, speed, seeds=seeds))}
                pairs = sorted(set(mine) & set(theirs))
                difference = np.array([theirs[k] - mine[k] for k in pairs])
                comparisons.append({"baseline": label, "f_d": force, "v": speed,
                                    "difference": mean_ci(difference.tolist()),
                                    "p": paired_p_value(difference)})
    for comparison, significant in zip(comparisons, holm_significant([c["p"] for c in comparisons]),
                                       strict=True):
        comparison["significant"] = significant
    return comparisons


def summarise(records: list[dict], seeds: int, phantoms: list[str]) -> dict:
    cells = []
    for label, _, _ in CONTROLLERS:
        for force in FORCES:
            for speed in SPEEDS:
                runs = cell_records(records, label, force, speed, seeds=seeds)
                done = completed(runs)
                default = completed([r for r in runs if r["run"]["phantom"] == "default"])
                cells.append({
                    "controller": label, "f_d": force, "v": speed, "runs": len(runs),
                    "faults": [f"{r['run']['phantom']} seed {r['run']['seed']}: {r['fault']['message']}"
                               for r in runs if r["outcome"] != "completed"],
                    "all": {m: mean_ci([r["sweep"][m] for r in done]) for m in METRICS},
                    "default": {m: mean_ci([r["sweep"][m] for r in default]) for m in METRICS},
                    "tracking": {m: mean_ci([r["sweep"][m] for r in done]) for m in TRACKING_METRICS},
                    "landing": {m: mean_ci([r["landing"][m] for r in done if r["landing"][m] is not None])
                                for m in ("overshoot_n", "settling_time_s")},
                    "never_settled": sum(r["landing"]["settling_time_s"] is None for r in done),
                })
    landing = {}
    for label, _, _ in CONTROLLERS:
        done = completed([r for r in records if r["run"]["label"] == label and r["run"]["seed"] < seeds
                          and landing_law_of(r) == DEFAULT_LANDING_LAW])
        landing[label] = {
            m: mean_ci([r["landing"][m] for r in done if r["landing"][m] is not None])
            for m in ("overshoot_n", "true_overshoot_n", "settling_time_s", "true_settling_time_s")}
        landing[label]["never_settled"] = sum(r["landing"]["settling_time_s"] is None for r in done)
    ticks = [r["controller_summary"]["tick_compute_us"] for r in records
             if r.get("controller_summary")]
    return {
        "phantoms": phantoms,
        "seeds": seeds,
        "cells": cells,
        "landing": landing,
        "paired_vs_proposed": {m: paired_differences(records, m, seeds)
                               for m in ("true_force_error_mean_n", "force_error_mean_n")},
        "target": target_distribution(records),
        "target_by_landing_law": {law: target_distribution(records, law) for law in LANDING_LAWS},
        "landing_laws": landing_law_comparison(records, seeds),
        "tick_compute_us": {
            "p99_max": max((t["p99"] for t in ticks), default=None),
            "p99_median": float(np.median([t["p99"] for t in ticks])) if ticks else None,
            "p50_max": max((t["p50"] for t in ticks), default=None),
        },
    }


def spread(values: list[float]) -> dict:
    """Median, min and max (None without values) and how many."""
    if not values:
        return {"median": None, "min": None, "max": None, "n": 0}
    return {"median": float(np.median(values)), "min": float(min(values)),
            "max": float(max(values)), "n": len(values)}


LANDING_FIGURES = (("settling_time_s", "landing"), ("overshoot_n", "landing"),
                   ("true_overshoot_n", "landing"), ("force_error_max_n", "sweep"))


def _landing_figures(runs: dict[tuple[str, int], dict], keys: list[tuple[str, int]]) -> dict:
    done = completed([runs[k] for k in keys])
    result = {name: spread([r[part][name] for r in done if r[part][name] is not None])
              for name, part in LANDING_FIGURES}
    result["faults"] = [f"{k[0]} seed {k[1]}: {runs[k]['fault']['message']}"
                        for k in keys if runs[k]["outcome"] != "completed"]
    result["never_settled"] = sum(r["landing"]["settling_time_s"] is None for r in done)
    return result


def landing_law_comparison(records: list[dict], seeds: int) -> dict:
    """The proposed law's landings per landing law and force at LANDING_SPEED, over the
    (phantom, seed) pairs that every law ran (seed < seeds, so that the target cell's extra
    seeds do not weigh the default phantom): spread of each figure over the completed runs,
    faults and landings that never settled; and the same on each phantom alone."""
    comparison = {}
    for force in FORCES:
        by_law = {law: {(r["run"]["phantom"], r["run"]["seed"]): r
                        for r in cell_records(records, PROPOSED, force, LANDING_SPEED, seeds=seeds,
                                              law=law)}
                  for law in LANDING_LAWS}
        shared = sorted(set.intersection(*(set(runs) for runs in by_law.values())))
        phantom_names = sorted({phantom for phantom, _ in shared})
        entry = {law: {"all": _landing_figures(runs, shared),
                       "phantoms": {p: _landing_figures(runs, [k for k in shared if k[0] == p])
                                    for p in phantom_names}}
                 for law, runs in by_law.items()}
        comparison[f"{force:g}"] = {"runs_per_law": len(shared), "laws": entry}
    return comparison


def target_distribution(records: list[dict], law: str = DEFAULT_LANDING_LAW) -> dict:
    """The target cell on the default phantom over all its seeds, landing with `law`: each
    figure per seed and whether every seed meets TARGET_LIMITS."""
    label, force, speed = TARGET
    runs = sorted(cell_records(records, label, force, speed, phantom="default", law=law),
                  key=lambda r: r["run"]["seed"])
    per_seed = [{
        "seed": r["run"]["seed"], "outcome": r["outcome"],
        "force_error_max_n": r["sweep"]["force_error_max_n"] if r["sweep"] else None,
        "true_force_error_max_n": r["sweep"]["true_force_error_max_n"] if r["sweep"] else None,
        "overshoot_n": r["landing"]["overshoot_n"],
        "settling_time_s": r["landing"]["settling_time_s"],
    } for r in runs]
    met = {}
    for key, limit in TARGET_LIMITS.items():
        values = [s[key] for s in per_seed]
        met[key] = {"limit": limit, "met_by_every_seed": all(v is not None and v <= limit for v in values),
                    "min": min((v for v in values if v is not None), default=None),
                    "median": float(np.median([v for v in values if v is not None])) if values else None,
                    "max": max((v for v in values if v is not None), default=None)}
    return {"cell": {"controller": label, "f_d": force, "v": speed, "phantom": "default",
                     "landing_law": law},
            "per_seed": per_seed, "limits": met}


# ------------------------------------------------------------------ report


def _cell(summary: dict, label: str, force: float, speed: float) -> dict:
    return next(c for c in summary["cells"]
                if c["controller"] == label and c["f_d"] == force and c["v"] == speed)


def _estimate(value: dict, digits: int = 3) -> str:
    if value["mean"] is None:
        return "fault"
    ci = "" if value["ci"] is None else f" ± {value['ci']:.{digits}f}"
    return f"{value['mean']:.{digits}f}{ci}"


def grid_table(summary: dict, scope: str, metric: str) -> str:
    """Markdown: one row per controller, one column per (f_d, v); mean ± 95 % CI of `metric`
    over the runs of `scope` ("all" phantoms or "default"); † marks a baseline cell that differs
    significantly from the proposed law's (paired, Holm) when scope is "all"."""
    significant = {(c["baseline"], c["f_d"], c["v"]): c["significant"]
                   for c in summary["paired_vs_proposed"].get(metric, [])}
    lines = ["| controller | " + " | ".join(f"{f:g} N @ {v * 1e3:g} mm/s" for f in FORCES
                                             for v in SPEEDS) + " |",
             "|---|" + "---|" * (len(FORCES) * len(SPEEDS))]
    for label, _, _ in CONTROLLERS:
        row = []
        for force in FORCES:
            for speed in SPEEDS:
                cell = _cell(summary, label, force, speed)
                text = _estimate(cell[scope][metric])
                if cell["faults"]:
                    text += f" ({len(cell['faults'])}/{cell['runs']} faulted)"
                if scope == "all" and significant.get((label, force, speed)):
                    text += " †"
                row.append(text)
        lines.append(f"| {label} | " + " | ".join(row) + " |")
    return "\n".join(lines)


def landing_table(summary: dict) -> str:
    lines = [("| controller | overshoot (N), F/T | overshoot (N), true | settling (s), F/T | "
             "settling (s), true | never settled |"), "|---|---|---|---|---|---|"]
    for label, _, _ in CONTROLLERS:
        landing = summary["landing"][label]
        lines.append(f"| {label} | {_estimate(landing['overshoot_n'], 2)} | "
                     f"{_estimate(landing['true_overshoot_n'], 2)} | "
                     f"{_estimate(landing['settling_time_s'], 2)} | "
                     f"{_estimate(landing['true_settling_time_s'], 2)} | "
                     f"{landing['never_settled']} |")
    return "\n".join(lines)


def significance_text(summary: dict, metric: str) -> str:
    """Per baseline: the cells where it is significantly worse / better than the proposed law."""
    lines = []
    for label, _, _ in CONTROLLERS[1:]:
        rows = [c for c in summary["paired_vs_proposed"][metric] if c["baseline"] == label]
        worse = [f"{c['f_d']:g} N/{c['v'] * 1e3:g}" for c in rows
                 if c["significant"] and c["difference"]["mean"] > 0]
        better = [f"{c['f_d']:g} N/{c['v'] * 1e3:g}" for c in rows
                  if c["significant"] and c["difference"]["mean"] < 0]
        lines.append(f"- {label}: higher error than proposed in {len(worse)} of 9 cells "
                     f"({', '.join(worse) or '–'}), lower in {len(better)} "
                     f"({', '.join(better) or '–'}), no significant difference in "
                     f"{9 - len(worse) - len(better)}")
    return "\n".join(lines)


def _spread(value: dict, digits: int) -> str:
    if value["median"] is None:
        return "–"
    return f"{value['median']:.{digits}f} ({value['min']:.{digits}f}–{value['max']:.{digits}f})"


def landing_law_table(summary: dict) -> str:
    """Markdown: the proposed law's landings per landing law and force, median (range)."""
    lines = [("| f_d | landing law | runs | settling (s), F/T | overshoot (N), F/T | "
              "overshoot (N), true | max \\|e_f\\| sweep, F/T (N) | never settled | faults |"),
             "|---|---|---|---|---|---|---|---|---|"]
    for force, entry in summary["landing_laws"].items():
        for law in LANDING_LAWS:
            figures = entry["laws"][law]["all"]
            lines.append(f"| {force} N | {law} | {entry['runs_per_law']} | "
                         f"{_spread(figures['settling_time_s'], 3)} | "
                         f"{_spread(figures['overshoot_n'], 2)} | "
                         f"{_spread(figures['true_overshoot_n'], 2)} | "
                         f"{_spread(figures['force_error_max_n'], 3)} | "
                         f"{figures['never_settled']} | {len(figures['faults'])} |")
    return "\n".join(lines)


def target_table(summary: dict) -> str:
    """Markdown: the target cell per seed, both landing laws side by side."""
    laws = summary["target_by_landing_law"]
    per_seed = {law: {s["seed"]: s for s in laws[law]["per_seed"]} for law in LANDING_LAWS}
    header = "| seed | " + " | ".join(
        f"{law}: outcome | max \\|e_f\\| F/T (N) | overshoot (N) | settling (s)" for law in LANDING_LAWS)
    lines = [header + " |", "|---|" + "---|" * (4 * len(LANDING_LAWS))]

    def number(value: float | None, digits: int) -> str:
        return "–" if value is None else f"{value:.{digits}f}"

    for seed in sorted(set().union(*(set(p) for p in per_seed.values()))):
        cells = []
        for law in LANDING_LAWS:
            row = per_seed[law].get(seed)
            cells += (["not run"] + ["–"] * 3 if row is None else
                      [row["outcome"], number(row["force_error_max_n"], 3),
                       number(row["overshoot_n"], 3), number(row["settling_time_s"], 3)])
        lines.append(f"| {seed} | " + " | ".join(cells) + " |")
    for law in LANDING_LAWS:
        verdicts = []
        for key, limit in laws[law]["limits"].items():
            met = "met by every seed" if limit["met_by_every_seed"] else "**not met**"
            verdicts.append(f"{key} ≤ {limit['limit']:g}: {met} (median {number(limit['median'], 3)}, "
                            f"{number(limit['min'], 3)}–{number(limit['max'], 3)})")
        lines.append(f"\n{law}: " + "; ".join(verdicts))
    return "\n".join(lines)


def readme_text(summary: dict) -> str:
    return "\n\n".join([
        ("Mean |e_f| against the true tissue force (N), mean ± 95 % CI over "
        f"{len(summary['phantoms'])} phantoms × {summary['seeds']} seeds "
        "(† significantly different from proposed, paired, Holm):"),
        grid_table(summary, "all", "true_force_error_mean_n"),
        "Mean |e_f| against the F/T force the controller used (N), same runs:",
        grid_table(summary, "all", "force_error_mean_n"),
        "Max |e_f| against the F/T force (N), same runs:",
        grid_table(summary, "all", "force_error_max_n"),
        f"Default phantom only, mean |e_f| true (N), {summary['seeds']} seeds:",
        grid_table(summary, "default", "true_force_error_mean_n"),
        "Landing, all cells and phantoms:",
        landing_table(summary),
        "Paired differences (baseline − proposed, mean |e_f| true):",
        significance_text(summary, "true_force_error_mean_n"),
        (f"Landing laws, proposed law at {LANDING_SPEED * 1e3:g} mm/s, median (range) over the "
         "phantoms and seeds both ran:"),
        landing_law_table(summary),
        "The target cell (proposed, 6 N, 15 mm/s, default phantom) per seed:",
        target_table(summary),
    ])


def plot_violins(records: list[dict], seeds: int, path: Path) -> None:
    """Violins of |true f − f_d| while sweeping per controller, one panel per (f_d, v) cell that
    `records` ran (first `seeds` sensor seeds, the shipped landing law), written to `path`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ran = {(r["run"]["force"], r["run"]["speed"]) for r in records}
    forces = [f for f in FORCES if any(f == force for force, _ in ran)]
    speeds = [v for v in SPEEDS if any(v == speed for _, speed in ran)]
    labels = [label for label, _, _ in CONTROLLERS if any(r["run"]["label"] == label for r in records)]
    names = {"proposed": "prop.", "constrained": "constr.", "impedance": "imped.",
             "fundamental k=0.005": "fund.\n0.005", "fundamental k=0.015": "fund.\n0.015"}
    figure, axes = plt.subplots(len(forces), len(speeds), figsize=(2 + 4 * len(speeds),
                                                                   1 + 2.7 * len(forces)),
                                sharey=True, squeeze=False)
    for i, force in enumerate(forces):
        for j, speed in enumerate(speeds):
            data = [np.concatenate([r["true_errors_sample_n"]
                                    for r in completed(cell_records(records, label, force, speed,
                                                                    seeds=seeds))] or [[]])
                    for label in labels]
            positions = [k + 1 for k, values in enumerate(data) if len(values)]
            axis = axes[i, j]
            if positions:
                axis.violinplot([values for values in data if len(values)], positions,
                                showmedians=True)
            axis.set_xticks(range(1, len(labels) + 1),
                            [names[label] if len(values) else f"{names[label]}\n(fault)"
                             for label, values in zip(labels, data, strict=True)], fontsize=8)
            axis.axhline(0.6, color="0.5", ls=":", lw=1)
            axis.set_title(f"f_d = {force:g} N, v = {speed * 1e3:g} mm/s", fontsize=9)
            if j == 0:
                axis.set_ylabel("|true f − f_d| while sweeping (N)")
    axes[0, 0].set_ylim(0, 1.5)
    figure.suptitle("True force error per controller, all phantoms and seeds (clipped at 1.5 N)")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def benchmark_summary(records: list[dict], seeds: int, phantoms: list[str],
                      skipped: list[dict]) -> dict:
    """The benchmark's summary of its run records (summarise), with the phantom draws skipped,
    the runs, those tried again after a commander lapse and the faulted ones."""
    summary = summarise(records, seeds, phantoms)
    summary["skipped_phantoms"] = skipped
    summary["runs"] = len(records)
    summary["runs_tried_again_after_a_commander_lapse"] = sum(
        r.get("attempts", 1) > 1 for r in records)
    summary["faulted_runs"] = [f"{r['run']['phantom']} {r['run']['label']} {r['run']['force']:g} N "
                               f"{r['run']['speed'] * 1e3:g} mm/s seed {r['run']['seed']}: "
                               f"{r['fault']['message']}" for r in records if r["outcome"] != "completed"]
    return summary
