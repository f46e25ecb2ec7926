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
             against robdvt.sim.truth (bench/exam.py score_exam: vein_scores; a non- or
             partially compressible vein is the positive finding).
             Summary: bench/exam.py summarise (site × vein sensitivity and specificity with
             Wilson 95 % intervals, by variant and scenario, phantom detection, inconclusive
             veins, repeatability, the exams' placement, time per site and late ticks, the
             unreachable draws, the CPU models).
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path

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
                 "max_sites": None, "keep_logs": False, "style": "expert"}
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
    from robdvt.sim.operator import STYLES

    if spec.phantoms.stream not in (None, STREAMS["exam"]):
        raise SpecError(f"{spec.source}: 'phantoms.stream': the exam draws its phantoms from "
                        f"stream {STREAMS['exam']} only")
    settings = _exam_settings(spec)
    if not (isinstance(settings["site_spacing"], (int, float)) and settings["site_spacing"] > 0):
        raise SpecError(f"{spec.source}: 'settings.site_spacing': expected a positive number of "
                        f"metres, got {settings['site_spacing']!r}")
    if settings["style"] not in STYLES:
        raise SpecError(f"{spec.source}: 'settings.style': {settings['style']!r} is not one of "
                        f"{', '.join(STYLES)}")


def _exam_tasks(spec: StudySpec, directory: Path) -> list[Task]:
    from robdvt.bench import exam as bench
    from robdvt.bench.phantoms import STREAMS

    settings = _exam_settings(spec)
    pacing = spec.pacing or "lockstep"
    cpus = spec.cpus or (2.0 if pacing == "realtime" else 1.0)
    stream = STREAMS["exam"]
    draws = [p.k for p in _draws(stream, spec.phantoms.random)[0]] if spec.phantoms.random else []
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
    """One `robdvt exam` in this task's process, scored (bench/exam.py score_exam)."""
    import time

    from robdvt import _core
    from robdvt.bench import exam as bench
    from robdvt.bench.phantoms import canonical_yaml, phantom_yaml
    from robdvt.exam.compression import CompressionSettings
    from robdvt.exam.exam import ExamSettings, run_exam
    from robdvt.path.io import save_model
    from robdvt.runtime.controller_process import DEFAULT_PHANTOM, set_run_pacing
    from robdvt.runtime.failures import WorkflowFailure
    from robdvt.runtime.machine import cpu_model_name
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
    settings = ExamSettings(mode=params["mode"], style=params["style"],
                            site_spacing=params["site_spacing"], max_sites=params["max_sites"],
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
    truth = exam_truth(phantom_path, report) if report["sites"] else {
        "sites": [], "artery_reported_as_vein": 0}
    if params["keep_logs"]:
        (out / "truth.json").write_text(json.dumps(truth, indent=2) + "\n")
    else:
        (out / "exam.lcmlog").unlink(missing_ok=True)
    phantom = _core.Phantom.from_yaml(yaml_text, params["name"])
    variants = list(randomize.variants_of(phantom.spec)) if params["k"] is not None else []
    return {"name": params["name"], "k": params["k"], "phantom": phantom.name,
            "variants": variants, "mode": params["mode"], "style": params["style"],
            "noise_seed": params["noise_seed"], "pacing": params["pacing"],
            "planned": params["planned"], "failure": failure,
            "exam_wall_s": time.monotonic() - started, "cpu_model": cpu_model_name(),
            **bench.score_exam(truth, report)}


def _exam_results(records: list[dict]) -> list[dict]:
    return [r["result"] for r in records if r.get("result") and "sites" in r["result"]]


def _exam_summarise(spec: StudySpec, records: list[dict]) -> dict:
    """The benchmark's summary (bench/exam.py summarise) of the finished exams, with the spec's
    settings and the tasks that failed without an exam result."""
    from robdvt.bench import exam as bench
    from robdvt.bench.phantoms import STREAMS

    stream = STREAMS["exam"]
    skipped = _draws(stream, spec.phantoms.random)[1] if spec.phantoms.random else {}
    settings = {**_exam_settings(spec), "pacing": spec.pacing or "lockstep",
                "modes": spec.scenarios.get("mode", ["autonomous"])}
    summary = bench.summarise(_exam_results(records), skipped, settings, stream)
    summary["failed_tasks"] = [f"{r['key']}: {r['error']}" for r in records if r.get("error")]
    return summary


def _interval(figure: dict) -> str:
    if figure["estimate"] is None:
        return "–"
    return (f"{figure['estimate']:.3f} [{figure['low']:.3f}, {figure['high']:.3f}] "
            f"({figure['successes']}/{figure['trials']})")


def _exam_table(rows: dict[str, dict], heading: str) -> str:
    lines = [(f"| {heading} | exams | site × veins | sensitivity [95 % Wilson] | specificity [95 % Wilson] "
             "| inconclusive | failed exams |"), "|---|---|---|---|---|---|---|"]
    for name, figures in rows.items():
        lines.append(f"| {name} | {figures['exams']} | {figures['judged']} | "
                     f"{_interval(figures['sensitivity_interval'])} | "
                     f"{_interval(figures['specificity_interval'])} | "
                     f"{figures['inconclusive']} | {figures['failed_exams']} |")
    return "\n".join(lines)


def _exam_tables(summary: dict) -> list[tuple[str, str]]:
    detection = summary["phantom_detection"]
    return [
        ("Site × vein (non- or partially compressible is the positive finding)",
         _exam_table({"all": summary["site_veins"]}, "veins of")),
        ("By phantom variant", _exam_table(summary["by_variant"], "variant")),
        ("By scenario (mode)", _exam_table(summary["by_scenario"], "mode")),
        ("Phantoms flagged", ("| | phantoms | flagged | rate [95 % Wilson] |\n|---|---|---|---|\n"
         f"| thrombosed | {detection['thrombosed']} | {detection['flagged']} | "
         f"{_interval(detection['sensitivity_interval'])} |\n| healthy | {detection['healthy']} | "
         f"{detection['false_alarms']} | {_interval(detection['specificity_interval'])} "
         "(not flagged) |")),
    ]


def _exam_plots(spec: StudySpec, records: list[dict], directory: Path) -> list:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    summary = _exam_summarise(spec, records)
    groups = {"all": summary["site_veins"],
              **{f"variant {k}": v for k, v in summary["by_variant"].items()},
              **{f"mode {k}": v for k, v in summary["by_scenario"].items()}}
    figure, axis = plt.subplots(figsize=(8, 0.6 * len(groups) + 1.5))
    for row, (name, figures) in enumerate(groups.items()):
        for offset, key, colour in ((-0.15, "sensitivity", "tab:red"),
                                    (0.15, "specificity", "tab:blue")):
            value = figures[f"{key}_interval"]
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
