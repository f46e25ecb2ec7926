"""`robdvt bench exam`: the exam on randomised phantoms against their ground truth, per site and
vein, broken down by phantom variant and scenario. This module scores (one code path: each
exam's result, score_exam, and the summary over them, summarise); the command is the exam's Ray
study (robdvt.study: benchmarks.py "exam", one task per exam, each its own process and network
namespace, lockstep by default).

Phantoms: the exam's stream of bench/phantoms.py — its k-th draw is `robdvt phantom random --seed
k` (anatomy, arm placement, tissue, thrombi, and each variant of robdvt.sim.randomize.VARIANTS
drawn with its probability); a draw the UNet was trained on, or whose oracle path the controller
would refuse from the ready pose, is skipped and listed (a clinician places the arm within
reach). Each exam is `robdvt exam` along that oracle path (the benchmark scores the compression
test and its verdicts; `robdvt bench plan` scores the planner) or, planned, along the system's
own plan.

Scored per site × vein against `robdvt phantom truth` (robdvt.sim.truth; the veins the report
matched to the phantom's): a thrombosed vein judged non- or partially compressible is a true
positive, a healthy one judged compressible a true negative (inconclusive veins are counted
apart, with their reasons); partially compressible thrombi (compliance PARTIAL_COMPLIANCE) judged
partially or non-compressible; the artery reported as a vein; a poorly coupled vein (its columns
under MIN_COUPLING coupled at rest) judged compressible; phantom veins in view the exam did not
report, and reported veins that are none. Per phantom: DVT detection (a phantom with a thrombosed
vein in view is flagged when any vein is non- or partially compressible; one without must not
be). Every figure also per variant (over the phantoms that have it, "none" for a random one
without any, "default" for the default phantom) and per scenario (mode). Repeatability: phantoms
examined again with other sensor noise (sensors.noise_seed), sites matched by index: probe
position difference at rest and verdict agreement.
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from robdvt.bench.stats import rates as site_rates
from robdvt.bench.stats import wilson_interval
from robdvt.exam.verdict import (
    COMPRESSIBLE,
    INCONCLUSIVE,
    MIN_COUPLING,
    NON_COMPRESSIBLE,
    PARTIALLY_COMPRESSIBLE,
)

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


def figures(counts: Counter, reasons: Counter) -> dict:
    """Site × vein figures of summed vein_scores: the counts, rates, Wilson 95 % intervals of
    sensitivity and specificity, the veins judged and the inconclusive ones' share and reasons."""
    judged = counts["tp"] + counts["fn"] + counts["tn"] + counts["fp"] + counts["inconclusive"]
    return {**{key: counts[key] for key in SCORE_KEYS}, **rates(counts), "judged": judged,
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


def inconclusive_reasons(sites: list[dict]) -> Counter:
    """Why the inconclusive veins of these report sites were (a site without veins counts as one
    with its own verdict and reason)."""
    return Counter(vein["reason"].split(" (")[0] for site in sites
                   for vein in site["veins"] or [site] if vein["verdict"] == INCONCLUSIVE)


def score_exam(truth: dict, report: dict) -> dict:
    """One exam scored against its phantom's truth (robdvt.sim.truth exam_truth of its report;
    {"sites": [], "artery_reported_as_vein": 0} when it reached no site): its sites and veins
    with each vein's truth, vein_scores' counts, whether the phantom has a thrombosed vein in view
    and whether the exam flagged it, the inconclusive veins' reasons, and the report's timing and
    controller figures (exam_figures / pooled_exam_figures read them)."""
    thrombosed = {(site["index"], vein["vein"]): vein["thrombosed"] for site in truth["sites"]
                  for vein in site["veins"] if vein["vein"] is not None}
    sites = [{"index": site["index"], "verdict": site["verdict"], "reason": site["reason"],
              "position_b": site["position_b"], "placement_error_mm": site.get("placement_error_mm"),
              "veins": [{"vein": vein["vein"], "verdict": vein["verdict"], "reason": vein["reason"],
                         "thrombosed": thrombosed.get((site["index"], vein["vein"]))}
                        for vein in site["veins"]]}
             for site in report["sites"]]
    timing = report.get("timing")
    controller = report.get("controller") or {}
    return {"sites": sites,
            "thrombosed": any(vein["thrombosed"] for site in truth["sites"] for vein in site["veins"]),
            "thrombosed_veins": sum(vein["thrombosed"] for site in truth["sites"]
                                    for vein in site["veins"]),
            "flagged": any(vein["verdict"] in POSITIVE for site in sites for vein in site["veins"]),
            "counts": dict(vein_scores(truth, report)),
            "inconclusive_reasons": dict(inconclusive_reasons(report["sites"])),
            "timing": None if timing is None else {"robot_time_s": timing["robot_time_s"],
                                                   "per_site_s": timing["per_site_s"]},
            "controller": {"late_ticks": controller.get("late_ticks"),
                           "ticks": controller.get("ticks")}}


def variant_names(result: dict) -> list[str]:
    """The variants an exam counts under: its phantom's, "none" for a random phantom without any,
    "default" for the default phantom."""
    if result["name"] == "default":
        return ["default"]
    return result["variants"] or ["none"]


def _group(results: list[dict]) -> dict:
    """figures over these exams, with how many exams and how many failed."""
    counts, reasons = Counter(), Counter()
    for result in results:
        counts.update(result["counts"])
        reasons.update(result["inconclusive_reasons"])
    return {"exams": len(results), "failed_exams": sum(1 for r in results if r["failure"]),
            **figures(counts, reasons)}


def detection(results: list[dict]) -> dict:
    """DVT detection per phantom: thrombosed phantoms flagged, healthy ones not, as rates and
    Wilson 95 % intervals."""
    thrombosed = [r for r in results if r["thrombosed"]]
    healthy = [r for r in results if not r["thrombosed"]]
    flagged = sum(r["flagged"] for r in thrombosed)
    alarms = sum(r["flagged"] for r in healthy)
    return {"thrombosed": len(thrombosed), "flagged": flagged, "healthy": len(healthy),
            "false_alarms": alarms,
            "sensitivity": flagged / len(thrombosed) if thrombosed else None,
            "specificity": 1 - alarms / len(healthy) if healthy else None,
            "sensitivity_interval": wilson_interval(flagged, len(thrombosed)),
            "specificity_interval": wilson_interval(len(healthy) - alarms, len(healthy))}


def summarise(results: list[dict], skipped: dict[int, str], settings: dict, stream: int) -> dict:
    """The benchmark's summary over its exams' results (each score_exam's, with name, k, variants,
    mode, noise_seed, failure, exam_wall_s, cpu_model): an exam with noise_seed 0 is a phantom's
    first, any other a repeat of it. Site × vein figures, by variant and scenario, and DVT
    detection over the first exams; repeatability over the repeats; the exams' placement, time
    per site and late ticks pooled over all; per phantom its figures and repeats."""
    groups: dict[tuple[str, str], list[dict]] = {}
    for result in sorted(results, key=lambda r: r["noise_seed"]):
        groups.setdefault((result["mode"], result["name"]), []).append(result)
    first = [group[0] for group in groups.values() if group[0]["noise_seed"] == 0]
    per_phantom, repeats = [], []
    for head in first:
        others = groups[head["mode"], head["name"]][1:]
        record = {"k": head["k"], "name": head["phantom"], "mode": head["mode"],
                  "variants": head["variants"], "sites": len(head["sites"]),
                  "veins": sum(len(site["veins"]) for site in head["sites"]),
                  "thrombosed_veins": head["thrombosed_veins"], "flagged": head["flagged"],
                  **{key: head["counts"].get(key, 0) for key in SCORE_KEYS},
                  "failure": head["failure"], "wall_s": head["exam_wall_s"], **exam_figures(head),
                  "repeats": [{**repeatability(head["sites"], other["sites"]),
                               "noise_seed": other["noise_seed"], "failure": other["failure"]}
                              for other in others]}
        repeats += record["repeats"]
        per_phantom.append(record)
    variants = sorted({v for r in first for v in variant_names(r)})
    return {
        "phantoms": len(first),
        "stream": f"robdvt phantom random --seed k (default_rng([{stream}, k]))",
        "draws": sorted({r["k"] for r in first if r["k"] is not None}),
        "unreachable_draws": {str(k): reason[:200] for k, reason in skipped.items()},
        "settings": settings,
        "site_veins": _group(first),
        "by_variant": {v: _group([r for r in first if v in variant_names(r)]) for v in variants},
        "by_scenario": {m: _group([r for r in first if r["mode"] == m])
                        for m in sorted({r["mode"] for r in first})},
        "phantom_detection": detection(first),
        "repeatability": pooled_repeatability(repeats),
        "failed_exams": sum(1 for r in results if r["failure"]),
        "failed": [f"{r['mode']}/{r['name']} seed {r['noise_seed']}: {r['failure']}"
                   for r in results if r["failure"]],
        "exam": pooled_exam_figures(results),
        "cpu_model": ", ".join(sorted({r["cpu_model"] for r in results if r.get("cpu_model")}))
        or None,
        "per_phantom": per_phantom,
    }
