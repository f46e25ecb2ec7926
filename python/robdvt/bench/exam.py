"""`robdvt bench exam`: the exam on randomised phantoms against their ground truth, per site and
vein, broken down by phantom variant.

Phantoms: the exam's stream of bench/phantoms.py — its k-th draw is `robdvt phantom random --seed
k` (anatomy, arm placement, tissue, thrombi, and each variant of robdvt.sim.randomize.VARIANTS
drawn with its probability); a draw the UNet was trained on, or whose oracle path the controller
would refuse from the ready pose, is skipped and listed (a clinician places the arm within
reach). Each exam is `robdvt exam` along that oracle path (the
benchmark scores the compression test and its verdicts; `robdvt bench plan` scores the planner),
as its own process in its own network namespace, `jobs` at a time.

Scored per site × vein against `robdvt phantom truth` (robdvt.sim.truth; the veins the report
matched to the phantom's): a thrombosed vein judged non- or partially compressible is a true
positive, a healthy one judged compressible a true negative (inconclusive veins are counted
apart, with their reasons); partially compressible thrombi (compliance PARTIAL_COMPLIANCE) judged
partially or non-compressible; the artery reported as a vein; a poorly coupled vein (its columns
under MIN_COUPLING coupled at rest) judged compressible; phantom veins in view the exam did not
report, and reported veins that are none. Per phantom: DVT detection (a phantom with a thrombosed
vein in view is flagged when any vein is non- or partially compressible; one without must not
be). Every figure also per variant (over the phantoms that have it, and "none"). Repeatability:
the first `repeats` phantoms examined again with other sensor noise (sensors.noise_seed), sites
matched by index: probe position difference at rest and verdict agreement.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
import threading
import time
from collections import Counter
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from robdvt import _core
from robdvt.bench.phantoms import STREAMS, bench_phantoms
from robdvt.bench.stats import rates as site_rates
from robdvt.bench.stats import wilson_interval
from robdvt.exam.exam import ExamSettings
from robdvt.exam.verdict import (
    COMPRESSIBLE,
    INCONCLUSIVE,
    MIN_COUPLING,
    NON_COMPRESSIBLE,
    PARTIALLY_COMPRESSIBLE,
)
from robdvt.path.io import save_model
from robdvt.runtime.failures import Terminated
from robdvt.runtime.machine import cpu_model_name
from robdvt.runtime.netns import private_network_argv, private_network_env
from robdvt.runtime.processes import ChildProcess
from robdvt.sim import randomize
from robdvt.sim.oracle import oracle_path_model
from robdvt.sim.truth import exam_truth

REPEAT_NOISE_SEED = 90_000  # + k: the repeat exam's sensor-noise seed
PARTIAL_COMPLIANCE = (0.3, 0.7)  # the thrombi the partial figure is about
POSITIVE = (NON_COMPRESSIBLE, PARTIALLY_COMPRESSIBLE)


def vein_scores(truth: dict, report: dict) -> Counter:
    """Counts over a phantom's site × vein pairs (module docstring): tp, fn, tn, fp over
    conclusive matched veins; inconclusive; partial (thrombi of PARTIAL_COMPLIANCE) and
    partial_caught; poorly_coupled and poorly_coupled_compressible; missed, false_veins,
    artery_as_vein."""
    verdicts = {(site["index"], vein["vein"]): vein for site in report["sites"]
                for vein in site["veins"]}
    counts = Counter()
    for site in truth["sites"]:
        for vein in site["veins"]:
            reported = verdicts.get((site["index"], vein["vein"]))
            if reported is None:
                counts["missed"] += 1
                continue
            verdict = reported["verdict"]
            if vein["coupled"] < MIN_COUPLING:
                counts["poorly_coupled"] += 1
                counts["poorly_coupled_compressible"] += verdict == COMPRESSIBLE
            if vein["thrombosed"] and vein["compliance"] is not None and \
                    PARTIAL_COMPLIANCE[0] <= vein["compliance"] <= PARTIAL_COMPLIANCE[1]:
                counts["partial"] += 1
                counts["partial_caught"] += verdict in POSITIVE
            if verdict == INCONCLUSIVE:
                counts["inconclusive"] += 1
                continue
            positive = verdict in POSITIVE
            key = ("tp" if positive else "fn") if vein["thrombosed"] else ("fp" if positive else "tn")
            counts[key] += 1
        counts["false_veins"] += len(site["false_veins"])
    counts["artery_as_vein"] += truth["artery_reported_as_vein"]
    return counts


SCORE_KEYS = ("tp", "fn", "tn", "fp", "inconclusive", "partial", "partial_caught", "poorly_coupled",
              "poorly_coupled_compressible", "missed", "false_veins", "artery_as_vein")


def rates(counts: dict) -> dict:
    """Sensitivity tp/(tp+fn), specificity tn/(tn+fp) (bench/stats.rates) and the partial thrombi
    caught; None without cases."""
    return {**site_rates(counts),
            "partial_caught_rate": counts["partial_caught"] / counts["partial"]
            if counts["partial"] else None}


def _figures(counts: Counter, reasons: Counter) -> dict:
    judged = counts["tp"] + counts["fn"] + counts["tn"] + counts["fp"] + counts["inconclusive"]
    return {**{key: counts[key] for key in SCORE_KEYS}, **rates(counts),
            "sensitivity_interval": wilson_interval(counts["tp"], counts["tp"] + counts["fn"]),
            "specificity_interval": wilson_interval(counts["tn"], counts["tn"] + counts["fp"]),
            "inconclusive_fraction": counts["inconclusive"] / judged if judged else None,
            "inconclusive_reasons": dict(reasons)}


def repeatability(first: list[dict], second: list[dict]) -> dict:
    """Sites matched by index: probe position difference at rest (mm) and verdict agreement."""
    pairs = [(a, b) for a, b in zip(first, second, strict=False)
             if a["position_b"] is not None and b["position_b"] is not None]
    distances = [1e3 * float(np.linalg.norm(np.subtract(a["position_b"], b["position_b"])))
                 for a, b in pairs]
    agree = [a["verdict"] == b["verdict"] for a, b in pairs]
    return {"sites": len(pairs),
            "position_difference_mm": {"mean": float(np.mean(distances)) if distances else None,
                                       "max": float(np.max(distances)) if distances else None},
            "verdict_agreement": float(np.mean(agree)) if agree else None}


def pooled_repeatability(repeats: list[dict]) -> dict:
    """The repeats' figures pooled: position difference max (mm) and the mean of the repeats'
    verdict agreements; a repeat with no site both exams placed (one failed or stopped before its
    first site: its agreement is None) is counted in `without_sites` and left out of both; None
    where no repeat had such a site."""
    compared = [r for r in repeats if r["sites"] and r["verdict_agreement"] is not None]
    sites = sum(r["sites"] for r in compared)
    maxima = [r["position_difference_mm"]["max"] for r in compared
              if r["position_difference_mm"]["max"] is not None]
    return {"phantoms": len(repeats), "without_sites": len(repeats) - len(compared),
            "sites": sites,
            "position_difference_mm_max": max(maxima) if maxima else None,
            "verdict_agreement": (float(np.mean([r["verdict_agreement"] for r in compared]))
                                  if compared else None)}


def exam_figures(report: dict) -> dict:
    """One exam's placement error max (mm), robot time per site (s) and late ticks."""
    errors = [site.get("placement_error_mm") for site in report.get("sites", [])]
    errors = [e for e in errors if e is not None]
    controller = report.get("controller") or {}
    return {"placement_error_mm_max": max(errors) if errors else None,
            "per_site_s": (report.get("timing") or {}).get("per_site_s"),
            "late_ticks": controller.get("late_ticks"), "ticks": controller.get("ticks")}


def pooled_exam_figures(reports: list[dict]) -> dict:
    """Every exam's sites and ticks pooled: placement error (mm) mean and max, robot time per site
    (s), late ticks of all ticks."""
    errors = [site["placement_error_mm"] for report in reports
              for site in report.get("sites", []) if site.get("placement_error_mm") is not None]
    timed = [report["timing"] for report in reports if report.get("timing")]
    robot = sum(t["robot_time_s"] for t in timed)
    sites = sum(len(report.get("sites", [])) for report in reports if report.get("timing"))
    late = sum((report.get("controller") or {}).get("late_ticks") or 0 for report in reports)
    ticks = sum((report.get("controller") or {}).get("ticks") or 0 for report in reports)
    return {"placement_error_mm": {"mean": float(np.mean(errors)) if errors else None,
                                   "max": float(np.max(errors)) if errors else None},
            "per_site_s": robot / sites if sites else None,
            "late_ticks": late, "ticks": ticks,
            "late_tick_fraction": late / ticks if ticks else None}


def exam_argv(phantom_path: Path, out: Path, settings: ExamSettings, path: Path) -> list[str]:
    """`robdvt exam` with these settings along `path`, inside a network namespace of its own (so
    that several exams run side by side without hearing each other's LCM traffic)."""
    argv = [sys.executable, "-m", "robdvt.cli", "exam", "--phantom", str(phantom_path),
            "--out", str(out), "--path", str(path), "--mode", settings.mode,
            "--site-spacing", repr(settings.site_spacing),
            "--max-force", repr(settings.compression.max_force)]
    if settings.mode == "assisted":
        argv += ["--style", settings.style]
    if settings.max_sites is not None:
        argv += ["--max-sites", str(settings.max_sites)]
    return private_network_argv(argv)


class _RunningExams:
    """The exams running now, so that a stopped benchmark stops them too (and starts no more)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._exams: set[ChildProcess] = set()
        self.stopping = False

    def start(self, exam: ChildProcess) -> ChildProcess:
        with self._lock:
            if self.stopping:
                raise Terminated("the benchmark is stopping")
            self._exams.add(exam.start())
        return exam

    def finished(self, exam: ChildProcess) -> None:
        with self._lock:
            self._exams.discard(exam)

    def stop_all(self) -> None:
        with self._lock:
            self.stopping = True
            exams = list(self._exams)
        for exam in exams:
            exam.stop()


def _examine(yaml_text: str, name: str, directory: Path, settings: ExamSettings,
             keep_log: bool, running: _RunningExams) -> dict:
    """One exam as its own process; its report (what it got through when it failed)."""
    phantom_path = directory / f"{name}.yaml"
    phantom_path.write_text(yaml_text)
    out = directory / name
    started = time.monotonic()
    # Along the oracle path (as the draws were screened): the exam is scored, not the planner
    # (robdvt bench plan scores that).
    path = directory / f"{name}_oracle.json"
    save_model(oracle_path_model(phantom_path, model_id=1), path)
    exam = running.start(ChildProcess(exam_argv(phantom_path, out, settings, path),
                                      f"robdvt exam ({name})", env=private_network_env()))
    try:
        code = exam.wait()
    finally:
        running.finished(exam)
    failure = None if code == 0 else exam.exit_problem()
    report = json.loads((out / "report.json").read_text()) if (out / "report.json").is_file() \
        else {"sites": []}
    if not keep_log:
        (out / "exam.lcmlog").unlink(missing_ok=True)
    report["bench_wall_s"] = time.monotonic() - started
    report["bench_failure"] = failure
    return report


def run_bench(n: int, json_path: Path, repeats: int = 3, keep: Path | None = None,
              settings: ExamSettings | None = None, jobs: int = 1) -> dict:
    """`jobs` exams at a time, each in its own process and network namespace."""
    settings = settings or ExamSettings()
    directory = Path(tempfile.mkdtemp(prefix="robdvt-bench-exam-")) if keep is None else keep
    directory.mkdir(parents=True, exist_ok=True)
    phantoms, totals, reasons = [], Counter(), Counter()
    by_variant: dict[str, tuple[Counter, Counter]] = {}
    detected = {"thrombosed": 0, "flagged": 0, "healthy": 0, "false_alarms": 0}
    repeat_records = []
    drawn, skipped = bench_phantoms(STREAMS["exam"], n)
    draws = [phantom.k for phantom in drawn]
    by_draw = {phantom.k: phantom for phantom in drawn}
    exams = [(k, 0, f"phantom_{k:02d}") for k in draws]
    exams += [(k, REPEAT_NOISE_SEED + k, f"phantom_{k:02d}_repeat") for k in draws[:repeats]]
    reports: dict[str, dict] = {}
    running = _RunningExams()
    try:
        with ThreadPoolExecutor(max_workers=jobs) as pool:
            try:
                futures = {pool.submit(_examine, by_draw[k].yaml(noise), name, directory,
                                       settings, keep is not None, running): name
                           for k, noise, name in exams}
                for done, future in enumerate(as_completed(futures), start=1):
                    name = futures[future]
                    reports[name] = future.result()
                    failure = reports[name]["bench_failure"]
                    print(f"bench exam: {done}/{len(exams)} {name} done in "
                          f"{reports[name]['bench_wall_s']:.0f} s"
                          + (f", FAILED: {failure}" if failure else ""), flush=True)
            except BaseException:
                pool.shutdown(wait=False, cancel_futures=True)
                running.stop_all()
                raise
        for index, k in enumerate(draws):
            report = reports[f"phantom_{k:02d}"]
            phantom_path = directory / f"phantom_{k:02d}.yaml"
            phantom = _core.Phantom.from_file(str(phantom_path))
            variants = randomize.variants_of(phantom.spec)
            truth = exam_truth(phantom_path, report) if report["sites"] else {
                "sites": [], "artery_reported_as_vein": 0}
            if keep is not None:
                (directory / f"phantom_{k:02d}" / "truth.json").write_text(json.dumps(truth, indent=2))
            counts = vein_scores(truth, report)
            site_reasons = Counter(vein["reason"].split(" (")[0] for site in report["sites"]
                                   for vein in site["veins"] or [site]
                                   if vein["verdict"] == INCONCLUSIVE)
            totals.update(counts)
            reasons.update(site_reasons)
            for name in (*variants, *(() if variants else ("none",))):
                variant_counts, variant_reasons = by_variant.setdefault(name, (Counter(), Counter()))
                variant_counts.update(counts)
                variant_counts["phantoms"] += 1
                variant_reasons.update(site_reasons)
            thrombosed = any(vein["thrombosed"] for site in truth["sites"] for vein in site["veins"])
            flagged = any(vein["verdict"] in POSITIVE for site in report["sites"]
                          for vein in site["veins"])
            detected["thrombosed" if thrombosed else "healthy"] += 1
            detected["flagged"] += thrombosed and flagged
            detected["false_alarms"] += (not thrombosed) and flagged
            record = {"k": k, "name": phantom.name, "variants": list(variants),
                      "sites": len(report["sites"]),
                      "veins": sum(len(site["veins"]) for site in report["sites"]),
                      "thrombosed_veins": sum(vein["thrombosed"] for site in truth["sites"]
                                              for vein in site["veins"]),
                      "flagged": flagged, **{key: counts[key] for key in SCORE_KEYS},
                      "failure": report["bench_failure"], "wall_s": report["bench_wall_s"],
                      **exam_figures(report)}
            if index < repeats:
                again = reports[f"phantom_{k:02d}_repeat"]
                record["repeat"] = {**repeatability(report["sites"], again["sites"]),
                                    "failure": again["bench_failure"]}
                repeat_records.append(record["repeat"])
            phantoms.append(record)
            print(f"bench exam: phantom {index + 1}/{n} (draw {k}) {phantom.name}: {record['sites']} "
                  f"sites, {record['veins']} veins, {record['thrombosed_veins']} thrombosed, "
                  f"tp {counts['tp']} fn {counts['fn']} tn {counts['tn']} fp {counts['fp']} "
                  f"inconclusive {counts['inconclusive']}"
                  + (f", FAILED: {record['failure']}" if record["failure"] else ""), flush=True)
    finally:
        if keep is None:
            shutil.rmtree(directory, ignore_errors=True)
    result = {
        "phantoms": n,
        "stream": f"robdvt phantom random --seed k (default_rng([{STREAMS['exam']}, k]))",
        "draws": draws,
        "unreachable_draws": {str(k): reason[:200] for k, reason in skipped.items()},
        "settings": {"site_spacing": settings.site_spacing, "mode": settings.mode,
                     "style": settings.style if settings.mode == "assisted" else None,
                     "max_force": settings.compression.max_force, "jobs": jobs},
        "site_veins": _figures(totals, reasons),
        "by_variant": {name: {"phantoms": counts["phantoms"], **_figures(counts, variant_reasons)}
                       for name, (counts, variant_reasons) in sorted(by_variant.items())},
        "phantom_detection": {
            **detected,
            "sensitivity": detected["flagged"] / detected["thrombosed"] if detected["thrombosed"]
            else None,
            "specificity": 1 - detected["false_alarms"] / detected["healthy"]
            if detected["healthy"] else None},
        "repeatability": pooled_repeatability(repeat_records),
        "failed_exams": sum(1 for report in reports.values() if report["bench_failure"]),
        "exam": pooled_exam_figures(list(reports.values())),
        "cpu_model": cpu_model_name(),
        "per_phantom": phantoms,
    }
    json_path.parent.mkdir(parents=True, exist_ok=True)
    json_path.write_text(json.dumps(result, indent=2) + "\n")
    return result
