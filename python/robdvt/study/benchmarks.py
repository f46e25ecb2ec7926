"""What each benchmark's study is: its tasks (from the spec), the run of one task (in the task's
own process and network namespace, study/tasks.py) and the summary of its records.

controllers  the paper's controller grid (robdvt.bench.controllers): one task = one `robdvt
             sweep` run (--fast, 1 CPU) of one controller, force, speed, phantom and sensor seed;
             a run whose commander lapsed is tried again inside its task (RUN_ATTEMPTS).
             Summary: the benchmark's own (mean ± 95 % CI per cell, paired tests against the
             proposed law with Holm's correction, landing, the target cell).
exam         the DVT exam against the ground truth (the exam stream of bench/phantoms.py): one task
             = one `robdvt exam` (lockstep by default, 1 CPU; real time declares 2, a quiet
             machine's worth here) on one phantom, scenario (mode) and sensor seed, along the
             oracle path or (settings.planned) the system's own plan, scored per site × vein
             against robdvt.sim.truth as `robdvt bench exam` scores it (bench/exam.py:
             vein_scores; a non- or partially compressible vein is the positive finding).
             Summary: site × vein sensitivity and specificity with Wilson 95 % intervals, phantom
             detection, inconclusive veins, repeatability, tables by variant and scenario.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Callable
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path

from robdvt.bench.stats import wilson_interval
from robdvt.study.spec import SpecError, StudySpec, parse_spec, read_spec_file
from robdvt.study.tasks import Task


@dataclass(frozen=True)
class Benchmark:
    name: str
    validate: Callable[[StudySpec], None]
    tasks: Callable[[StudySpec, Path], list[Task]]
    run: Callable[[dict, Path], dict]
    summarise: Callable[[StudySpec, list[dict]], dict]
    tables: Callable[[dict], list[tuple[str, str]]]  # (title, markdown table)
    plots: Callable[[StudySpec, list[dict], Path], list[tuple[str, Path]]]


@lru_cache(maxsize=8)
def _draws(stream: int, count: int):
    """bench/phantoms.py bench_phantoms(stream, count), drawn once per process (a study's tasks
    and its summary need the same draws; do not change what it returns)."""
    from robdvt.bench.phantoms import bench_phantoms

    return bench_phantoms(stream, count)


# ------------------------------------------------------------------ controllers


def _controllers_validate(spec: StudySpec) -> None:
    from robdvt.bench import controllers as bench

    labels = [label for label, _, _ in bench.CONTROLLERS]
    for label in spec.controllers or ():
        if label not in labels:
            raise SpecError(f"{spec.source}: 'controllers': unknown controller {label!r} "
                            f"(known: {', '.join(labels)})")
    if unknown := sorted(set(spec.grid) - {"force", "speed"}):
        raise SpecError(f"{spec.source}: 'grid': unknown key(s) {', '.join(unknown)} "
                        "(known: force, speed)")
    for key, allowed in (("force", bench.FORCES), ("speed", bench.SPEEDS)):
        for value in spec.grid.get(key, allowed):
            if value not in allowed:
                raise SpecError(f"{spec.source}: 'grid.{key}': {value!r} is not a cell of the grid "
                                f"({', '.join(f'{v:g}' for v in allowed)})")
    if unknown := sorted(set(spec.settings) - {"extras"}):
        raise SpecError(f"{spec.source}: 'settings': unknown key(s) {', '.join(unknown)} "
                        "(controllers knows: extras)")
    if not spec.phantoms.default:
        raise SpecError(f"{spec.source}: 'phantoms.default': the controller grid always has the "
                        "default phantom")


def _controllers_tasks(spec: StudySpec, directory: Path) -> list[Task]:
    from robdvt.bench import controllers as bench

    phantoms, _ = bench.bench_phantoms(directory, spec.phantoms.random)
    runs = bench.grid_runs(phantoms, spec.sensor_seeds, directory / "phantoms" / "noise")
    labels = set(spec.controllers or [label for label, _, _ in bench.CONTROLLERS])
    forces, speeds = set(spec.grid.get("force", bench.FORCES)), set(spec.grid.get("speed", bench.SPEEDS))
    extras = spec.settings.get("extras", True)
    selected = [run for run in runs
                if run.label in labels and run.force in forces and run.speed in speeds
                and (extras or (run.seed < spec.sensor_seeds
                                and run.landing_law == bench.DEFAULT_LANDING_LAW))]
    return [Task(run.key(), "controllers", asdict(run), spec.cpus or 1.0) for run in selected]


def _controllers_run(params: dict, directory: Path) -> dict:
    from robdvt.bench import controllers as bench

    return bench.run_with_retries(bench.Run(**params))


def _controllers_results(records: list[dict]) -> list[dict]:
    return [r["result"] for r in records if r.get("result") and "run" in r["result"]]


def _controllers_summarise(spec: StudySpec, records: list[dict]) -> dict:
    """The benchmark's summary (bench/controllers.py benchmark_summary) of the finished runs, and
    the tasks that failed without a run record."""
    from robdvt.bench import controllers as bench
    from robdvt.bench.phantoms import STREAMS

    drawn, skipped = _draws(STREAMS["controllers"], spec.phantoms.random)
    summary = bench.benchmark_summary(_controllers_results(records), spec.sensor_seeds,
                                      ["default", *(phantom.name for phantom in drawn)],
                                      [{"draw": k, "why": why} for k, why in skipped.items()])
    summary["failed_tasks"] = [f"{r['key']}: {r['error']}" for r in records if r.get("error")]
    return summary


def _controllers_tables(summary: dict) -> list[tuple[str, str]]:
    from robdvt.bench import controllers as bench

    if not summary["runs"]:
        return []
    return [("Mean |e_f| against the true tissue force (N), mean ± 95 % CI († paired, Holm)",
             bench.grid_table(summary, "all", "true_force_error_mean_n")),
            ("Mean |e_f| against the F/T force (N)",
             bench.grid_table(summary, "all", "force_error_mean_n")),
            ("Max |e_f| against the F/T force (N)",
             bench.grid_table(summary, "all", "force_error_max_n")),
            ("Landing", bench.landing_table(summary))]


def _controllers_plots(spec: StudySpec, records: list[dict], directory: Path) -> list:
    """Violins of |true f − f_d| while sweeping, per cell the study ran, per controller."""
    from robdvt.bench import controllers as bench

    results = _controllers_results(records)
    if not bench.completed(results):
        return []
    path = directory / "violins.png"
    bench.plot_violins(results, spec.sensor_seeds, path)
    return [("True force error per controller and cell", path)]


# ------------------------------------------------------------------ exam


EXAM_SETTINGS = {"site_spacing": 0.02, "max_force": 12.0, "planned": False, "repeats": 0,
                 "max_sites": None, "keep_logs": False}
EXAM_MODES = ("autonomous", "assisted")


def _exam_settings(spec: StudySpec) -> dict:
    return {**EXAM_SETTINGS, **spec.settings}


def _exam_validate(spec: StudySpec) -> None:
    if unknown := sorted(set(spec.settings) - set(EXAM_SETTINGS)):
        raise SpecError(f"{spec.source}: 'settings': unknown key(s) {', '.join(unknown)} (exam "
                        f"knows: {', '.join(EXAM_SETTINGS)})")
    if unknown := sorted(set(spec.scenarios) - {"mode"}):
        raise SpecError(f"{spec.source}: 'scenarios': unknown key(s) {', '.join(unknown)} (exam "
                        "knows: mode)")
    for mode in spec.scenarios.get("mode", ["autonomous"]):
        if mode not in EXAM_MODES:
            raise SpecError(f"{spec.source}: 'scenarios.mode': {mode!r} is not one of "
                            f"{', '.join(EXAM_MODES)}")
    from robdvt.bench.phantoms import STREAMS

    if spec.phantoms.stream not in (None, STREAMS["exam"]):
        raise SpecError(f"{spec.source}: 'phantoms.stream': the exam draws its phantoms from "
                        f"stream {STREAMS['exam']} only")
    settings = _exam_settings(spec)
    if not (isinstance(settings["site_spacing"], (int, float)) and settings["site_spacing"] > 0):
        raise SpecError(f"{spec.source}: 'settings.site_spacing': expected a positive number of "
                        f"metres, got {settings['site_spacing']!r}")


def _exam_tasks(spec: StudySpec, directory: Path) -> list[Task]:
    from robdvt.bench import exam as bench
    from robdvt.bench.phantoms import STREAMS, bench_phantoms

    settings = _exam_settings(spec)
    pacing = spec.pacing or "lockstep"
    cpus = spec.cpus or (2.0 if pacing == "realtime" else 1.0)
    stream = STREAMS["exam"]
    draws = [p.k for p in bench_phantoms(stream, spec.phantoms.random)[0]] \
        if spec.phantoms.random else []
    phantoms = ([("default", None)] if spec.phantoms.default else []) + \
        [(f"phantom_{k:02d}", k) for k in draws]
    tasks = []
    for mode in spec.scenarios.get("mode", ["autonomous"]):
        for index, (name, k) in enumerate(phantoms):
            seeds = spec.sensor_seeds + (1 if index < settings["repeats"] else 0)
            for seed in range(seeds):
                noise = 0 if seed == 0 else bench.REPEAT_NOISE_SEED + (k or 0) * 10 + seed
                params = {"name": name, "k": k, "stream": stream, "noise_seed": noise,
                          "mode": mode, "pacing": pacing, **settings}
                tasks.append(Task(f"{mode}/{name}/seed{seed}", "exam", params, cpus))
    return tasks


def _exam_run(params: dict, directory: Path) -> dict:
    import time

    from robdvt import _core
    from robdvt.bench import exam as bench
    from robdvt.bench.phantoms import canonical_yaml, phantom_yaml
    from robdvt.exam.compression import CompressionSettings
    from robdvt.exam.exam import ExamSettings, run_exam
    from robdvt.path.io import save_model
    from robdvt.runtime.controller_process import DEFAULT_PHANTOM, set_run_pacing
    from robdvt.runtime.failures import WorkflowFailure
    from robdvt.sim import randomize
    from robdvt.sim.oracle import oracle_path_model
    from robdvt.sim.truth import exam_truth

    if params["k"] is None:
        yaml_text = canonical_yaml(_core.load_phantom_spec(str(DEFAULT_PHANTOM)),
                                   params["noise_seed"])
    else:
        yaml_text = phantom_yaml(params["stream"], params["k"], params["noise_seed"])
    phantom_path = directory / "phantom.yaml"
    phantom_path.write_text(yaml_text)
    path = None
    if not params["planned"]:
        path = directory / "oracle.json"
        save_model(oracle_path_model(phantom_path, model_id=1), path)
    set_run_pacing(params["pacing"])
    settings = ExamSettings(mode=params["mode"], site_spacing=params["site_spacing"],
                            max_sites=params["max_sites"],
                            compression=CompressionSettings(max_force=params["max_force"]))
    out = directory / "exam"
    started = time.monotonic()
    failure = None
    try:
        run_exam(phantom_path, out, settings, path, say=lambda text: print(text, flush=True))
    except WorkflowFailure as error:
        failure = str(error)
    report = json.loads((out / "report.json").read_text()) if (out / "report.json").is_file() \
        else {"sites": []}
    if not params["keep_logs"]:
        (out / "exam.lcmlog").unlink(missing_ok=True)
    phantom = _core.Phantom.from_yaml(yaml_text, params["name"])
    truth = exam_truth(phantom_path, report) if report["sites"] else {
        "sites": [], "artery_reported_as_vein": 0}
    thrombosed = {(site["index"], vein["vein"]): vein["thrombosed"] for site in truth["sites"]
                  for vein in site["veins"] if vein["vein"] is not None}
    sites = [{"index": site["index"], "verdict": site["verdict"], "reason": site["reason"],
              "position_b": site["position_b"],
              "veins": [{"vein": vein["vein"], "verdict": vein["verdict"], "reason": vein["reason"],
                         "thrombosed": thrombosed.get((site["index"], vein["vein"]))}
                        for vein in site["veins"]]}
             for site in report["sites"]]
    variants = list(randomize.variants_of(phantom.spec)) if params["k"] is not None else []
    return {"name": params["name"], "phantom": phantom.name, "variants": variants,
            "mode": params["mode"], "noise_seed": params["noise_seed"], "pacing": params["pacing"],
            "planned": params["planned"], "sites": sites,
            "thrombosed": any(vein["thrombosed"] for site in truth["sites"]
                              for vein in site["veins"]),
            "counts": dict(bench.vein_scores(truth, report)),
            "failure": failure, "exam_wall_s": time.monotonic() - started}


def _exam_results(records: list[dict]) -> list[dict]:
    return [r["result"] for r in records if r.get("result") and "sites" in r["result"]]


def _flagged(result: dict) -> bool:
    """The exam found a suspected DVT: a vein non- or partially compressible."""
    from robdvt.bench.exam import POSITIVE

    return any(vein["verdict"] in POSITIVE for site in result["sites"] for vein in site["veins"])


def _detection(results: list[dict]) -> dict:
    thrombosed = [r for r in results if r["thrombosed"]]
    healthy = [r for r in results if not r["thrombosed"]]
    flagged = sum(_flagged(r) for r in thrombosed)
    alarms = sum(_flagged(r) for r in healthy)
    return {"thrombosed": len(thrombosed), "flagged": flagged, "healthy": len(healthy),
            "false_alarms": alarms,
            "sensitivity": wilson_interval(flagged, len(thrombosed)),
            "specificity": wilson_interval(len(healthy) - alarms, len(healthy))}


def _site_figures(results: list[dict]) -> dict:
    """Site × vein figures (bench/exam.py: vein_scores): tp, fn, tn, fp, inconclusive and the
    rest of its counts, "sites" the veins judged, with Wilson intervals."""
    from robdvt.bench.exam import SCORE_KEYS
    from robdvt.exam.verdict import INCONCLUSIVE

    totals = Counter()
    for result in results:
        totals.update(result["counts"])
    reasons = Counter(vein["reason"].split(" (")[0] for r in results for s in r["sites"]
                      for vein in s["veins"] or [s] if vein["verdict"] == INCONCLUSIVE)
    sites = sum(totals[k] for k in ("tp", "fn", "tn", "fp", "inconclusive"))
    return {**{k: totals[k] for k in SCORE_KEYS},
            "sites": sites, "exams": len(results),
            "failed_exams": sum(1 for r in results if r["failure"]),
            "sensitivity": wilson_interval(totals["tp"], totals["tp"] + totals["fn"]),
            "specificity": wilson_interval(totals["tn"], totals["tn"] + totals["fp"]),
            "inconclusive_fraction": totals["inconclusive"] / sites if sites else None,
            "inconclusive_reasons": dict(reasons)}


def _variant_names(result: dict) -> list[str]:
    """The variants a result counts under: its own, "none" for a random phantom without any,
    "default" for the default phantom."""
    if result["name"] == "default":
        return ["default"]
    return result["variants"] or ["none"]


def _exam_summarise(spec: StudySpec, records: list[dict]) -> dict:
    from robdvt.bench import exam as bench

    results = _exam_results(records)
    first = [r for r in results if r["noise_seed"] == 0]
    by_phantom = {}
    for result in results:
        by_phantom.setdefault((result["mode"], result["name"]), []).append(result)
    repeats = [bench.repeatability(group[0]["sites"], other["sites"])
               for group in by_phantom.values() if group[0]["noise_seed"] == 0
               for other in group[1:]]
    return {
        "sites": _site_figures(first),
        "phantom_detection": _detection(first),
        "by_variant": {v: _site_figures([r for r in first if v in _variant_names(r)])
                       for v in sorted({v for r in first for v in _variant_names(r)})},
        "by_scenario": {m: _site_figures([r for r in first if r["mode"] == m])
                        for m in sorted({r["mode"] for r in first})},
        "repeatability": {"pairs": len(repeats), "per_pair": repeats},
        "failed": [f"{r['mode']}/{r['name']} seed {r['noise_seed']}: {r['failure']}"
                   for r in results if r["failure"]],
        "failed_tasks": [f"{r['key']}: {r['error']}" for r in records if r.get("error")],
        "per_exam": [{k: r[k] for k in ("name", "phantom", "variants", "mode", "noise_seed",
                                         "counts", "failure", "exam_wall_s")} for r in results],
    }


def _interval(figure: dict) -> str:
    if figure["estimate"] is None:
        return "–"
    return (f"{figure['estimate']:.3f} [{figure['low']:.3f}, {figure['high']:.3f}] "
            f"({figure['successes']}/{figure['trials']})")


def _exam_table(rows: dict[str, dict], heading: str) -> str:
    lines = [(f"| {heading} | exams | site × veins | sensitivity [95 % Wilson] | specificity [95 % Wilson] "
             "| inconclusive | failed exams |"), "|---|---|---|---|---|---|---|"]
    for name, figures in rows.items():
        lines.append(f"| {name} | {figures['exams']} | {figures['sites']} | "
                     f"{_interval(figures['sensitivity'])} | {_interval(figures['specificity'])} | "
                     f"{figures['inconclusive']} | {figures['failed_exams']} |")
    return "\n".join(lines)


def _exam_tables(summary: dict) -> list[tuple[str, str]]:
    detection = summary["phantom_detection"]
    return [
        ("Site × vein (non- or partially compressible is the positive finding)",
         _exam_table({"all": summary["sites"]}, "veins of")),
        ("By phantom variant", _exam_table(summary["by_variant"], "variant")),
        ("By scenario (mode)", _exam_table(summary["by_scenario"], "mode")),
        ("Phantoms flagged", ("| | phantoms | flagged | rate [95 % Wilson] |\n|---|---|---|---|\n"
         f"| thrombosed | {detection['thrombosed']} | {detection['flagged']} | "
         f"{_interval(detection['sensitivity'])} |\n| healthy | {detection['healthy']} | "
         f"{detection['false_alarms']} | {_interval(detection['specificity'])} (not flagged) |")),
    ]


def _exam_plots(spec: StudySpec, records: list[dict], directory: Path) -> list:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    summary = _exam_summarise(spec, records)
    groups = {"all": summary["sites"], **{f"variant {k}": v for k, v in summary["by_variant"].items()},
              **{f"mode {k}": v for k, v in summary["by_scenario"].items()}}
    figure, axis = plt.subplots(figsize=(8, 0.6 * len(groups) + 1.5))
    for row, (name, figures) in enumerate(groups.items()):
        for offset, key, colour in ((-0.15, "sensitivity", "tab:red"),
                                    (0.15, "specificity", "tab:blue")):
            value = figures[key]
            if value["estimate"] is None:
                continue
            axis.errorbar(value["estimate"], row + offset,
                          xerr=[[value["estimate"] - value["low"]], [value["high"] - value["estimate"]]],
                          fmt="o", color=colour, capsize=3, label=key if row == 0 else None)
    axis.axvline(0.95, color="0.5", ls=":", lw=1)
    axis.set_yticks(range(len(groups)), list(groups))
    axis.invert_yaxis()
    axis.set_xlabel("site sensitivity / specificity, 95 % Wilson interval")
    axis.legend(loc="lower left")
    figure.tight_layout()
    path = directory / "sensitivity_specificity.png"
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return [("Site sensitivity and specificity with Wilson 95 % intervals", path)]


BENCHMARKS: dict[str, Benchmark] = {
    "controllers": Benchmark("controllers", _controllers_validate, _controllers_tasks,
                             _controllers_run, _controllers_summarise, _controllers_tables,
                             _controllers_plots),
    "exam": Benchmark("exam", _exam_validate, _exam_tasks, _exam_run, _exam_summarise,
                      _exam_tables, _exam_plots),
}


def benchmark(name: str) -> Benchmark:
    if name not in BENCHMARKS:
        raise ValueError(f"unknown benchmark {name!r} (known: {', '.join(BENCHMARKS)})")
    return BENCHMARKS[name]


def spec_from_dict(data: object, source: str = "<spec>") -> StudySpec:
    """The checked StudySpec of a study YAML's contents: its fields, then its benchmark's own."""
    spec = parse_spec(data, source, BENCHMARKS)
    BENCHMARKS[spec.benchmark].validate(spec)
    return spec


def load_spec(path: Path) -> StudySpec:
    return spec_from_dict(read_spec_file(path), str(path))
